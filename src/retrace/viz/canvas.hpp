#pragma once
// A top-down drawing of a planar scene in metres, for plots of maps and runs.
#include "retrace/geometry/se3.hpp"

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace retrace {

/// Colours the plots share (BGR), so that a reader (and a test) can tell the marks apart.
namespace plot_colour {
inline const cv::Scalar kGrid{228, 228, 228};
inline const cv::Scalar kScaleBar{0, 0, 0};
inline const cv::Scalar kStart{0, 170, 0};  ///< green disc
inline const cv::Scalar kEnd{0, 0, 210};    ///< red square
inline const cv::Scalar kChain{200, 120, 0};
inline const cv::Scalar kLoop{200, 0, 200};  ///< magenta, dashed
inline const cv::Scalar kGroundTruth{90, 90, 90};
}  // namespace plot_colour

class TopDownCanvas {
 public:
  /// Canvas covering [min, max] (metres) with `px_per_m` pixels per metre and a margin.
  TopDownCanvas(Vec2 min, Vec2 max, double px_per_m = 40, int margin_px = 40);
  /// Bounds of a set of points, for sizing.
  static std::pair<Vec2, Vec2> bounds(const std::vector<Vec2>& pts, double pad = 1.0);

  cv::Point px(const Vec2& p) const;
  void line(const Vec2& a, const Vec2& b, cv::Scalar colour, int thickness = 1);
  /// A dashed line: `dash_px` drawn, `dash_px` left out, along the segment.
  void dashed_line(const Vec2& a, const Vec2& b, cv::Scalar colour, int thickness = 2,
                   int dash_px = 6);
  void polyline(const std::vector<Vec2>& pts, cv::Scalar colour, int thickness = 2);
  void dot(const Vec2& p, cv::Scalar colour, int radius = 3, bool filled = true);
  void rect(const Vec2& centre, double yaw, const Vec2& size, cv::Scalar colour, bool filled);
  void text(const Vec2& p, const std::string& s, cv::Scalar colour);
  /// A legend entry in the column right of the plot, stacked from the top.
  void legend(const std::string& label, cv::Scalar colour);
  /// Grid lines every 1, 2 or 5 x 10^k metres (about 100 px apart) and a scale bar of one grid
  /// step at the bottom left; draw it first, beneath the content. Returns the step in metres.
  double grid_and_scale_bar();
  /// The start (a green disc) and the end (a red square) of a path, with legend entries.
  void start_end(const Vec2& start, const Vec2& end);
  double px_per_m() const { return scale_; }
  void title(const std::string& s);
  void save(const std::filesystem::path& file) const;  ///< PNG; throws InputError on failure
  const cv::Mat& image() const { return img_; }

 private:
  static constexpr int kLegendWidth = 360;  ///< the legend's column, right of the plot
  Vec2 min_;
  double scale_;
  int margin_;
  int legend_rows_ = 0;
  cv::Mat img_;
};

}  // namespace retrace
