#include "retrace/repeat/standing_movers.hpp"

#include "retrace/geometry/polyline.hpp"

#include <algorithm>

namespace retrace {

void StandingMovers::update(const std::vector<MovingObstacle>& movers_o, double now,
                            const std::function<bool(const Vec2&, double)>& seen_free,
                            const std::function<bool(const Vec2&)>& in_view) {
  std::map<int, MovingObstacle> current;
  for (const auto& m : movers_o) current[m.id] = m;
  for (const auto& [id, m] : last_)
    if (!current.count(id) && (!in_view || in_view(m.position_o))) standing_.push_back({m, now});
  // A mover near where one stands is that one setting off (a new track as often as not).
  constexpr double kRestartM = 0.3;  // beyond both radii: the tracker's association distance
  standing_.erase(std::remove_if(standing_.begin(), standing_.end(),
                                 [&](const StandingMover& s) {
                                   if (now - s.since_s > keep_s_) return true;
                                   if (seen_free && seen_free(s.last.position_o, s.last.radius))
                                     return true;
                                   return std::any_of(
                                       movers_o.begin(), movers_o.end(), [&](const auto& m) {
                                         return (m.position_o - s.last.position_o).norm() <
                                                m.radius + s.last.radius + kRestartM;
                                       });
                                 }),
                  standing_.end());
  last_ = std::move(current);
}

std::optional<double> first_contact_on_route(const std::vector<Vec2>& route_o,
                                             const std::vector<MovingObstacle>& obstacles_o,
                                             double clearance, double reach_m) {
  if (obstacles_o.empty() || route_o.empty()) return std::nullopt;
  // Only those ahead: one beside or behind the robot (it passed, or left the laser's view
  // there) is not in its way.
  const Vec2 ahead = route_o.size() > 1 ? Vec2(route_o[1] - route_o[0]) : Vec2(Vec2::Zero());
  std::vector<std::pair<Vec2, double>> circles;
  for (const auto& o : obstacles_o)
    if ((o.position_o - route_o[0]).dot(ahead) > 0)
      circles.push_back({o.position_o, o.radius + clearance});
  return first_inside_along(route_o, 0.05, reach_m, circles);
}

std::optional<double> StandingMovers::first_on_route(const std::vector<Vec2>& route_o,
                                                     double clearance, double reach_m) const {
  std::vector<MovingObstacle> last;
  for (const auto& s : standing_) last.push_back(s.last);
  return first_contact_on_route(route_o, last, clearance, reach_m);
}

}  // namespace retrace
