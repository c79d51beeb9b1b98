#include "retrace/repeat/parked_objects.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {
namespace {

/// Sine of the angle below which a step between neighbouring returns runs along the beam (20
/// deg): the beam passed an edge and met something behind it.
constexpr double kAlongBeamSine = 0.34;

bool breaks_between(const Vec2& a, const Vec2& b, const Vec2& origin, const ParkedConfig& cfg) {
  const Vec2 step = b - a;
  const double len = step.norm();
  if (len > cfg.gap_m) return true;
  if (len < 1e-9) return false;
  const double ra = (a - origin).norm(), rb = (b - origin).norm();
  if (std::abs(rb - ra) <= cfg.depth_jump_m) return false;
  const Vec2 beam = (a - origin).normalized();
  const double sine = std::abs(step.x() * beam.y() - step.y() * beam.x()) / len;
  return sine < kAlongBeamSine;
}

/// Whether the returns beyond the blob's end point `points[end]` (outwards, away from
/// `inner_limit`, the blob's other end) lie on the continuation of the blob's surface for 0.3 m,
/// its direction taken from a point of the blob 0.15 m in: a wall that goes on, seen at a grazing
/// angle, whose returns thin out past a convex corner. Behind a real object the returns beyond
/// its edge run along what stands behind it, off that line within a few centimetres.
bool continues_surface(const std::vector<Vec2>& points, size_t end, size_t inner_limit) {
  const bool up = inner_limit > end;  // the blob lies at higher indices: outwards is down
  size_t k = end;
  while (k != inner_limit && (points[k] - points[end]).norm() < 0.15) k = up ? k + 1 : k - 1;
  const Vec2 d = points[end] - points[k];
  if (d.norm() < 1e-6) return false;
  const Vec2 u = d / d.norm();
  for (size_t step = 1;; ++step) {
    if (up ? end < step : end + step >= points.size()) return false;  // the scan ends first
    const Vec2 e = points[up ? end - step : end + step] - points[end];
    if (e.dot(u) <= 0 || std::abs(u.x() * e.y() - u.y() * e.x()) >= 0.04 + 0.1 * e.norm())
      return false;
    if (e.norm() >= 0.3) return true;
  }
}

}  // namespace

std::vector<ForegroundBlob> foreground_blobs(const std::vector<Vec2>& points, const Vec2& origin,
                                             const ParkedConfig& cfg) {
  std::vector<ForegroundBlob> out;
  const auto range = [&](size_t i) { return (points[i] - origin).norm(); };
  size_t start = 0;
  for (size_t i = 1; i <= points.size(); ++i) {
    if (i < points.size() && !breaks_between(points[i - 1], points[i], origin, cfg)) continue;
    const size_t first = start, last = i - 1;
    start = i;
    // Whole (not cut by the field's edge) and in front of both neighbours.
    if (first == 0 || i >= points.size()) continue;
    if (range(first - 1) < range(first) + cfg.depth_jump_m) continue;
    if (range(i) < range(last) + cfg.depth_jump_m) continue;
    // A convex corner of a wall seen with both faces at grazing angles is dense at the corner and
    // sparse beyond: its ends break by the gap, but the surface goes on.
    if (continues_surface(points, first, last) || continues_surface(points, last, first)) continue;
    const double extent = (points[last] - points[first]).norm();
    if (static_cast<int>(last - first + 1) < cfg.min_points || extent < cfg.min_extent_m ||
        extent > cfg.max_extent_m)
      continue;
    Vec2 c = Vec2::Zero();
    for (size_t k = first; k <= last; ++k) c += points[k];
    out.push_back({c / static_cast<double>(last - first + 1), extent / 2});
  }
  return out;
}

void ParkedObjects::update(const std::vector<ForegroundBlob>& blobs_o, double now,
                           const std::function<bool(const Vec2&, double)>& still_there,
                           const std::vector<Vec2>& movers_o) {
  for (const ForegroundBlob& b : blobs_o) {
    ParkedObject* same = nullptr;
    double best = cfg_.same_place_m;
    for (ParkedObject& o : objects_)
      if (const double d = (o.position_o - b.centre).norm(); d < best) best = d, same = &o;
    if (!same) {
      objects_.push_back({b.centre, b.radius, now, 1});
      continue;
    }
    // Seen from another side its visible centre shifts: the running mean, and the largest
    // extent seen (a box seen near shows two faces).
    same->position_o = 0.7 * same->position_o + 0.3 * b.centre;
    same->radius = std::max(same->radius, b.radius);
    same->last_seen_s = now;
    ++same->sightings;
  }
  std::erase_if(objects_, [&](const ParkedObject& o) {
    if (now - o.last_seen_s > cfg_.keep_s) return true;
    if (still_there && !still_there(o.position_o, o.radius)) return true;
    return std::any_of(movers_o.begin(), movers_o.end(),
                       [&](const Vec2& m) { return o.set_off_by(m); });
  });
}

std::vector<ParkedObject> ParkedObjects::confirmed() const {
  std::vector<ParkedObject> out;
  for (const ParkedObject& o : objects_)
    if (o.sightings >= cfg_.confirm_scans) out.push_back(o);
  return out;
}

void ParkedConfig::validate(const ConfigCheck& c) const {
  c.in_range("berth_m", berth_m, 0, 10);
  c.in_range("berth_weight", berth_weight, 0, 1000);
  c.in_range("min_extent_m", min_extent_m, 0, 100);
  c.in_range("max_extent_m", max_extent_m, min_extent_m, 100);
  c.in_range("min_points", min_points, 1, 100000);
  c.in_range("depth_jump_m", depth_jump_m, 0.001, 10);
  c.in_range("gap_m", gap_m, 0.001, 10);
  c.in_range("confirm_scans", confirm_scans, 1, 1000);
  c.in_range("same_place_m", same_place_m, 0.001, 10);
  c.in_range("keep_s", keep_s, 0, 1e6);
}

}  // namespace retrace
