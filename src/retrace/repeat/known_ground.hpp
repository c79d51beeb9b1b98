#pragma once
// Ground known free, in the odometry frame: where the robot's footprint has been, and where the
// laser's beams passed. A laser that looks forward never sees just behind the robot: a turn on
// the spot sweeps the rear corners there, and backing drives there. Both are safe only on known
// ground. A robot that starts with its back to a wall (docked) knows nothing behind it: it must
// move off before it turns.
#include "retrace/geometry/se3.hpp"
#include "retrace/repeat/footprint.hpp"
#include "retrace/sensors/laser.hpp"

#include <algorithm>
#include <cstdint>
#include <unordered_map>

namespace retrace {

class KnownGround {
 public:
  /// `cell_m`: resolution; cells not covered for `keep_s` are forgotten (something may have
  /// come there since), and so are those further than `radius_m` from the robot.
  explicit KnownGround(double cell_m = 0.05, double keep_s = 120, double radius_m = 6)
      : cell_m_(cell_m), keep_s_(keep_s), radius_m_(radius_m) {}
  /// The footprint at T_o_r covers its cells at `time_s`.
  void add(const Pose2& T_o_r, const Footprint& footprint, double time_s);
  /// The beams of `scan` (robot at T_o_r) pass through their cells, out to `reach_m` from the
  /// laser and short of a return by a cell.
  void add_scan(const LaserScan& scan, const LaserGeometry& g, const Pose2& T_o_r, double time_s,
                double reach_m = 1.5);
  /// Whether the robot at T_o_r would sweep only known ground behind its rear edge when it
  /// turns on the spot (out to its turning radius).
  bool turn_sweep_known(const Pose2& T_o_r, const Footprint& footprint, double time_s) const;
  /// Whether the strip `depth_m` deep behind the footprint at T_o_r is known.
  bool behind_known(const Pose2& T_o_r, const Footprint& footprint, double depth_m,
                    double time_s) const;

 private:
  int64_t key(double x, double y) const;
  /// Half the width of the trail a straight drive leaves, less a cell at each side.
  double inner_half_width(const Footprint& f) const {
    return std::max(0.0, f.half_width() - cell_m_);
  }
  void mark(double x_o, double y_o, double time_s);
  /// Every point of a lattice over the robot-frame box [x0, x1] x [-half_y, half_y] that also
  /// lies within `radius` of the robot (0: no radius) is on known ground.
  bool known(const Pose2& T_o_r, double x0, double x1, double half_y, double radius,
             double time_s) const;
  double cell_m_, keep_s_, radius_m_;
  std::unordered_map<int64_t, double> cells_;  ///< key -> last known free
  double last_prune_s_ = -1e9;
};

}  // namespace retrace
