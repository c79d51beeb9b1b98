#pragma once
// A top-down drawing of a planar scene in metres, for plots of maps and runs.
#include "retrace/geometry/se3.hpp"

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace retrace {

class TopDownCanvas {
 public:
  /// Canvas covering [min, max] (metres) with `px_per_m` pixels per metre and a margin.
  TopDownCanvas(Vec2 min, Vec2 max, double px_per_m = 40, int margin_px = 40);
  /// Bounds of a set of points, for sizing.
  static std::pair<Vec2, Vec2> bounds(const std::vector<Vec2>& pts, double pad = 1.0);

  cv::Point px(const Vec2& p) const;
  void line(const Vec2& a, const Vec2& b, cv::Scalar colour, int thickness = 1);
  void polyline(const std::vector<Vec2>& pts, cv::Scalar colour, int thickness = 2);
  void dot(const Vec2& p, cv::Scalar colour, int radius = 3, bool filled = true);
  void rect(const Vec2& centre, double yaw, const Vec2& size, cv::Scalar colour, bool filled);
  void text(const Vec2& p, const std::string& s, cv::Scalar colour);
  /// A legend entry at the top-left, stacked.
  void legend(const std::string& label, cv::Scalar colour);
  void title(const std::string& s);
  void save(const std::filesystem::path& file) const;  ///< PNG; throws InputError on failure
  const cv::Mat& image() const { return img_; }

 private:
  Vec2 min_;
  double scale_;
  int margin_;
  int legend_rows_ = 0;
  cv::Mat img_;
};

}  // namespace retrace
