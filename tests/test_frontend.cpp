#include "retrace/config/yaml.hpp"
#include "retrace/features/frontend.hpp"
#include "retrace/io/run_dir.hpp"
#include "retrace/network/mission_runner.hpp"
#include "retrace/repeat/repeater.hpp"
#include "retrace/teach/teacher.hpp"
#include "support/scratch.hpp"

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <set>
#include <thread>

using namespace retrace;

namespace {
cv::Mat textured(int w, int h, uint64_t seed) {
  cv::Mat img(h, w, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  return img;
}

/// The same features: keypoints (position, score, level) and descriptors, in the same order.
bool same_features(const FrameFeatures& a, const FrameFeatures& b) {
  if (a.size() != b.size() || a.descriptors != b.descriptors) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a.keypoints[i].x != b.keypoints[i].x || a.keypoints[i].y != b.keypoints[i].y ||
        a.keypoints[i].score != b.keypoints[i].score ||
        a.keypoints[i].level != b.keypoints[i].level)
      return false;
  return true;
}
}  // namespace

TEST(Frontend, GridFilterKeepsTheBestPerCell) {
  std::vector<Keypoint> pts{{5, 5, 1}, {6, 6, 3}, {7, 7, 2}, {25, 5, 1}, {45, 45, 9}};
  const auto kept = grid_filter(pts, 60, 60, 20, 1);
  EXPECT_EQ(kept, (std::vector<size_t>{1, 3, 4}));
  EXPECT_EQ(grid_filter(pts, 60, 60, 20, 2).size(), 4u);
}

TEST(Frontend, CapsAndSpreadsFeaturesAndIsDeterministic) {
  const cv::Mat img = textured(640, 480, 3);
  FrontendConfig cfg;
  cfg.max_features = 500;
  cfg.pyramid_levels = 1;
  Frontend fe(cfg);
  const FrameFeatures a = fe.extract(img), b = fe.extract(img);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_LE(a.size(), 500u);
  EXPECT_GE(a.size(), 450u);
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a.descriptors[i], b.descriptors[i]);
  // Spread: every cell of the 8x6 grid holds some of the features.
  std::vector<int> cells(48, 0);
  for (const auto& k : a.keypoints)
    cells[std::min(5, static_cast<int>(k.y) / 80) * 8 + std::min(7, static_cast<int>(k.x) / 80)]++;
  EXPECT_EQ(std::count(cells.begin(), cells.end(), 0), 0);
}

// The adaptive threshold is applied to one low-threshold detection; the corners must be those a
// detection at the chosen threshold finds (OpenCV's FAST on the whole image, border dropped).
TEST(Frontend, AdaptiveThresholdKeepsWhatADetectionAtThatThresholdFinds) {
  cv::Mat img = textured(320, 240, 9);
  img = img / 4 + 96;     // low contrast: the default threshold (20) finds too few corners
  const int border = 17;  // the 31x31 BRIEF patch and a pixel of margin each side
  auto describable = [&](int th) {
    std::vector<cv::KeyPoint> raw;
    cv::FAST(img, raw, th, true);
    std::set<std::pair<int, int>> out;
    for (const auto& k : raw)
      if (k.pt.x >= border && k.pt.y >= border && k.pt.x < img.cols - border &&
          k.pt.y < img.rows - border)
        out.insert({static_cast<int>(k.pt.x), static_cast<int>(k.pt.y)});
    return out;
  };
  const auto at20 = describable(20), at10 = describable(10);
  ASSERT_LT(at20.size() + 20, at10.size());
  FrontendConfig cfg;
  cfg.pyramid_levels = 1;
  cfg.max_features = static_cast<int>(at10.size());  // too many for 20, enough for 10: picks 10
  std::set<std::pair<int, int>> got;
  for (const auto& k : Frontend(cfg).extract(img).keypoints)
    got.insert({static_cast<int>(k.x), static_cast<int>(k.y)});
  // Every corner at 10 is kept; any extra one sits on the border line, where the whole-image
  // detection's non-maximum suppression saw a stronger neighbour just outside.
  for (const auto& p : at10) EXPECT_TRUE(got.count(p)) << p.first << "," << p.second;
  for (const auto& p : got) {
    if (at10.count(p)) continue;
    EXPECT_TRUE(p.first == border || p.second == border || p.first == img.cols - border - 1 ||
                p.second == img.rows - border - 1)
        << p.first << "," << p.second;
  }
  EXPECT_LE(got.size(), at10.size() + 10);
}

