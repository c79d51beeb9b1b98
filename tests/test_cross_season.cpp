// Cross-season registration on real images, by the protocol of the GRIEF paper (Krajnik et al.,
// RAS 2017) on the shared grief-seasons set: for each of its 101 places the autumn and the snow
// image are matched (mutual nearest neighbours by Hamming distance), the horizontal
// displacements of the matches are voted into 10 px bins, and the fullest bin's centre is the
// estimated shift; a pair is wrong when that is more than 35 px from the ground truth. Our
// frontend (as configured by default, and on one pyramid level) against OpenCV's ORB and AKAZE,
// both upright (a ground robot's camera does not roll), on the same pairs.
#include "retrace/bow/database.hpp"
#include "retrace/bow/vocabulary.hpp"
#include "retrace/features/frontend.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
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

/// The descriptors as OpenCV's matchers take them: one row of bytes each.
cv::Mat descriptor_rows(const FrameFeatures& f) {
  cv::Mat m(static_cast<int>(f.size()), sizeof(Descriptor), CV_8U);
  for (size_t i = 0; i < f.size(); ++i)
    std::memcpy(m.ptr(static_cast<int>(i)), f.descriptors[i].data(), sizeof(Descriptor));
  return m;
}

Binary ours(const cv::Mat& img, int levels, double describe_scale = 1.0, int max_features = 1000) {
  FrontendConfig cfg;
  cfg.max_features = max_features;
  cfg.pyramid_levels = levels;
  cfg.describe_scale = describe_scale;
  const FrameFeatures f = Frontend(cfg).extract(img);
  Binary out;
  out.descriptors = descriptor_rows(f);
  for (const Keypoint& k : f.keypoints) out.x.push_back(k.x);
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

// ---- Place recognition across seasons and vocabularies ----------------------------------------

/// One image's features and its word vector under the vocabulary being measured.
struct SeenPlace {
  FrameFeatures f;
  BowVector v;
};

/// Geometric verification of a candidate for images without depth: RANSAC fundamental-matrix
/// inliers (3 px) among mutual nearest neighbours within 80 bits.
int epipolar_inliers(const FrameFeatures& a, const FrameFeatures& b) {
  std::vector<cv::DMatch> m;
  cv::BFMatcher(cv::NORM_HAMMING, true).match(descriptor_rows(a), descriptor_rows(b), m);
  std::vector<cv::Point2f> p, q;
  for (const auto& d : m)
    if (d.distance < 80) {
      p.emplace_back(a.keypoints[d.queryIdx].x, a.keypoints[d.queryIdx].y);
      q.emplace_back(b.keypoints[d.trainIdx].x, b.keypoints[d.trainIdx].y);
    }
  if (p.size() < 8) return 0;
  std::vector<uchar> inlier;
  cv::setRNGSeed(1);  // the test's, not the library's
  cv::findFundamentalMat(p, q, cv::FM_RANSAC, 3.0, 0.99, inlier);
  return static_cast<int>(std::count(inlier.begin(), inlier.end(), 1));
}

struct Ranked {
  int queries = 0, top1 = 0, top3 = 0, reranked_top1 = 0, reranked_top3 = 0;
  std::string text() const {
    char b[160];
    std::snprintf(b, sizeof b, "top-1 %5.1f %%, top-3 %5.1f %%; re-ranked %5.1f %%, %5.1f %%",
                  100.0 * top1 / queries, 100.0 * top3 / queries, 100.0 * reranked_top1 / queries,
                  100.0 * reranked_top3 / queries);
    return b;
  }
};

/// Each query against the database (entries `allowed`), a hit when `correct`; the 10 best by
/// BoW score re-ranked by epipolar inliers.
Ranked rank(const std::vector<SeenPlace>& db, const std::vector<SeenPlace>& queries,
            const Vocabulary& voc, const std::function<bool(size_t, EntryId)>& correct,
            const std::function<bool(size_t, EntryId)>& allowed) {
  BowDatabase d(&voc);
  for (const auto& p : db) d.add(p.v);
  Ranked r;
  for (size_t i = 0; i < queries.size(); ++i) {
    QueryOptions o;
    o.max_results = 10;
    o.accept = [&](EntryId e) { return allowed(i, e); };
    const auto res = d.query(queries[i].v, o);
    ++r.queries;
    for (size_t k = 0; k < res.size() && k < 3; ++k)
      if (correct(i, res[k].entry)) {
        r.top1 += k == 0, ++r.top3;
        break;
      }
    std::vector<std::pair<int, EntryId>> by_inliers;
    for (const auto& c : res)
      by_inliers.push_back({-epipolar_inliers(queries[i].f, db[c.entry].f), c.entry});
    std::stable_sort(by_inliers.begin(), by_inliers.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t k = 0; k < by_inliers.size() && k < 3; ++k)
      if (correct(i, by_inliers[k].second)) {
        r.reranked_top1 += k == 0, ++r.reranked_top3;
        break;
      }
  }
  return r;
}

// SeenPlace recognition on the shared real sets with the shipped vocabulary (simulated images) and
// one trained on real images (rtabmap-loops, BSD licence), with the default descriptors and
// with describe_scale 0.5; before and after re-ranking the 10 best BoW candidates by epipolar
// inliers. grief-seasons: each snow image against the 101 autumn ones, a hit the same place
// (chance 1 %); rtabmap-loops: the revisits of images 41-84 against the images before the 10 just
// before (samples_GT.bmp); KITTI: odd frames against even ones, a hit a neighbouring frame.
TEST(CrossSeason, PlaceRecognitionAcrossSeasonsAndVocabularies) {
  RETRACE_REQUIRE_DATA("grief-seasons");
  const auto rtab_dir = test::shared_data() / "rtabmap-loops";
  const auto kitti_dir = test::shared_data() / "kitti-stereo-seq1";
  if (!std::filesystem::exists(rtab_dir) || !std::filesystem::exists(kitti_dir))
    GTEST_SKIP() << "rtabmap-loops or kitti-stereo-seq1 missing";
  const cv::Mat gt = cv::imread((rtab_dir / "samples_GT.bmp").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(gt.rows, 84);
  const auto kitti = test::load_kitti(kitti_dir);
  for (const double scale : {1.0, 0.5}) {
    FrontendConfig fc;
    fc.describe_scale = scale;
    const Frontend fe(fc);
    auto place = [&](const cv::Mat& img) { return SeenPlace{fe.extract(img), {}}; };
    std::vector<SeenPlace> autumn, snow, rtab, even, odd;
    for (int i = 0; i < 101; ++i) {
      autumn.push_back(place(test::grief_image(data_dir / "season_00", i)));
      snow.push_back(place(test::grief_image(data_dir / "season_01", i)));
    }
    for (int i = 1; i <= 84; ++i)
      rtab.push_back(place(
          cv::imread((rtab_dir / (std::to_string(i) + ".jpg")).string(), cv::IMREAD_GRAYSCALE)));
    for (int i = 0; i < 51; ++i) (i % 2 ? odd : even).push_back(place(kitti.left(i)));
    std::vector<std::vector<Descriptor>> training;
    for (const auto& p : rtab) training.push_back(p.f.descriptors);
    VocabularyParams vp;
    vp.depth = 4;  // k = 10, L = 4, as the shipped one
    const std::vector<std::pair<std::string, Vocabulary>> vocabularies = {
        {"shipped (simulated)",
         Vocabulary::load(std::string(RETRACE_SOURCE_DIR) + "/data/vocab/default.rvoc")},
        {"trained on rtabmap-loops", Vocabulary::train(training, vp)}};
    for (const auto& [name, voc] : vocabularies) {
      for (auto* set : {&autumn, &snow, &rtab, &even, &odd})
        for (auto& p : *set) p.v = voc.transform(p.f.descriptors);
      const auto any = [](size_t, EntryId) { return true; };
      const Ranked seasons = rank(
          autumn, snow, voc, [](size_t q, EntryId e) { return e == q; }, any);
      const std::vector<SeenPlace> revisits(rtab.begin() + 40, rtab.end());
      const Ranked loops = rank(
          rtab, revisits, voc,
          [&](size_t q, EntryId e) {
            return gt.at<uint8_t>(static_cast<int>(q) + 40, static_cast<int>(e)) > 0;
          },
          [](size_t q, EntryId e) { return e + 11 <= q + 40; });
      const Ranked driving = rank(
          even, odd, voc, [](size_t q, EntryId e) { return e == q || e == q + 1; }, any);
      std::printf("describe_scale %.1f, vocabulary %s (%zu words):\n", scale, name.c_str(),
                  voc.size());
      std::printf("  grief-seasons snow vs autumn  %s\n", seasons.text().c_str());
      std::printf("  rtabmap-loops revisits        %s\n", loops.text().c_str());
      std::printf("  KITTI odd vs even frames      %s\n", driving.text().c_str());
      // Revisits under the same light are found with either vocabulary, before and after.
      EXPECT_GE(loops.top1, 0.9 * loops.queries) << name;
      EXPECT_GE(loops.reranked_top1, 0.9 * loops.queries) << name;
      EXPECT_GE(driving.top1, 0.95 * driving.queries) << name;
      // Across seasons, above chance (1 % top-1, 3 % top-3) and no more than that is asserted.
      EXPECT_GE(seasons.top3, 4) << name;
    }
  }
}

}  // namespace
}  // namespace retrace
