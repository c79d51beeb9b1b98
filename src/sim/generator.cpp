#include "sim/generator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>

namespace retrace::sim {
namespace {

constexpr double kDeg = M_PI / 180;

class Dice {
 public:
  explicit Dice(uint64_t seed) : rng_(seed * 0x9E3779B97F4A7C15ULL + 12345) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  int integer(int a, int b) { return std::uniform_int_distribution<int>(a, b)(rng_); }
  bool chance(double p) { return uniform(0, 1) < p; }
  template <class T>
  const T& pick(const std::vector<T>& v) {
    return v[static_cast<size_t>(integer(0, static_cast<int>(v.size()) - 1))];
  }

 private:
  std::mt19937_64 rng_;
};

// ----------------------------------------------------------------------------------------------
// Layouts, as scenario YAML (so that they go through the same parser and checks as any file).

std::string lights_yaml(const std::vector<Vec2>& at) {
  std::string y = "lights:\n";
  for (const auto& p : at) y += fmt::format("  - {{pos: [{:.2f}, {:.2f}, 2.4]}}\n", p.x(), p.y());
  return y;
}

std::string route_yaml(const std::vector<Vec2>& route, double speed) {
  std::string y = "teach:\n  route: [";
  for (size_t i = 0; i < route.size(); ++i)
    y += fmt::format("{}[{:.2f}, {:.2f}]", i ? ", " : "", route[i].x(), route[i].y());
  return y + fmt::format("]\n  speed: {:.2f}\n", speed);
}

/// Corridors around an inner block: the route runs along two to four sides, and sometimes goes
/// on along the first side again (a second pass over the same place).
std::string office_layout(Dice& d, uint64_t seed) {
  const double W = d.uniform(11, 18), H = d.uniform(8, 13), cw = d.uniform(2.2, 3.4);
  const std::string style = d.pick<std::string>({"office", "concrete", "office"});
  std::string y = fmt::format(
      "name: random-office-{}\ndescription: Generated office loop "
      "({:.1f} x {:.1f} m, corridors {:.1f} m)\nseed: {}\nwalls:\n",
      seed, W, H, cw, seed % 100000);
  auto wall = [&](Vec2 a, Vec2 b) {
    y += fmt::format("  - {{a: [{:.2f}, {:.2f}], b: [{:.2f}, {:.2f}], style: {}}}\n", a.x(), a.y(),
                     b.x(), b.y(), style);
  };
  const Vec2 o0(0, 0), o1(W, 0), o2(W, H), o3(0, H);
  wall(o0, o1), wall(o1, o2), wall(o2, o3), wall(o3, o0);
  const Vec2 i0(cw, cw), i1(W - cw, cw), i2(W - cw, H - cw), i3(cw, H - cw);
  wall(i0, i1), wall(i1, i2), wall(i2, i3), wall(i3, i0);
  // Furniture against the outer walls, shallow enough to leave the corridor's middle free.
  y += "boxes:\n";
  const double depth_max = std::min(0.7, cw / 2 - 0.8);
  int nb = 0;
  if (depth_max > 0.3)
    for (int k = 0; k < d.integer(4, 9); ++k) {
      const int side = d.integer(0, 3);
      const double len = d.uniform(0.6, 1.5), dep = d.uniform(0.3, depth_max);
      const double along = d.uniform(cw + 1.0, (side % 2 ? H : W) - cw - 1.0);
      Vec2 c;
      double sx = len, sy = dep;
      if (side == 0) c = {along, dep / 2 + 0.07};
      if (side == 2) c = {along, H - dep / 2 - 0.07};
      if (side == 1) c = {W - dep / 2 - 0.07, along}, std::swap(sx, sy);
      if (side == 3) c = {dep / 2 + 0.07, along}, std::swap(sx, sy);
      y += fmt::format(
          "  - {{name: furniture{}, center: [{:.2f}, {:.2f}], size: [{:.2f}, {:.2f}, {:.2f}], "
          "style: {}}}\n",
          nb++, c.x(), c.y(), sx, sy, d.uniform(0.7, 1.9), d.pick<std::string>({"wood", "metal"}));
    }
  if (nb == 0) y += "  []\n";
  // Posters on the walls every few metres, some pictures repeated.
  y += "posters:\n";
  int np = 0;
  auto posters_along = [&](Vec2 a, Vec2 b, double facing_deg) {
    const double len = (b - a).norm();
    for (double s = d.uniform(1, 2.5); s < len - 1; s += d.uniform(2.0, 4.0))
      y += fmt::format(
          "  - {{name: poster{}, center: [{:.2f}, {:.2f}], facing_deg: {:.0f}, seed: "
          "{}}}\n",
          np++, (a + (b - a) * (s / len)).x(), (a + (b - a) * (s / len)).y(), facing_deg,
          d.integer(1, 40));
  };
  posters_along(o0, o1, 90), posters_along(o1, o2, 180), posters_along(o3, o2, -90),
      posters_along(o0, o3, 0);
  posters_along(i0, i1, -90), posters_along(i1, i2, 0), posters_along(i3, i2, 90),
      posters_along(i0, i3, 180);
  // The route: corridor centreline corners, starting a metre past the first corner.
  const double m = cw / 2;
  const std::vector<Vec2> corners{{m, m}, {W - m, m}, {W - m, H - m}, {m, H - m}};
  const int first = d.integer(0, 3);
  int sides = d.integer(2, 4);
  auto length_of = [&](int k) {
    double len = -1.0;
    for (int i = 0; i < k; ++i)
      len += (corners[(first + i + 1) % 4] - corners[(first + i) % 4]).norm();
    return len;
  };
  while (sides < 4 && length_of(sides) < 22) ++sides;
  std::vector<Vec2> route;
  const Vec2 c0 = corners[first], c1 = corners[(first + 1) % 4];
  route.push_back(c0 + (c1 - c0).normalized() * 1.0);
  for (int k = 1; k <= sides; ++k) route.push_back(corners[(first + k) % 4]);
  if (sides == 4 && d.chance(0.5)) {
    // A second pass: on along the first side, where the route began.
    route.push_back(c0 + (c1 - c0) * d.uniform(0.5, 0.9));
  } else {  // end part-way along the next side
    const Vec2 b = route.back(), n = corners[(first + sides + 1) % 4];
    route.push_back(b + (n - b) * d.uniform(0.3, 0.7));
  }
  std::vector<Vec2> lights;
  for (size_t i = 0; i + 1 < route.size(); ++i)
    for (double s = 0; s < (route[i + 1] - route[i]).norm(); s += 4)
      lights.push_back(route[i] + (route[i + 1] - route[i]).normalized() * s);
  return y + lights_yaml(lights) + route_yaml(route, 0.3);
}

/// A hall with rows of shelves; the route snakes through the aisles.
std::string warehouse_layout(Dice& d, uint64_t seed) {
  const int rows = d.integer(2, 3);
  const double aisle = d.uniform(2.4, 3.4), shelf = 0.6, L = d.uniform(8, 14), end = 2.6;
  const double W = L + 2 * end, H = rows * shelf + (rows + 1) * aisle;
  std::string y = fmt::format(
      "name: random-warehouse-{}\ndescription: Generated warehouse, {} "
      "shelf rows, aisles {:.1f} m\nseed: {}\nfloor: concrete\nwalls:\n",
      seed, rows, aisle, seed % 100000);
  for (auto [a, b] : std::vector<std::pair<Vec2, Vec2>>{
           {{0, 0}, {W, 0}}, {{W, 0}, {W, H}}, {{W, H}, {0, H}}, {{0, H}, {0, 0}}})
    y += fmt::format("  - {{a: [{:.2f}, {:.2f}], b: [{:.2f}, {:.2f}], style: concrete}}\n", a.x(),
                     a.y(), b.x(), b.y());
  y += "boxes:\n";
  int n = 0;
  for (int r = 0; r < rows; ++r) {
    const double cy = (r + 1) * aisle + r * shelf + shelf / 2;
    // A row of shelf units with small gaps between them.
    for (double x = end; x < end + L - 0.5;) {
      const double len = std::min(d.uniform(1.8, 3.0), end + L - x);
      y += fmt::format(
          "  - {{name: shelf{}, center: [{:.2f}, {:.2f}], size: [{:.2f}, {:.2f}, "
          "{:.2f}], style: {}}}\n",
          n++, x + len / 2, cy, len - 0.05, shelf, d.uniform(1.6, 2.4),
          d.pick<std::string>({"wood", "metal", "crate"}));
      x += len;
    }
  }
  y += "posters:\n";
  int np = 0;
  for (double x = 1.5; x < W - 1; x += d.uniform(2.5, 4.0)) {
    y += fmt::format("  - {{name: poster{}, center: [{:.2f}, 0], facing_deg: 90, seed: {}}}\n",
                     np++, x, d.integer(1, 40));
    y +=
        fmt::format("  - {{name: poster{}, center: [{:.2f}, {:.2f}], facing_deg: -90, seed: {}}}\n",
                    np++, x, H, d.integer(1, 40));
  }
  // Serpentine through the aisles (at least two).
  const int aisles = std::min(rows + 1, d.integer(2, 3));
  std::vector<Vec2> route;
  for (int a = 0; a < aisles; ++a) {
    const double yy = a * (aisle + shelf) + aisle / 2;
    const double x0 = end / 2, x1 = W - end / 2;
    if (a % 2 == 0) {
      route.push_back({a == 0 ? x0 + 1.0 : x0, yy});
      route.push_back({x1, yy});
    } else {
      route.push_back({x1, yy});
      route.push_back({x0, yy});
    }
  }
  std::vector<Vec2> lights;
  for (double x = 2; x < W; x += 4)
    for (int a = 0; a <= rows; ++a) lights.push_back({x, a * (aisle + shelf) + aisle / 2});
  return y + lights_yaml(lights) + route_yaml(route, 0.3);
}

/// A corridor of straight and curved pieces, of random width and wall style, that never comes
/// back close to itself.
std::string corridor_layout(Dice& d, uint64_t seed) {
  const double width = d.uniform(1.9, 3.0);
  std::string segments;
  for (int attempt = 0; attempt < 100; ++attempt) {
    segments.clear();
    std::vector<Vec2> line{{0, 0}};
    double yaw = 0, total = 0;
    auto advance = [&](double len, double curvature) {
      for (double s = 0.25; s <= len + 1e-9; s += 0.25) {
        const double mid = yaw + 0.5 * curvature * 0.25;
        line.push_back(line.back() + 0.25 * Vec2(std::cos(mid), std::sin(mid)));
        yaw += curvature * 0.25;
      }
      total += len;
    };
    const double want = d.uniform(20, 55);
    for (bool straight = true; total < want; straight = !straight) {
      if (straight) {
        const double len = d.uniform(3, 9);
        segments += fmt::format("    - {{straight: {:.1f}}}\n", len);
        advance(len, 0);
      } else {
        const double ang = d.uniform(30, 110) * (d.chance(0.5) ? 1 : -1),
                     r = d.uniform(width + 1.5, width + 4);
        segments += fmt::format("    - {{arc_deg: {:.0f}, radius: {:.1f}}}\n", ang, r);
        advance(std::abs(ang) * kDeg * r, (ang > 0 ? 1 : -1) / r);
      }
    }
    const double last = d.uniform(3, 6);
    segments += fmt::format("    - {{straight: {:.1f}}}\n", last);
    advance(last, 0);
    // Parts of the centreline more than a few metres apart along it must stay a corridor width
    // plus walls apart, or the walls would cross.
    bool crosses = false;
    for (size_t i = 0; i < line.size() && !crosses; ++i)
      for (size_t j = i + 24; j < line.size() && !crosses; ++j)
        crosses = (line[i] - line[j]).norm() < width + 1.5;
    if (!crosses) break;
  }
  std::string y = fmt::format(
      "name: random-corridor-{}\ndescription: Generated corridor, {:.1f} m wide\nseed: {}\n"
      "corridor:\n  start: [0, 0, 0]\n  width: {:.2f}\n  style: {}\n  segments:\n",
      seed, width, seed % 100000, width, d.pick<std::string>({"plain", "office", "concrete"}));
  y += segments;
  y += fmt::format(
      "  door_every: {:.1f}\n  poster_every: {:.1f}\n  poster_variants: {}\n"
      "  light_every: 4\nteach:\n  speed: 0.3\n",
      d.uniform(4, 8), d.uniform(3, 7), d.integer(2, 8));
  return y;
}

/// A route network (`random-network:SEED`): an office loop whose inner block is cut in two by a
/// cross corridor, taught as three routes, counter-clockwise like the loop: `main` along the
/// bottom, up the right and back along the top; `shortcut` from the bottom up the cross corridor
/// onto the top; `closing` from 3 m before the end of `main` down the left and along the bottom
/// again. Each later route starts or ends running 2.5-8 m along an earlier one in the same
/// direction, where the teach links them by junctions. Half of the worlds are aliased: every poster
/// one of two pictures and the two blocks alike, so corridors look the same from many places.
std::string network_layout(Dice& d, uint64_t seed) {
  const double cw = d.uniform(2.4, 3.4), m = cw / 2;
  const double W = d.uniform(std::max(14.0, 3 * cw + 5), 20), H = d.uniform(8, 12);
  const bool aliased = d.chance(0.5);
  const std::string style = d.pick<std::string>({"office", "concrete", "plain"});
  std::string y = fmt::format(
      "name: random-network-{}\ndescription: Generated route network ({:.1f} x {:.1f} m office "
      "loop with a cross corridor, corridors {:.1f} m{}), taught as three routes\nseed: {}\n"
      "walls:\n",
      seed, W, H, cw, aliased ? ", aliased" : "", seed % 100000);
  auto wall = [&](Vec2 a, Vec2 b) {
    y += fmt::format("  - {{a: [{:.2f}, {:.2f}], b: [{:.2f}, {:.2f}], style: {}}}\n", a.x(), a.y(),
                     b.x(), b.y(), style);
  };
  auto rect = [&](Vec2 lo, Vec2 hi) {
    wall(lo, {hi.x(), lo.y()}), wall({hi.x(), lo.y()}, hi), wall(hi, {lo.x(), hi.y()}),
        wall({lo.x(), hi.y()}, lo);
  };
  const double xc = W / 2;  // the cross corridor's centreline
  rect({0, 0}, {W, H});
  const Vec2 l0(cw, cw), l1(xc - m, H - cw), r0(xc + m, cw), r1(W - cw, H - cw);
  rect(l0, l1), rect(r0, r1);
  // Furniture against the outer walls, away from the corners and the cross corridor's ends.
  y += "boxes:\n";
  int nb = 0;
  const double depth_max = std::min(0.6, cw / 2 - 0.8);
  for (int k = 0; k < d.integer(3, 7) && depth_max > 0.3; ++k) {
    const bool bottom = d.chance(0.5);
    const double len = d.uniform(0.6, 1.4), dep = d.uniform(0.3, depth_max);
    double along = d.uniform(cw + 1.0, W - cw - 1.0);
    if (std::abs(along - xc) < m + len / 2 + 0.5) along = xc + (along < xc ? -1 : 1) * (m + len);
    const Vec2 c(along, bottom ? dep / 2 + 0.07 : H - dep / 2 - 0.07);
    y += fmt::format(
        "  - {{name: furniture{}, center: [{:.2f}, {:.2f}], size: [{:.2f}, {:.2f}, {:.2f}], "
        "style: {}}}\n",
        nb++, c.x(), c.y(), len, dep, d.uniform(0.7, 1.9), d.pick<std::string>({"wood", "metal"}));
  }
  if (nb == 0) y += "  []\n";
  // Posters every few metres on every wall that faces a corridor.
  y += "posters:\n";
  int np = 0;
  const int pictures[2] = {d.integer(1, 40), d.integer(1, 40)};
  auto posters_along = [&](Vec2 a, Vec2 b, double facing_deg) {
    const double len = (b - a).norm();
    for (double s = d.uniform(1, 2.5); s < len - 1; s += d.uniform(2.0, 4.0)) {
      const Vec2 c = a + (b - a) * (s / len);
      y += fmt::format(
          "  - {{name: poster{}, center: [{:.2f}, {:.2f}], facing_deg: {:.0f}, seed: {}}}\n", np++,
          c.x(), c.y(), facing_deg, aliased ? pictures[d.integer(0, 1)] : d.integer(1, 40));
    }
  };
  posters_along({0, 0}, {W, 0}, 90), posters_along({W, 0}, {W, H}, 180);
  posters_along({0, H}, {W, H}, -90), posters_along({0, 0}, {0, H}, 0);
  for (const auto& [lo, hi] : {std::pair{l0, l1}, std::pair{r0, r1}}) {
    posters_along(lo, {hi.x(), lo.y()}, -90), posters_along({hi.x(), lo.y()}, hi, 0);
    posters_along({lo.x(), hi.y()}, hi, 90), posters_along(lo, {lo.x(), hi.y()}, 180);
  }
  // The routes on the corridors' centrelines.
  const double top = H - m, right = W - m;
  const std::vector<Vec2> main{{m + 1, m}, {right, m}, {right, top}, {m + 1.5, top}};
  const std::vector<Vec2> shortcut{{m + 2.5, m}, {xc, m}, {xc, top}, {xc - 2.5, top}};
  const std::vector<Vec2> closing{{m + 4.5, top}, {m, top}, {m, m}, {xc - 1.5, m}};
  std::vector<Vec2> lights;
  for (double x = 2; x < W; x += 4) lights.push_back({x, m}), lights.push_back({x, top});
  for (double yy = 2; yy < H; yy += 4)
    lights.push_back({m, yy}), lights.push_back({xc, yy}), lights.push_back({right, yy});
  auto line = [](const std::vector<Vec2>& r) {
    std::string t = "[";
    for (size_t i = 0; i < r.size(); ++i)
      t += fmt::format("{}[{:.2f}, {:.2f}]", i ? ", " : "", r[i].x(), r[i].y());
    return t + "]";
  };
  return y + lights_yaml(lights) +
         fmt::format(
             "teach:\n  route: {}\n  speed: 0.3\n  name: main\n  places: {{start: start, end: "
             "top-end}}\n  routes:\n"
             "    - {{name: shortcut, route: {}, places: {{start: cross-bottom, end: "
             "cross-top}}}}\n"
             "    - {{name: closing, route: {}, places: {{end: loop-end}}}}\n"
             "repeat:\n  to: top-end\n",
             line(main), line(shortcut), line(closing));
}

// ----------------------------------------------------------------------------------------------
// Repeat-time changes, placed with the world's geometry in hand.

struct RoutePoint {
  Vec2 p, dir, left;  ///< position, unit direction, unit left normal
  double free_left = 0, free_right = 0;
};

/// A point at `fraction` of the route where the route runs straight for +-`straight` metres.
std::optional<RoutePoint> straight_point(const Scenario& s, double fraction, double straight) {
  const auto& r = s.teach_route;
  std::vector<double> cum(r.size(), 0.0);
  for (size_t i = 1; i < r.size(); ++i) cum[i] = cum[i - 1] + (r[i] - r[i - 1]).norm();
  auto at = [&](double t, Vec2* dir) {
    t = std::clamp(t, 0.0, cum.back());
    size_t i = 1;
    while (i + 1 < r.size() && cum[i] < t) ++i;
    const Vec2 d = (r[i] - r[i - 1]).normalized();
    if (dir) *dir = d;
    return Vec2(r[i - 1] + d * (t - cum[i - 1]));
  };
  for (double f = fraction; f < 0.85; f += 0.03) {
    const double t = f * cum.back();
    if (t < straight + 1.0 || t > cum.back() - straight - 1.0) continue;
    Vec2 d0, d1, d2;
    const Vec2 p = at(t, &d0);
    at(t - straight, &d1);
    at(t + straight, &d2);
    if (d0.dot(d1) < std::cos(4 * kDeg) || d0.dot(d2) < std::cos(4 * kDeg)) continue;
    RoutePoint rp{p, d0, Vec2(-d0.y(), d0.x())};
    rp.free_left = free_distance(s, p, rp.left, 6);
    rp.free_right = free_distance(s, p, -rp.left, 6);
    // The free width must hold over the obstacle's length too (no furniture just beside it).
    for (double a : {-0.6, 0.6}) {
      rp.free_left = std::min(rp.free_left, free_distance(s, p + d0 * a, rp.left, 6));
      rp.free_right = std::min(rp.free_right, free_distance(s, p + d0 * a, -rp.left, 6));
    }
    return rp;
  }
  return std::nullopt;
}

Box box_across(const RoutePoint& rp, double from_right, double to_left, double length,
               const std::string& name) {
  // Lateral extent [-from_right, to_left] about the route, `length` along it.
  Box b;
  b.name = name;
  b.center = rp.p + rp.left * ((to_left - from_right) / 2);
  b.yaw = std::atan2(rp.dir.y(), rp.dir.x());
  b.size = Vec3(length, to_left + from_right, 0.9);
  b.style = "crate";
  return b;
}

/// A box on the route leaving a gap of `gap` on one side; false when the place is too narrow.
bool add_gap_obstacle(Scenario& s, Dice& d, const RoutePoint& rp, const std::string& name,
                      int side) {
  const double gap = d.uniform(0.9, 1.3);
  const bool gap_left = side > 0 ? true : side < 0 ? false : d.chance(0.5);
  const double far = (gap_left ? rp.free_left : rp.free_right) - gap;  // box edge past the route
  if (far < 0.1) return false;  // the box would not cover the route: too narrow here
  const double near = (gap_left ? rp.free_right : rp.free_left) + 0.03;  // into the wall
  const double length = d.uniform(0.5, 1.1);
  s.repeat.obstacles.push_back(gap_left ? box_across(rp, near, far, length, name)
                                        : box_across(rp, far, near, length, name));
  return true;
}

void add_changes(Scenario& s, Dice& d, bool allow_blocking) {
  auto& rc = s.repeat;
  rc.seed = static_cast<uint64_t>(d.integer(1, 1000000));
  const double kind = d.uniform(0, 1);
  if (kind < 0.3) {  // a box leaving a narrow gap
    if (auto rp = straight_point(s, d.uniform(0.2, 0.6), 1.2))
      add_gap_obstacle(s, d, *rp, "gap_box", 0);
  } else if (kind < 0.45) {  // two boxes on alternate sides (slalom)
    if (auto a = straight_point(s, d.uniform(0.2, 0.4), 1.2))
      if (add_gap_obstacle(s, d, *a, "slalom_a", 1))
        if (auto b = straight_point(s, (d.uniform(0.45, 0.7)), 1.2))
          if ((b->p - a->p).norm() > 2.5) add_gap_obstacle(s, d, *b, "slalom_b", -1);
  } else if (kind < 0.6 && allow_blocking) {  // the route blocked wall to wall
    if (auto rp = straight_point(s, d.uniform(0.25, 0.6), 1.5)) {
      if (rp->free_left < 5 && rp->free_right < 5) {
        rc.obstacles.push_back(box_across(*rp, rp->free_right + 0.03, rp->free_left + 0.03,
                                          d.uniform(0.4, 0.8), "barrier"));
        rc.expect_blocked = true;
      }
    }
  } else if (kind < 0.8) {  // a person crossing back and forth
    if (auto rp = straight_point(s, d.uniform(0.2, 0.7), 1.0)) {
      Mover m;
      m.name = "crossing";
      m.from = rp->p - rp->left * std::min(rp->free_right - 0.3, 2.5);
      m.to = rp->p + rp->left * std::min(rp->free_left - 0.3, 2.5);
      m.speed = d.uniform(0.4, 0.8);
      m.pause_s = d.uniform(4, 8);
      m.phase_s = d.uniform(0, 20);
      rc.movers.push_back(m);
    }
  } else {  // a person walking along the route and back
    if (auto rp = straight_point(s, d.uniform(0.2, 0.6), 2.5)) {
      const double side = d.chance(0.5) ? 1 : -1;
      const double room = side > 0 ? rp->free_left : rp->free_right;
      const double off = std::min(d.uniform(0.45, 0.6), room - 0.3);
      Mover m;
      m.name = "walker";
      m.from = rp->p + rp->dir * 2.5 + rp->left * (side * off);
      m.to = rp->p - rp->dir * 2.0 + rp->left * (side * off);
      m.speed = d.uniform(0.3, 0.5);
      m.pause_s = d.uniform(3, 6);
      m.phase_s = d.uniform(0, 20);
      if (off > 0.3) rc.movers.push_back(m);
    }
  }
  // Furniture moved along its wall, light dimmed.
  for (const auto& b : s.boxes)
    if (b.name.rfind("furniture", 0) == 0 && d.chance(0.3)) {
      const double c = std::cos(b.yaw), sn = std::sin(b.yaw);
      const Vec2 along = b.size.x() >= b.size.y() ? Vec2(c, sn) : Vec2(-sn, c);
      rc.moved.push_back({b.name, b.center + along * d.uniform(-0.8, 0.8), b.yaw});
    }
  if (d.chance(0.4)) rc.light_scale = d.uniform(0.5, 0.9);
  // Start offset up to 0.5 m / 15 deg, never closer than 0.5 m to a wall.
  const Pose2 start = s.start_pose();
  const Vec2 left(-std::sin(start.yaw), std::cos(start.yaw));
  const double room_l = free_distance(s, {start.x, start.y}, left, 3) - 0.5;
  const double room_r = free_distance(s, {start.x, start.y}, -left, 3) - 0.5;
  const double lateral =
      std::clamp(d.uniform(-0.5, 0.5), -std::max(0.0, room_r), std::max(0.0, room_l));
  rc.start_offset = {d.uniform(-0.3, 0.3), lateral, d.uniform(-15, 15) * kDeg};
}

// ----------------------------------------------------------------------------------------------
// Geometry for placement.

double ray_segment(const Vec2& o, const Vec2& d, const Vec2& a, const Vec2& b) {
  const Vec2 e = b - a;
  const double den = d.x() * e.y() - d.y() * e.x();
  if (std::abs(den) < 1e-12) return 1e18;
  const Vec2 w = a - o;
  const double t = (w.x() * e.y() - w.y() * e.x()) / den;
  const double u = (w.x() * d.y() - w.y() * d.x()) / den;
  return t > 1e-9 && u >= 0 && u <= 1 ? t : 1e18;
}

double ray_box(const Vec2& o, const Vec2& d, const Vec2& c, double yaw, double hx, double hy) {
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  const Vec2 ax(cs, sn), ay(-sn, cs);
  const Vec2 p[4] = {c + ax * hx + ay * hy, c - ax * hx + ay * hy, c - ax * hx - ay * hy,
                     c + ax * hx - ay * hy};
  double best = 1e18;
  for (int k = 0; k < 4; ++k) best = std::min(best, ray_segment(o, d, p[k], p[(k + 1) % 4]));
  return best;
}

}  // namespace

double free_distance(const Scenario& s, const Vec2& p, const Vec2& dir, double max_range,
                     bool with_obstacles) {
  double best = max_range;
  for (const auto& w : s.walls) {
    const Vec2 e = w.b - w.a;
    const double yaw = std::atan2(e.y(), e.x());
    best = std::min(best, ray_box(p, dir, (w.a + w.b) / 2, yaw, e.norm() / 2, w.thickness / 2));
  }
  auto boxes = [&](const std::vector<Box>& v) {
    for (const auto& b : v)
      best = std::min(best, ray_box(p, dir, b.center, b.yaw, b.size.x() / 2, b.size.y() / 2));
  };
  boxes(s.boxes);
  if (with_obstacles) boxes(s.repeat.obstacles);
  for (const auto& pl : s.pillars) {
    // Ray against a circle.
    const Vec2 m = p - pl.center;
    const double b = m.dot(dir), c = m.squaredNorm() - pl.radius * pl.radius, disc = b * b - c;
    if (disc >= 0 && -b - std::sqrt(disc) > 0) best = std::min(best, -b - std::sqrt(disc));
  }
  return best;
}

Scenario generate_scenario(uint64_t seed) {
  Dice d(seed);
  const double layout = d.uniform(0, 1);
  std::string yaml;
  bool allow_blocking = true;
  if (layout < 0.4) {
    yaml = office_layout(d, seed);
  } else if (layout < 0.65) {
    yaml = warehouse_layout(d, seed);
    allow_blocking = false;  // a neighbouring aisle may be within the detour bound
  } else {
    yaml = corridor_layout(d, seed);
  }
  Scenario s = parse_scenario(yaml, fmt::format("generated world (seed {})", seed));
  add_changes(s, d, allow_blocking);
  return s;
}

Scenario generate_network_scenario(uint64_t seed) {
  Dice d(seed ^ 0x6E6574776F726BULL);  // other worlds than generate_scenario's for the same seed
  return parse_scenario(network_layout(d, seed), fmt::format("generated network (seed {})", seed));
}

}  // namespace retrace::sim