TEST(Frontend, FeaturesDoNotDependOnTheImagesBefore) {
  // Each level remembers whether the last image needed the low FAST threshold, to run that
  // detection first: a cost choice that must not change any feature. A low-contrast image (needs
  // the fallback at every level) and a textured one (does not), extracted in either order on one
  // thread, must give what each gives on a fresh thread.
  const cv::Mat poor = cv::Mat(textured(640, 480, 4) / 8 + 100);
  // Strong corners on the left only: enough at the default threshold, while the grid spread
  // would take weak ones on the right if the threshold were lowered.
  cv::Mat rich = poor.clone();
  textured(320, 480, 3).copyTo(rich(cv::Rect(0, 0, 320, 480)));
  const Frontend fe;
  auto on_fresh_thread = [&](const std::vector<cv::Mat>& images) {
    std::vector<FrameFeatures> out;
    std::thread([&] {
      for (const cv::Mat& img : images) out.push_back(fe.extract(img));
    }).join();
    return out;
  };
  const FrameFeatures rich_fresh = on_fresh_thread({rich})[0];
  const FrameFeatures poor_fresh = on_fresh_thread({poor})[0];
  const auto rich_then_poor = on_fresh_thread({rich, poor, rich});
  const auto poor_then_rich = on_fresh_thread({poor, rich, poor});
  EXPECT_TRUE(same_features(rich_then_poor[1], poor_fresh));
  EXPECT_TRUE(same_features(rich_then_poor[2], rich_fresh));
  EXPECT_TRUE(same_features(poor_then_rich[1], rich_fresh));
  EXPECT_TRUE(same_features(poor_then_rich[2], poor_fresh));
  // The two images do take different detections: the poor one's weakest corner is below the
  // default threshold, the rich one's is not, though its right half has weaker ones.
  auto weakest = [](const FrameFeatures& f) {
    float m = 1e9f;
    for (const auto& k : f.keypoints) m = std::min(m, k.score);
    return m;
  };
  EXPECT_LT(weakest(poor_fresh), FrontendConfig{}.fast_threshold);
  EXPECT_GE(weakest(rich_fresh), FrontendConfig{}.fast_threshold);
}

TEST(Frontend, LevelsOnSeveralThreadsGiveTheSameFeatures) {
  // `threads` shares the pyramid levels out over OpenCV's pool: the features must be those of
  // one thread, in the same order, for any thread count and level count.
  const int pool = cv::getNumThreads();
  cv::setNumThreads(4);
  cv::Mat poor = cv::Mat(textured(640, 480, 8) / 8 + 100);
  textured(300, 480, 7).copyTo(poor(cv::Rect(0, 0, 300, 480)));
  for (const cv::Mat& img : {textured(640, 480, 6), poor})
    for (const int levels : {4, 8}) {
      FrontendConfig cfg;
      cfg.pyramid_levels = levels;
      const FrameFeatures one = Frontend(cfg).extract(img);
      ASSERT_GT(one.size(), 500u);
      for (const int threads : {2, 3, 4}) {
        cfg.threads = threads;
        const FrameFeatures many = Frontend(cfg).extract(img);
        EXPECT_TRUE(same_features(many, one)) << levels << " levels, " << threads << " threads";
      }
    }
  cv::setNumThreads(pool);
  FrontendConfig bad;
  bad.threads = 0;
  EXPECT_THROW(Frontend{bad}, InputError);
}

TEST(Frontend, BriefSmoothingIsOpenCvsGaussianAtEveryWidth) {
  // Some widths are blurred as a copy widened by mirrored columns: at every width (each residue
  // modulo 64, both paths) the result must be cv::GaussianBlur's to the grey level.
  const cv::Mat big = textured(720, 60, 5);
  size_t widened = 0;
  for (int w = 40; w <= 720; w += 7) {
    const cv::Mat img = big(cv::Rect(0, 0, w, 60)).clone();
    cv::Mat expected;
    cv::GaussianBlur(img, expected, cv::Size(9, 9), 2.0, 2.0, cv::BORDER_REFLECT);
    const cv::Mat got = detail::brief_smoothing(img);
    ASSERT_EQ(got.size(), img.size());
    EXPECT_EQ(cv::norm(got, expected, cv::NORM_INF), 0.0) << "width " << w;
    widened += got.isSubmatrix();
  }
  EXPECT_GT(widened, 50u);  // most widths took the widened path
}

