#include "retrace/matching/matcher.hpp"

#include "retrace/common/config.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {

KeypointGrid::KeypointGrid(const FrameFeatures& f, int cell_px)
    : f_(f), cell_(std::max(8, cell_px)) {
  cols_ = std::max(1, (f.width + cell_ - 1) / cell_);
  rows_ = std::max(1, (f.height + cell_ - 1) / cell_);
  cells_.resize(static_cast<size_t>(cols_) * rows_);
  for (uint32_t i = 0; i < f.size(); ++i) {
    const int cx = std::clamp(static_cast<int>(f.keypoints[i].x) / cell_, 0, cols_ - 1);
    const int cy = std::clamp(static_cast<int>(f.keypoints[i].y) / cell_, 0, rows_ - 1);
    cells_[cy * cols_ + cx].push_back(i);
  }
}

template <class F>
void KeypointGrid::for_each_within(const Vec2& c, double r, F&& fn) const {
  const int x0 = std::max(0, static_cast<int>(std::floor((c.x() - r) / cell_)));
  const int x1 = std::min(cols_ - 1, static_cast<int>(std::floor((c.x() + r) / cell_)));
  const int y0 = std::max(0, static_cast<int>(std::floor((c.y() - r) / cell_)));
  const int y1 = std::min(rows_ - 1, static_cast<int>(std::floor((c.y() + r) / cell_)));
  const double r2 = r * r;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      for (uint32_t i : cells_[y * cols_ + x]) {
        const double dx = f_.keypoints[i].x - c.x(), dy = f_.keypoints[i].y - c.y();
        if (dx * dx + dy * dy < r2) fn(i);
      }
}

std::vector<Match> match_in_windows(const std::vector<Vec2>& centres,
                                    const std::vector<Descriptor>& ref_desc,
                                    const FrameFeatures& frame, const MatchConfig& cfg) {
  std::vector<Match> best_for_frame(frame.size(), Match{0, 0, 1 << 20});
  if (frame.size() == 0) return {};
  KeypointGrid grid(frame, static_cast<int>(std::max(16.0, cfg.radius_px)));
  for (uint32_t i = 0; i < centres.size(); ++i) {
    if (!centres[i].allFinite()) continue;
    int b1 = 1 << 20, b2 = 1 << 20;
    uint32_t bi = 0;
    grid.for_each_within(centres[i], cfg.radius_px, [&](uint32_t j) {
      const int h = hamming(ref_desc[i], frame.descriptors[j]);
      if (h < b1)
        b2 = b1, b1 = h, bi = j;
      else if (h < b2)
        b2 = h;
    });
    if (b1 > cfg.max_hamming || b1 >= cfg.ratio * b2) continue;
    if (b1 < best_for_frame[bi].distance) best_for_frame[bi] = {i, bi, b1};
  }
  std::vector<Match> out;
  for (const auto& m : best_for_frame)
    if (m.distance < (1 << 20)) out.push_back(m);
  return out;
}

std::vector<Match> grid_filter_matches(const std::vector<Match>& m, const FrameFeatures& frame,
                                       const MatchConfig& cfg) {
  std::vector<Keypoint> pts;
  pts.reserve(m.size());
  for (const auto& x : m)
    pts.push_back(
        {frame.keypoints[x.frame].x, frame.keypoints[x.frame].y, static_cast<float>(-x.distance)});
  std::vector<Match> out;
  for (size_t i : grid_filter(pts, frame.width, frame.height, cfg.grid_cell_px, cfg.grid_per_cell))
    out.push_back(m[i]);
  return out;
}

void MatchConfig::validate(const ConfigCheck& c) const {
  c.in_range("radius_px", radius_px, 1, 10000);
  c.in_range("max_hamming", max_hamming, 0, 256);
  c.in_range("ratio", ratio, 0.01, 1);
  c.in_range("grid_cell_px", grid_cell_px, 1, 10000);
  c.in_range("grid_per_cell", grid_per_cell, 1, 10000);
}

}  // namespace retrace
