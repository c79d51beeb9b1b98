#include "methods/registry.hpp"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

using namespace retrace;

namespace {
MethodOptions method_options(const Vocabulary& voc) {
  MethodOptions o;
  o.vocabulary = &voc;
  return o;
}
}  // namespace

TEST(Methods, EveryRegisteredNameMakesItsMethodAndAnUnknownNameIsRefusedWithTheKnownOnes) {
  const Vocabulary voc;
  const MethodOptions opt = method_options(voc);
  const std::vector<std::string> names = method_names();
  ASSERT_EQ(names.size(), method_registry().size());
  for (const std::string& name : names) {
    const auto m = make_method(name, opt);
    ASSERT_TRUE(m) << name;
    // Ours and its ablations repeat on our map; BVTR on its own keyframes.
    EXPECT_EQ(m->repeats_on_our_map(), name.rfind("bvtr", 0) != 0) << name;
  }
  try {
    make_method("orb-slam", opt);
    FAIL() << "an unknown method was made";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("orb-slam"), std::string::npos);
    for (const std::string& name : names)
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos);
  }
}

TEST(Methods, TheNoClusteringAblationTeachesWithoutClusteringAndOursWith) {
  const Vocabulary voc;
  MethodOptions opt = method_options(voc);
  opt.teach.cluster = true;
  EXPECT_TRUE(make_method("ours", opt)->teach_config().cluster);
  EXPECT_TRUE(make_method("single-goal", opt)->teach_config().cluster);
  EXPECT_FALSE(make_method("no-clustering", opt)->teach_config().cluster);
  // A user's choice to switch clustering off holds for ours as well.
  opt.teach.cluster = false;
  EXPECT_FALSE(make_method("ours", opt)->teach_config().cluster);
}

TEST(Methods, BvtrKeepsTeachFramesAtItsOwnSpacingAndAlwaysTheLast) {
  const Vocabulary voc;
  const auto m = make_method("bvtr", method_options(voc));
  const cv::Mat grey(120, 160, CV_8UC1, cv::Scalar(100));
  int kept = 0;
  for (int k = 0; k <= 100; ++k) {
    const Pose2 odom{0.01 * k, 0, 0};  // 1 m in 1 cm steps
    const bool last = k == 100;
    if (m->wants_teach_frame(odom, last)) m->teach_frame(grey, odom, last), ++kept;
  }
  m->finish_teach(Map{}, 0);
  // The first frame, then one per BVTR spacing, and the route's end: more than two, far fewer
  // than the frames driven.
  EXPECT_GT(kept, 2);
  EXPECT_LT(kept, 50);
  EXPECT_EQ(m->teach_stats().keyframes, kept);
}