TEST(Frontend, DescriptorsSurviveSmallShiftsButNotOtherImages) {
  const cv::Mat img = textured(320, 240, 5);
  cv::Mat shifted;
  const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, 4, 0, 1, 2);
  cv::warpAffine(img, shifted, M, img.size());
  FrontendConfig cfg;
  cfg.pyramid_levels = 1;  // an integer shift moves level-0 patches exactly
  Frontend fe(cfg);
  const auto a = fe.extract(img), b = fe.extract(shifted), c = fe.extract(textured(320, 240, 6));
  int same = 0, total = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < b.size(); ++j)
      if (std::abs(b.keypoints[j].x - a.keypoints[i].x - 4) < 0.5 &&
          std::abs(b.keypoints[j].y - a.keypoints[i].y - 2) < 0.5) {
        ++total;
        same += hamming(a.descriptors[i], b.descriptors[j]) < 40;
      }
  }
  ASSERT_GT(total, 50);
  EXPECT_GT(static_cast<double>(same) / total, 0.9);
  double random_mean = 0;
  for (size_t i = 0; i < 100 && i < a.size() && i < c.size(); ++i)
    random_mean += hamming(a.descriptors[i], c.descriptors[i]);
  EXPECT_GT(random_mean / 100, 100);  // unrelated descriptors differ in about half their bits
}

// describe_scale < 1: the same corners, described on a coarser image, so that BRIEF compares
// larger areas. Fine detail that changes (here pixel noise; across seasons leaves and snow)
// then flips fewer bits, and unrelated patches still differ in about half of them.
TEST(Frontend, CoarseDescriptorsKeepTheCornersAndSurviveFineDetailChange) {
  // A scene of overlapping boxes (its corners are the boxes'), seen twice with a different fine
  // texture over it, as a season changes the surface of what stays in place.
  cv::Mat scene(480, 640, CV_8UC1, cv::Scalar(128));
  cv::RNG rng(11);
  for (int i = 0; i < 120; ++i) {
    const cv::Point p(rng.uniform(0, 640), rng.uniform(0, 480));
    cv::rectangle(scene, cv::Rect(p, cv::Size(rng.uniform(15, 80), rng.uniform(15, 80))),
                  cv::Scalar(rng.uniform(0, 256)), cv::FILLED);
  }
  const auto with_detail = [&](uint64_t seed) {
    cv::Mat detail(scene.size(), CV_16S), wide, out;
    cv::RNG(seed).fill(detail, cv::RNG::NORMAL, 0, 30);
    cv::GaussianBlur(detail, detail, cv::Size(5, 5), 1.0);
    scene.convertTo(wide, CV_16S);
    cv::Mat(wide + detail).convertTo(out, CV_8U);  // saturating
    return out;
  };
  const cv::Mat img = with_detail(12), noisy = with_detail(13);
  FrontendConfig fine_cfg;
  FrontendConfig coarse_cfg = fine_cfg;
  coarse_cfg.describe_scale = 0.5;
  const Frontend fine(fine_cfg), coarse(coarse_cfg);
  const FrameFeatures a_fine = fine.extract(img), a_coarse = coarse.extract(img);
  const FrameFeatures b_fine = fine.extract(noisy), b_coarse = coarse.extract(noisy);
  ASSERT_EQ(a_fine.size(), a_coarse.size());
  for (size_t i = 0; i < a_fine.size(); ++i) {
    EXPECT_EQ(a_fine.keypoints[i].x, a_coarse.keypoints[i].x);
    EXPECT_EQ(a_fine.keypoints[i].y, a_coarse.keypoints[i].y);
    EXPECT_EQ(a_fine.keypoints[i].level, a_coarse.keypoints[i].level);
  }
  EXPECT_NE(a_fine.descriptors, a_coarse.descriptors);
  // Mean bits flipped by the noise, over the corners found in both images at the same place.
  const auto flipped = [](const FrameFeatures& a, const FrameFeatures& b, int& pairs) {
    double sum = 0;
    pairs = 0;
    for (size_t i = 0; i < a.size(); ++i)
      for (size_t j = 0; j < b.size(); ++j)
        if (a.keypoints[i].level == b.keypoints[j].level &&
            std::abs(a.keypoints[i].x - b.keypoints[j].x) < 0.5f &&
            std::abs(a.keypoints[i].y - b.keypoints[j].y) < 0.5f) {
          sum += hamming(a.descriptors[i], b.descriptors[j]);
          ++pairs;
        }
    return pairs ? sum / pairs : 0.0;
  };
  int n_fine = 0, n_coarse = 0;
  const double bits_fine = flipped(a_fine, b_fine, n_fine),
               bits_coarse = flipped(a_coarse, b_coarse, n_coarse);
  std::printf(
      "fine detail changed: %.1f bits flipped at describe_scale 0.5, %.1f at 1 (%d corners)\n",
      bits_coarse, bits_fine, n_fine);
  ASSERT_GT(n_fine, 50);
  ASSERT_EQ(n_fine, n_coarse);  // the same corners
  EXPECT_LT(bits_coarse, 0.8 * bits_fine) << bits_coarse << " vs " << bits_fine << " bits";
  const FrameFeatures other = coarse.extract(textured(640, 480, 14));
  double unrelated = 0;
  const size_t n = std::min<size_t>({100, a_coarse.size(), other.size()});
  for (size_t i = 0; i < n; ++i)
    unrelated += hamming(a_coarse.descriptors[i], other.descriptors[i]);
  EXPECT_GT(unrelated / static_cast<double>(n), 100);
  // Out of range, or with ORB (which describes at its own scale), the key is named.
  for (const char* yaml :
       {"describe_scale: 0", "describe_scale: 1.5", "{descriptor: orb, describe_scale: 0.5}"}) {
    FrontendConfig fc;
    try {
      load_config(YAML::Load(yaml), fc, "frontend.yaml");
      const Frontend checked(fc);
      ADD_FAILURE() << yaml << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("describe_scale"), std::string::npos) << e.what();
    }
  }
}

