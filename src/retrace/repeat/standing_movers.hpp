#pragma once
// Movers that stopped: a cart pushed without looking that halts on the route (at its end, to
// load or turn) is still a mover, only one that may set off again at any moment, towards the
// robot. The tracker forgets it the moment it stands (it is then a static obstacle like a
// wall); this remembers where it stopped, so that the robot keeps back from it instead of
// detouring close beside it, and gives way when it comes back.
#include "retrace/repeat/moving_obstacles.hpp"

#include <functional>
#include <map>
#include <optional>
#include <vector>

namespace retrace {

struct StandingMover {
  MovingObstacle last;  ///< as last seen moving (odometry frame)
  double since_s = 0;   ///< when it stopped
};

/// Distance along `route_o` (a polyline from the robot, odometry frame) to the first point where
/// the robot, `clearance` wide on each side, would come within one of the obstacles' radius of
/// its centre; only obstacles ahead of the robot count; nothing when none is on the first
/// `reach_m` of the route.
std::optional<double> first_contact_on_route(const std::vector<Vec2>& route_o,
                                             const std::vector<MovingObstacle>& obstacles_o,
                                             double clearance, double reach_m);

class StandingMovers {
 public:
  /// `keep_s`: after standing this long it is structure like any obstacle (a parked cart).
  explicit StandingMovers(double keep_s = 20) : keep_s_(keep_s) {}
  /// This cycle's moving tracks. A track that was moving last cycle and is not now has stopped
  /// (or left the laser's view); one is no longer standing once a moving track is near it
  /// again (it set off), once `seen_free(position, radius)` says the laser sees through its
  /// place, or after keep_s. A track lost where `in_view(position)` says the laser hardly sees
  /// (at the edge of its field, as a mover passing beside the robot) left the view: not a stop.
  void update(const std::vector<MovingObstacle>& movers_o, double now,
              const std::function<bool(const Vec2&, double)>& seen_free = {},
              const std::function<bool(const Vec2&)>& in_view = {});
  const std::vector<StandingMover>& standing() const { return standing_; }
  /// first_contact_on_route() with the standing movers.
  std::optional<double> first_on_route(const std::vector<Vec2>& route_o, double clearance,
                                       double reach_m) const;

 private:
  double keep_s_;
  std::map<int, MovingObstacle> last_;  ///< last cycle's moving tracks by id
  std::vector<StandingMover> standing_;
};

}  // namespace retrace
