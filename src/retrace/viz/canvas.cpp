#include "retrace/viz/canvas.hpp"

#include "retrace/common/binary_io.hpp"

#include "retrace/common/config.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace retrace {

TopDownCanvas::TopDownCanvas(Vec2 min, Vec2 max, double px_per_m, int margin_px)
    : min_(min), scale_(px_per_m), margin_(margin_px) {
  const Vec2 size = (max - min).cwiseMax(Vec2(1, 1));
  // Keep the image a sensible size whatever the extent.
  const double longest = std::max(size.x(), size.y()) * scale_;
  if (longest > 2400) scale_ *= 2400 / longest;
  const int w = static_cast<int>(size.x() * scale_) + 2 * margin_ + kLegendWidth;
  // At least tall enough for a legend of ten entries.
  const int h = std::max(static_cast<int>(size.y() * scale_) + 2 * margin_ + 30, 45 + 18 * 10);
  img_ = cv::Mat(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
}

std::pair<Vec2, Vec2> TopDownCanvas::bounds(const std::vector<Vec2>& pts, double pad) {
  Vec2 lo(1e9, 1e9), hi(-1e9, -1e9);
  for (const auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  if (pts.empty()) lo = Vec2(-1, -1), hi = Vec2(1, 1);
  return {lo - Vec2(pad, pad), hi + Vec2(pad, pad)};
}

cv::Point TopDownCanvas::px(const Vec2& p) const {
  // y up in the world, down in the image.
  return {margin_ + static_cast<int>((p.x() - min_.x()) * scale_),
          img_.rows - margin_ - static_cast<int>((p.y() - min_.y()) * scale_)};
}

void TopDownCanvas::line(const Vec2& a, const Vec2& b, cv::Scalar c, int t) {
  cv::line(img_, px(a), px(b), c, t, cv::LINE_AA);
}

void TopDownCanvas::dashed_line(const Vec2& a, const Vec2& b, cv::Scalar c, int t, int dash_px) {
  const double len_px = (b - a).norm() * scale_;
  const int n = std::max(1, static_cast<int>(len_px / (2 * dash_px)));
  for (int i = 0; i < n; ++i) {
    const Vec2 p = a + (b - a) * (2.0 * i / (2 * n - 1));
    const Vec2 q = a + (b - a) * ((2.0 * i + 1) / (2 * n - 1));
    cv::line(img_, px(p), px(q), c, t, cv::LINE_AA);
  }
}

void TopDownCanvas::polyline(const std::vector<Vec2>& pts, cv::Scalar c, int t) {
  std::vector<cv::Point> p;
  for (const auto& q : pts) p.push_back(px(q));
  if (p.size() >= 2) cv::polylines(img_, p, false, c, t, cv::LINE_AA);
}

void TopDownCanvas::dot(const Vec2& p, cv::Scalar c, int r, bool filled) {
  cv::circle(img_, px(p), r, c, filled ? cv::FILLED : 1, cv::LINE_AA);
}

void TopDownCanvas::rect(const Vec2& centre, double yaw, const Vec2& size, cv::Scalar c,
                         bool filled) {
  const Vec2 ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
  std::vector<cv::Point> pts;
  for (auto [sx, sy] : {std::pair{1, 1}, {-1, 1}, {-1, -1}, {1, -1}})
    pts.push_back(px(centre + ax * (sx * size.x() / 2) + ay * (sy * size.y() / 2)));
  if (filled)
    cv::fillConvexPoly(img_, pts, c, cv::LINE_AA);
  else
    cv::polylines(img_, pts, true, c, 1, cv::LINE_AA);
}

void TopDownCanvas::text(const Vec2& p, const std::string& s, cv::Scalar c) {
  cv::putText(img_, s, px(p), cv::FONT_HERSHEY_SIMPLEX, 0.4, c, 1, cv::LINE_AA);
}

void TopDownCanvas::legend(const std::string& label, cv::Scalar c) {
  // In a column of its own at the right, so that it never hides the plot.
  const int x = img_.cols - kLegendWidth + 10, y = 45 + 18 * legend_rows_++;
  cv::line(img_, {x, y - 4}, {x + 20, y - 4}, c, 3);
  cv::putText(img_, label, {x + 26, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
}

double TopDownCanvas::grid_and_scale_bar() {
  // The step: 1, 2 or 5 times a power of ten, the first at least 80 px long.
  double step = std::pow(10.0, std::floor(std::log10(80.0 / scale_)));
  for (const double m : {1.0, 2.0, 5.0, 10.0})
    if (step * m * scale_ >= 80) {
      step *= m;
      break;
    }
  // World extent of the image (y up).
  const double x0 = min_.x() - margin_ / scale_, x1 = x0 + (img_.cols - kLegendWidth) / scale_;
  const double y0 = min_.y() - margin_ / scale_, y1 = y0 + img_.rows / scale_;
  for (double x = std::ceil(x0 / step) * step; x <= x1; x += step)
    cv::line(img_, px({x, y0}), px({x, y1}), plot_colour::kGrid, 1);
  for (double y = std::ceil(y0 / step) * step; y <= y1; y += step)
    cv::line(img_, px({x0, y}), px({x1, y}), plot_colour::kGrid, 1);
  // Scale bar in the bottom margin, with end ticks.
  const int len = static_cast<int>(std::lround(step * scale_));
  const cv::Point a(10, img_.rows - 14), b(10 + len, img_.rows - 14);
  cv::line(img_, a, b, plot_colour::kScaleBar, 2);
  cv::line(img_, a + cv::Point(0, -5), a + cv::Point(0, 5), plot_colour::kScaleBar, 2);
  cv::line(img_, b + cv::Point(0, -5), b + cv::Point(0, 5), plot_colour::kScaleBar, 2);
  char label[64];
  std::snprintf(label, sizeof label, "%g m (grid %g m)", step, step);
  cv::putText(img_, label, b + cv::Point(8, 5), cv::FONT_HERSHEY_SIMPLEX, 0.45,
              plot_colour::kScaleBar, 1, cv::LINE_AA);
  return step;
}

void TopDownCanvas::start_end(const Vec2& start, const Vec2& end) {
  cv::circle(img_, px(start), 7, plot_colour::kStart, cv::FILLED, cv::LINE_AA);
  const cv::Point e = px(end);
  cv::rectangle(img_, e - cv::Point(6, 6), e + cv::Point(6, 6), plot_colour::kEnd, cv::FILLED);
  legend("start (disc)", plot_colour::kStart);
  legend("end (square)", plot_colour::kEnd);
}

void TopDownCanvas::title(const std::string& s) {
  cv::putText(img_, s, {10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
}

void TopDownCanvas::save(const std::filesystem::path& file) const {
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", img_, png)) throw InputError("cannot encode plot " + file.string());
  atomic_write(file, png);  // creates the folder, like every other output
}

}  // namespace retrace