TEST(Frontend, BadInputGetsClearErrors) {
  Frontend fe;
  EXPECT_THROW(fe.extract(cv::Mat()), InputError);
  EXPECT_THROW(fe.extract(cv::Mat(480, 640, CV_8UC3)), InputError);
  EXPECT_THROW(fe.extract(cv::Mat(10, 10, CV_8UC1)), InputError);
  // The descriptor type is an enum; a config naming another one is refused, naming the key.
  FrontendConfig fc;
  try {
    load_config(YAML::Load("descriptor: sift"), fc, "frontend.yaml");
    ADD_FAILURE() << "descriptor 'sift' accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("descriptor"), std::string::npos) << what;
    EXPECT_NE(what.find("sift"), std::string::npos) << what;
  }
  load_config(YAML::Load("descriptor: orb"), fc);
  EXPECT_EQ(fc.descriptor, DescriptorType::Orb);
  EXPECT_EQ(Frontend(fc).descriptor_type(), DescriptorType::Orb);
  EXPECT_NE(to_yaml_string(fc).find("descriptor: orb"), std::string::npos);
}

TEST(Config, YamlRoundTripAndUnknownValues) {
  RepeatConfig c;
  c.planner.candidates = 31;
  c.goals.single_goal = true;
  c.localizer.match.radius_px = 22;
  const YAML::Node y = to_yaml(c);
  RepeatConfig d;
  load_config(YAML::Load(to_yaml_string(c)), d);
  EXPECT_EQ(d.planner.candidates, 31);
  EXPECT_TRUE(d.goals.single_goal);
  EXPECT_EQ(d.localizer.match.radius_px, 22);
  EXPECT_EQ(to_yaml_string(d), to_yaml_string(c));
  TeachConfig t;
  EXPECT_THROW(load_config(YAML::Load("keyframe_every: [1, 2]"), t), InputError);
}

