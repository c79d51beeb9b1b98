#include "retrace/network/network_locator.hpp"

#include <cmath>

namespace retrace {

NetworkLocator::NetworkLocator(const RouteNetwork& net, const Vocabulary& voc, LocalizerConfig cfg,
                               StartBounds bounds)
    : bounds_(bounds) {
  for (const Route& r : net.routes())
    routes_.push_back(std::make_unique<RouteLocalizer>(r.map, voc, cfg));
}

std::optional<NetworkFix> NetworkLocator::localize(const FrameFeatures& frame, const SE3& T_o_c) {
  std::optional<NetworkFix> best;
  for (uint32_t r = 0; r < routes_.size(); ++r) {
    // Every route sees every frame, so that each keeps its own run of agreeing frames.
    const auto m = routes_[r]->localize(frame, T_o_c);
    if (!m) continue;
    const Vec3 t = m->T_k_c.translation();
    if (std::abs(t.x()) > bounds_.lateral_m || std::abs(t.z()) > bounds_.along_m) continue;
    if (!best || m->inliers > best->match.inliers) best = NetworkFix{NodeRef{r, m->keyframe}, *m};
  }
  return best;
}

double LookAround::turn_rate(double t, double yaw) {
  if (!yaw0_) yaw0_ = yaw;
  if (t < cfg_.wait_s || phase_ == 3) return 0;
  const double turned = std::remainder(yaw - *yaw0_, 2 * M_PI);
  const double sweep = cfg_.sweep_deg * M_PI / 180;
  if (phase_ == 0 && turned >= sweep) phase_ = 1;
  if (phase_ == 1 && turned <= -sweep) phase_ = 2;
  if (phase_ == 2 && turned >= 0) phase_ = 3;
  return phase_ == 3 ? 0 : phase_ == 1 ? -cfg_.turn_rate : cfg_.turn_rate;
}

bool room_to_turn(const LaserScan& scan, const LaserGeometry& laser, double radius) {
  const Pose2& L = laser.T_robot_laser;
  for (size_t i = 0; i < scan.ranges.size(); ++i) {
    const double r = scan.ranges[i];
    const Beam b = classify_beam(r, laser);
    if (b == Beam::Unknown || b == Beam::TooClose) return false;
    if (b == Beam::NoReturn) continue;  // free along the beam
    const double a = L.yaw + laser.angle_min + static_cast<double>(i) * laser.angle_increment;
    if (std::hypot(L.x + r * std::cos(a), L.y + r * std::sin(a)) < radius) return false;
  }
  return !scan.ranges.empty();
}

}  // namespace retrace
