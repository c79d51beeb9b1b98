#pragma once
// Crossing lanes: where a mover that may not yield (a cart pushed without looking) has been seen
// crossing the route. A blind mover that shuttles across a corridor cannot be waited for by time
// to collision alone: it stands at a wall out of the laser's view, starts again while the robot is
// beside it, and comes at the robot's side faster than the robot can get out of its way. So its
// lane is remembered after it stops or leaves the laser's view, with what it was seen to do (its
// fastest speed, the ends it turned at, the shortest pause it made there), and the robot
//   - never stops inside a lane: it holds before the lane's band while the lane is not clear;
//   - enters only when what was seen says the mover cannot be in the robot's way before the
//     robot is through: right behind a mover that goes away (to the end it turned at, back, and
//     the shortest pause seen there), or beside a standing one whose pause, as seen before, has
//     long enough to run. A mover standing whose pause was never seen may start at any moment:
//     the robot waits until it has crossed once more.
// Lanes of movers seen long ago are forgotten (memory_s).
#include "retrace/common/config.hpp"
#include "retrace/repeat/moving_obstacles.hpp"

#include <optional>
#include <string>
#include <vector>

namespace retrace {

struct CrossingConfig {
  bool enabled = true;
  double min_angle_deg = 45;  ///< a mover's line meeting the route at least this steeply crosses it
  double lane_match_m =
      0.4;  ///< a moving track this close to a lane's line, going along it, is its mover
  double memory_s = 45;   ///< a lane whose mover has not moved for this long is forgotten
  double margin_m = 0.1;  ///< kept between the robot and the lane's mover
  double time_margin_s =
      1.5;                   ///< a crossing must leave this much time before the mover can be there
  double pause_trust = 0.8;  ///< the pause assumed at an end: this share of the shortest seen
  double look_ahead_m = 4.0;  ///< lanes the route enters within this distance ahead are checked
  /// Only movers larger than a person have lanes (carts, trolleys: what is pushed, and can be
  /// pushed blind): the mean radius the laser sees, over the lane's sightings. People look
  /// where they walk; a robot that never passed beside a standing person would never get by.
  double min_radius_m = 0.24;

  template <class V>
  void visit(V& v) {
    v("enabled", enabled), v("min_angle_deg", min_angle_deg), v("lane_match_m", lane_match_m);
    v("memory_s", memory_s), v("margin_m", margin_m), v("time_margin_s", time_margin_s);
    v("pause_trust", pause_trust), v("look_ahead_m", look_ahead_m), v("min_radius_m", min_radius_m);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// A remembered lane (odometry frame): the line its mover's centre moves on, and what it did.
struct CrossingLane {
  Vec2 point_o{0, 0}, dir_o{1, 0};  ///< the line; positions along it are (p - point) . dir
  double lo = 0, hi = 0;            ///< the stretch of the line its centre was seen on
  double radius = 0;                ///< the mover's, to its corners (1.2 x the largest seen)
  double seen_radius = 0;           ///< mean radius seen (its size: a person's or a cart's)
  int sightings = 0;
  double speed = 0;                 ///< the fastest it was seen to move (m/s)
  double position = 0;              ///< its centre along the line when last seen
  double velocity = 0;              ///< along the line (signed) while moving
  double velocity_before_stop = 0;  ///< its velocity when it stopped (did it turn back?)
  bool moving = false;              ///< seen moving in the last moments
  double last_moving_s = 0;
  double stopped_since = -1;  ///< when it stopped, if it was seen to
  double min_pause_s = -1;    ///< shortest pause seen between a stop and the next start (-1: none)
};

/// Why the robot must not enter a lane yet.
struct CrossingHold {
  size_t lane = 0;        ///< index into CrossingLanes::lanes()
  double entry_m = 0;     ///< along the route from the robot to the lane's band
  double mover_in_s = 0;  ///< the earliest the mover can be in the robot's way
  double need_s = 0;      ///< what the robot needs to be through (with the margin)
};

/// The robot inside a lane's band while its mover comes: the way out that takes least time.
struct CrossingEscape {
  size_t lane = 0;
  double forward_m = 0;   ///< straight ahead to leave the band
  double backward_m = 0;  ///< straight back to leave it behind
  double mover_in_s = 0;  ///< the earliest the mover can be in the robot's way
};

class CrossingLanes {
 public:
  explicit CrossingLanes(CrossingConfig cfg = {}) : cfg_(cfg) {}
  /// This cycle's moving obstacles (velocities from a fitted line, odometry frame) and the route
  /// ahead from the robot (polyline, odometry frame): new lanes are learned where a mover crosses
  /// the route, the known ones follow their mover.
  void update(const std::vector<MovingObstacle>& movers, const std::vector<Vec2>& route_o,
              double now);
  /// The nearest lane ahead that the robot (its centre at route_o.front(), `robot_radius` to its
  /// corners, crossing at `speed`) must not enter yet; nothing when the way is clear. The robot
  /// already inside a lane's band is never held for it (it must get through, not stop there).
  std::optional<CrossingHold> check(const std::vector<Vec2>& route_o, double robot_radius,
                                    double speed, double now) const;
  /// The robot (at route_o.front(), heading `yaw`) inside the band of a lane whose mover can be in
  /// its way within `horizon_s`: how far it is out forward and backward. A robot that did not
  /// see a cart move before it came beside it stops there otherwise, the worst place to be.
  std::optional<CrossingEscape> escape(const std::vector<Vec2>& route_o, double yaw,
                                       double robot_radius, double horizon_s, double now) const;
  const std::vector<CrossingLane>& lanes() const { return lanes_; }
  const CrossingConfig& config() const { return cfg_; }

 private:
  /// The earliest the lane's mover can be within `zone` of position `at` along its line.
  double mover_in(const CrossingLane& l, double at, double zone, double now) const;
  CrossingConfig cfg_;
  std::vector<CrossingLane> lanes_;
};

}  // namespace retrace
