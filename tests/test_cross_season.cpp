// Cross-season registration on real images, by the protocol of the GRIEF paper (Krajnik et al.,
// RAS 2017) on the shared grief-seasons set: for each of its 101 places the autumn and the snow
// image are matched (mutual nearest neighbours by Hamming distance), the horizontal
// displacements of the matches are voted into 10 px bins, and the fullest bin's centre is the
// estimated shift; a pair is wrong when that is more than 35 px from the ground truth. Our
// frontend (as configured by default, and on one pyramid level) against OpenCV's ORB and AKAZE,
// both upright (a ground robot's camera does not roll), on the same pairs.
#include "retrace/features/frontend.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <optional>

namespace retrace {
namespace {

/// Keypoint x positions and binary descriptors (one row of bytes each) of one image.
struct Binary {
  std::vector<float> x;
  cv::Mat descriptors;  // CV_8U, one row per keypoint
};

using Extractor = std::function<Binary(const cv::Mat&)>;

Binary ours(const cv::Mat& img, int levels, double describe_scale = 1.0, int max_features = 1000) {
  FrontendConfig cfg;
  cfg.max_features = max_features;
  cfg.pyramid_levels = levels;
  cfg.describe_scale = describe_scale;
  const FrameFeatures f = Frontend(cfg).extract(img);
  Binary out;
  out.descriptors = cv::Mat(static_cast<int>(f.size()), sizeof(Descriptor), CV_8U);
  for (size_t i = 0; i < f.size(); ++i) {
    out.x.push_back(f.keypoints[i].x);
    std::memcpy(out.descriptors.ptr(static_cast<int>(i)), f.descriptors[i].data(),
                sizeof(Descriptor));
  }
  return out;
}

Binary opencv(const cv::Ptr<cv::Feature2D>& detector, const cv::Mat& img, bool zero_angles) {
  std::vector<cv::KeyPoint> kps;
  detector->detect(img, kps);
  if (zero_angles)
    for (auto& k : kps) k.angle = 0;  // ORB then describes them upright
  Binary out;
  detector->compute(img, kps, out.descriptors);
  for (const auto& k : kps) out.x.push_back(k.pt.x);
  return out;
}

/// The shift of b's content against a's (x in b - x in a), by the fullest 10 px bin of the
/// mutual nearest neighbours' displacements; nullopt without matches.
std::optional<double> voted_shift(const Binary& a, const Binary& b) {
  if (a.x.empty() || b.x.empty()) return std::nullopt;
  std::vector<cv::DMatch> m;
  cv::BFMatcher(cv::NORM_HAMMING, /*crossCheck=*/true).match(a.descriptors, b.descriptors, m);
  std::map<int, int> votes;
  for (const auto& d : m)
    ++votes[static_cast<int>(std::floor((b.x[d.trainIdx] - a.x[d.queryIdx]) / 10.0))];
  if (votes.empty()) return std::nullopt;
  auto best = votes.begin();
  for (auto it = votes.begin(); it != votes.end(); ++it)
    if (it->second > best->second) best = it;
  return best->first * 10.0 + 5.0;
}

struct Registration {
  int pairs = 0, wrong = 0, wrong_flipped = 0;
  double error_percent() const { return 100.0 * wrong / pairs; }
};

Registration register_seasons(const std::filesystem::path& dir, const Extractor& extract) {
  std::ifstream f(dir / "season_01" / "displacements.txt");
  std::vector<double> dx;
  double x, y;
  while (f >> x >> y) dx.push_back(x);
  Registration r;
  for (int i = 0; i < static_cast<int>(dx.size()); ++i) {
    const cv::Mat autumn = test::grief_image(dir / "season_00", i),
                  snow = test::grief_image(dir / "season_01", i);
    if (autumn.empty() || snow.empty()) continue;
    const auto shift = voted_shift(extract(autumn), extract(snow));
    ++r.pairs;
    r.wrong += !shift || std::abs(*shift - dx[i]) > 35;
    r.wrong_flipped += !shift || std::abs(-*shift - dx[i]) > 35;
  }
  return r;
}

TEST(CrossSeason, FrontendRegistersGriefSeasonsAgainstOrbAndAkaze) {
  RETRACE_REQUIRE_DATA("grief-seasons");
  const std::vector<std::pair<std::string, Extractor>> methods = {
      {"retrace (4 levels, default)", [](const cv::Mat& m) { return ours(m, 4); }},
      {"retrace (1 level)", [](const cv::Mat& m) { return ours(m, 1); }},
      {"retrace (describe_scale 0.5)", [](const cv::Mat& m) { return ours(m, 4, 0.5); }},
      {"retrace (describe_scale 0.5, 2000)",
       [](const cv::Mat& m) { return ours(m, 4, 0.5, 2000); }},
      {"OpenCV ORB upright (1000)",
       [orb = cv::ORB::create(1000)](const cv::Mat& m) { return opencv(orb, m, true); }},
      {"OpenCV AKAZE upright", [ak = cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB_UPRIGHT)](
                                   const cv::Mat& m) { return opencv(ak, m, false); }}};
  std::map<std::string, Registration> got;
  for (const auto& [name, extract] : methods) {
    const Registration r = register_seasons(data_dir, extract);
    got[name] = r;
    std::printf("grief-seasons autumn vs snow, %-34s %3d pairs, %5.1f %% wrong (> 35 px)\n",
                name.c_str(), r.pairs, r.error_percent());
  }
  const Registration& def = got["retrace (4 levels, default)"];
  ASSERT_EQ(def.pairs, 101);
  RecordProperty("retrace_error_percent", static_cast<int>(std::lround(def.error_percent())));
  // The ground truth's sign (dx = x in season_01 - x in season_00) is ours.
  EXPECT_LT(def.wrong, def.wrong_flipped);
  // Coarser descriptors register many more pairs across the seasons (43 wrong against 27 when
  // measured): at least 10 fewer wrong, so that the setting's reason to exist is checked.
  EXPECT_LE(got["retrace (describe_scale 0.5)"].wrong, def.wrong - 10);
  // Far better than chance across seasons, for our frontend and for both baselines.
  for (const auto& [name, r] : got) EXPECT_LT(r.error_percent(), 50.0) << name;
}

}  // namespace
}  // namespace retrace