TEST(RunDir, MissingOrBrokenRunDirectoriesGiveErrors) {
  const test::ScratchDir scratch("bad_run");
  const auto dir = scratch / "run";
  EXPECT_THROW(RunDir{dir}, InputError);
  std::filesystem::create_directories(dir);
  EXPECT_THROW(RunDir{dir}, InputError);  // no calibration
  Calibration c;
  save_calibration(dir / "calibration.json", c);
  EXPECT_THROW(RunDir{dir}, InputError);  // no frames
  std::ofstream(dir / "frames.csv")
      << "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n0,0,nan,0,0,,,\n";
  EXPECT_EQ(RunDir{dir}.non_finite_odometry(), 1);  // NaN pose: kept, counted, skipped by teach
  std::ofstream(dir / "frames.csv")
      << "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n0,0,zero,0,0,,,\n";
  EXPECT_THROW(RunDir{dir}, InputError);  // not a number at all
  std::ofstream(dir / "frames.csv")
      << "index,time_s,odom_x,odom_y,odom_yaw,gt_x,gt_y,gt_yaw\n0,0,0,0,0,,,\n";
  const RunDir ok(dir);
  EXPECT_EQ(ok.frames().size(), 1u);
  EXPECT_THROW(ok.left(0), InputError);  // image missing
}

namespace {
/// Two keyframes of one feature each, and a vocabulary of two words: the least a Repeater runs on.
Map two_keyframe_map() {
  Map map(PinholeCamera{}, SE3::Identity());
  Keyframe k;
  k.features.points.push_back({0, 0, 2});
  k.features.pixels.push_back({320, 240});
  k.features.descriptors.push_back({1, 2, 3, 4});
  map.add(k);
  map.add(k);
  return map;
}

Vocabulary two_word_vocabulary() {
  VocabularyParams p;
  p.branching = 2, p.depth = 1;
  return Vocabulary::train({{{1, 2, 3, 4}, {5, 6, 7, 8}}}, p);
}
}  // namespace

// A map whose descriptors were computed otherwise than the repeat's frontend computes its own
// matches nothing: refused before the first step, naming both; so is a vocabulary of the other
// descriptor type, at teach and at repeat.
TEST(Repeater, RefusesAMapOrVocabularyOfOtherDescriptors) {
  Map map = two_keyframe_map();
  map.descriptors.describe_scale = 0.5;
  const Vocabulary voc = two_word_vocabulary();
  StereoCamera cam;
  try {
    Repeater rep(map, voc, cam, LaserGeometry{});
    ADD_FAILURE() << "a map of describe_scale 0.5 repeated at 1";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("brief at describe_scale 0.5"), std::string::npos) << what;
    EXPECT_NE(what.find("brief at describe_scale 1"), std::string::npos) << what;
  }
  RepeatConfig same;
  same.frontend.describe_scale = 0.5;
  EXPECT_NO_THROW(Repeater(map, voc, cam, LaserGeometry{}, same));
  // A mission on a network of such routes: refused when it is set up, before any locating.
  RouteNetwork net = RouteNetwork::of(map);
  const NodeRef end{0, map.keyframes().back().id};
  EXPECT_THROW(MissionRunner(net, end, voc, cam, LaserGeometry{}, RepeatConfig{}), InputError);
  EXPECT_NO_THROW(MissionRunner(net, end, voc, cam, LaserGeometry{}, same));
  map.descriptors = {DescriptorType::Orb, 1.0};
  RepeatConfig orb;
  orb.frontend.descriptor = DescriptorType::Orb;
  EXPECT_THROW(Repeater(map, voc, cam, LaserGeometry{}, orb), InputError);  // a BRIEF vocabulary
  TeachConfig teach;
  teach.frontend.descriptor = DescriptorType::Orb;
  EXPECT_THROW(Teacher(voc, cam, SE3::Identity(), teach), InputError);
  teach.frontend = {};
  teach.frontend.describe_scale = 0.5;
  EXPECT_EQ(Teacher(voc, cam, SE3::Identity(), teach).finish().descriptors,
            (DescriptorSettings{DescriptorType::Brief, 0.5}));
}

TEST(Repeater, MissingSensorsGiveASafeStop) {
  Map map = two_keyframe_map();
  const Vocabulary voc = two_word_vocabulary();
  StereoCamera cam;
  Repeater rep(map, voc, cam, LaserGeometry{});
  RepeatInput in;  // no image, no scan
  in.odom = {0, 0, 0};
  RepeatOutput out = rep.step(in);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_EQ(out.w, 0.0);
  in.odom.x = std::numeric_limits<double>::quiet_NaN();
  LaserScan scan;
  in.scan = &scan;
  out = rep.step(in);
  EXPECT_EQ(out.v, 0.0);
  EXPECT_NE(out.message.find("odometry"), std::string::npos);
}
