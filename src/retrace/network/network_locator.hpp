#pragma once
// Where on the network the robot stands, before a mission starts (or when it was lost): each
// frame is localised against every route without prediction (BoW over all its keyframes and
// expanded frames, PnP with the strict verdict), and a route's match is trusted only once
// `confirm_frames` consecutive frames agree with it through odometry (RouteLocalizer's
// confirmation). Until then the robot must not drive; a caller that gets nothing within its
// time bound reports `lost`.
#include "retrace/network/route_network.hpp"
#include "retrace/repeat/route_localizer.hpp"
#include "retrace/sensors/laser.hpp"

#include <memory>
#include <optional>
#include <vector>

namespace retrace {

struct NetworkFix {
  NodeRef node;        ///< the keyframe matched
  Localization match;  ///< its T_k_c (camera in that keyframe's camera)
};

/// Turning in place to look around while the start is not localised (a robot placed facing a
/// wall or a corner sees little it was taught): after `wait_s` standing, to the left by
/// `sweep_deg`, to the right by as much, back to the heading it started at, then it stands.
/// It never drives: only the heading changes.
struct LookAroundConfig {
  double wait_s = 2.0;
  double sweep_deg = 45;
  double turn_rate = 0.35;  ///< rad/s
};

class LookAround {
 public:
  explicit LookAround(LookAroundConfig cfg = {}) : cfg_(cfg) {}
  /// The turn rate for now: `t` seconds since the start, `yaw` the odometry heading (rad).
  double turn_rate(double t, double yaw);
  bool done() const { return phase_ == 3; }

 private:
  LookAroundConfig cfg_;
  int phase_ = 0;  ///< 0 left, 1 right, 2 back, 3 done
  std::optional<double> yaw0_;
};

/// Whether nothing the laser sees lies within `radius` of the robot's base: room to turn in
/// place (the footprint's circumscribed circle and a margin). Beams without a return are free,
/// invalid ones unknown and refuse; what lies behind a laser that does not see all round is not
/// known.
bool room_to_turn(const LaserScan& scan, const LaserGeometry& laser, double radius);

/// How near a taught keyframe the robot must stand for a fix: a mission joins its path at the
/// matched keyframe, and a robot that sees a taught place from further off would first drive
/// through what was never taught. The camera's offset in the keyframe's camera: beside it (x)
/// and along its view (z).
struct StartBounds {
  double lateral_m = 1.0;
  double along_m = 2.0;
};

class NetworkLocator {
 public:
  /// The network must outlive the locator and keep its routes.
  NetworkLocator(const RouteNetwork& net, const Vocabulary& voc, LocalizerConfig cfg = {},
                 StartBounds bounds = {});
  /// A frame with the camera's odometry pose; a fix once a route's match is confirmed and lies
  /// within the bounds. When several routes confirm on one frame (where they run together), the
  /// most inliers win.
  std::optional<NetworkFix> localize(const FrameFeatures& frame, const SE3& T_o_c);

 private:
  std::vector<std::unique_ptr<RouteLocalizer>> routes_;
  StartBounds bounds_;
};

}  // namespace retrace
