// Plots: start and end marks, grid and scale bar, loop edges drawn apart from the chain, and the
// ground truth drawn where the map has it. Checked on the pixels of a crafted map's plot.
#include "retrace/viz/map_plot.hpp"

#include <gtest/gtest.h>

using namespace retrace;

namespace {

namespace pc = plot_colour;

double colour_distance(const cv::Vec3b& p, const cv::Scalar& c) {
  return std::sqrt(std::pow(p[0] - c[0], 2) + std::pow(p[1] - c[1], 2) + std::pow(p[2] - c[2], 2));
}

/// Pixels within `r` of `at` whose colour is within 40 of `c`.
int pixels_of(const cv::Mat& img, const cv::Point& at, int r, const cv::Scalar& c) {
  int n = 0;
  for (int v = at.y - r; v <= at.y + r; ++v)
    for (int u = at.x - r; u <= at.x + r; ++u)
      if (u >= 0 && v >= 0 && u < img.cols && v < img.rows &&
          colour_distance(img.at<cv::Vec3b>(v, u), c) < 40)
        ++n;
  return n;
}

SE3 T_robot_camera() {
  SE3 T = SE3::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return T;
}

/// Two parallel lanes 4 m apart: 11 keyframes 1 m apart east, a U-turn (right), 11 back west. The
/// map's chain turns 0.5 deg more per keyframe than the truth (drift); keyframes of the way back
/// have loop edges to the keyframe beside them on the way out.
struct Lanes {
  Map map;
  std::vector<Pose2> truth;
};

Lanes lanes(bool with_ground_truth) {
  std::vector<Pose2> truth;
  for (int i = 0; i <= 10; ++i) truth.push_back({1.0 * i, 0, 0});
  truth.push_back({11.5, -2, -M_PI / 2});
  for (int i = 10; i >= 0; --i) truth.push_back({1.0 * i, -4, M_PI});
  Lanes l{Map(PinholeCamera{}, T_robot_camera()), truth};
  const SE3 T_rc = T_robot_camera();
  for (size_t i = 0; i < truth.size(); ++i) {
    Keyframe k;
    if (i > 0) {
      Pose2 step = Pose2::from_se3(truth[i - 1].to_se3().inverse() * truth[i].to_se3());
      step.yaw += 0.5 * M_PI / 180;  // drift
      k.T_prev_this = T_rc.inverse() * step.to_se3() * T_rc;
    }
    k.teach_odom = truth[i];
    if (with_ground_truth) k.teach_ground_truth = truth[i];
    l.map.add(std::move(k));
  }
  // Keyframe 12 + j (way back, x = 10 - j) beside keyframe 10 - j (way out).
  for (int j = 2; j <= 8; j += 3)
    l.map.set_loop(l.map.keyframes()[12 + j].id,
                   LoopEdge{l.map.keyframes()[10 - j].id, SE3::Identity(), 40});
  return l;
}

}  // namespace

TEST(Plots, MapPlotMarksStartEndLoopsAndGroundTruth) {
  const Lanes l = lanes(true);
  const auto pos = chain_positions(l.map);
  const auto gt = ground_truth_positions(l.map);
  ASSERT_EQ(gt.size(), l.map.size());
  const TopDownCanvas c = plot_map(l.map, "lanes");
  const cv::Mat& img = c.image();

  // Start: a green disc on the first keyframe; end: a red square on the last, and neither mark
  // at the other end.
  EXPECT_GE(pixels_of(img, c.px(pos.front()), 3, pc::kStart), 30);
  EXPECT_GE(pixels_of(img, c.px(pos.back()), 3, pc::kEnd), 30);
  EXPECT_EQ(pixels_of(img, c.px(pos.back()), 3, pc::kStart), 0);
  EXPECT_EQ(pixels_of(img, c.px(pos.front()), 3, pc::kEnd), 0);

  // Loop edges: dashed magenta between the lanes, where no chain is; chain edges are blue with
  // no magenta on them.
  for (const auto& k : l.map.keyframes()) {
    if (!k.loop) continue;
    const Vec2 a = pos[l.map.position(k.id)], b = pos[l.map.position(k.loop->target)];
    const cv::Point mid = c.px((a + b) / 2);
    EXPECT_GT(pixels_of(img, mid, 7, pc::kLoop), 5) << "loop edge of keyframe " << k.id.value;
    EXPECT_EQ(pixels_of(img, mid, 7, pc::kChain), 0);
    // Dashed: along the edge, loop-coloured and background pixels alternate.
    const Vec2 d = (b - a).normalized() / c.px_per_m();
    int on = 0, off = 0;
    for (int s = -15; s <= 15; ++s) {
      const cv::Point p = c.px((a + b) / 2 + d * s);
      (colour_distance(img.at<cv::Vec3b>(p), pc::kLoop) < 60 ? on : off)++;
    }
    EXPECT_GT(on, 5);
    EXPECT_GT(off, 5);
  }
  for (int i = 1; i <= 9; ++i) {
    const cv::Point mid = c.px((pos[i] + pos[i + 1]) / 2);
    EXPECT_GT(pixels_of(img, mid, 2, pc::kChain), 3) << "chain edge " << i;
    EXPECT_EQ(pixels_of(img, mid, 2, pc::kLoop), 0) << "chain edge " << i;
  }

  // Ground truth: drawn where the drifted chain is not (between keyframes 18 and 19 of the way
  // back the chain is more than half a metre off), and only when the map has it.
  const Vec2 gt_mid = (gt[18] + gt[19]) / 2;
  for (const Vec2& p : pos) ASSERT_GT((p - gt_mid).norm(), 0.5);
  EXPECT_GT(pixels_of(img, c.px(gt_mid), 2, pc::kGroundTruth), 2);
  const Lanes blind = lanes(false);
  EXPECT_TRUE(ground_truth_positions(blind.map).empty());
  const TopDownCanvas cb = plot_map(blind.map, "lanes");
  EXPECT_EQ(pixels_of(cb.image(), cb.px(gt_mid), 2, pc::kGroundTruth), 0);

  // A grid of light lines and a scale bar.
  int grid = 0;
  for (int u = 0; u < img.cols; ++u)
    grid += colour_distance(img.at<cv::Vec3b>(img.rows / 2, u), pc::kGrid) < 5;
  EXPECT_GE(grid, 3);
}

TEST(Plots, GridStepAndScaleBarLength) {
  TopDownCanvas c(Vec2(0, 0), Vec2(10, 5), 40);
  const double step = c.grid_and_scale_bar();
  EXPECT_EQ(step, 2.0);  // 1, 2 or 5 x 10^k, the first at least 80 px: 2 m at 40 px/m
  const cv::Mat& img = c.image();
  const int row = img.rows - 14;
  // The bar runs from x = 10 to 10 + 80 px, black.
  for (int u : {12, 50, 88})
    EXPECT_LT(colour_distance(img.at<cv::Vec3b>(row, u), pc::kScaleBar), 5);
  // Grid lines at 0, 2, 4, ... m: a vertical line at x = 4 m, none at x = 3 m.
  const cv::Point at4 = c.px({4, 2.5}), at3 = c.px({3, 2.5});
  EXPECT_LT(colour_distance(img.at<cv::Vec3b>(at4), pc::kGrid), 5);
  EXPECT_GT(colour_distance(img.at<cv::Vec3b>(at3), pc::kGrid), 20);
  TopDownCanvas big(Vec2(0, 0), Vec2(2000, 100), 40);  // scaled down to fit 2400 px
  EXPECT_EQ(big.grid_and_scale_bar(), 100.0);
}
