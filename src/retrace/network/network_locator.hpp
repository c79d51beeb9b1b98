#pragma once
// Where on the network the robot stands, before a mission starts (or when it was lost): each
// frame is localised against every route without prediction (BoW over all its keyframes and
// expanded frames, PnP with the strict verdict), and a route's match is trusted only once
// `confirm_frames` consecutive frames agree with it through odometry (RouteLocalizer's
// confirmation). Until then the robot must not drive; a caller that gets nothing within its
// time bound reports `lost`.
#include "retrace/network/route_network.hpp"
#include "retrace/repeat/route_localizer.hpp"

#include <memory>
#include <optional>
#include <vector>

namespace retrace {

struct NetworkFix {
  NodeRef node;        ///< the keyframe matched
  Localization match;  ///< its T_k_c (camera in that keyframe's camera)
};

class NetworkLocator {
 public:
  /// The network must outlive the locator and keep its routes.
  NetworkLocator(const RouteNetwork& net, const Vocabulary& voc, LocalizerConfig cfg = {});
  /// A frame with the camera's odometry pose; a fix once a route's match is confirmed. When
  /// several routes confirm on one frame (where they run together), the most inliers win.
  std::optional<NetworkFix> localize(const FrameFeatures& frame, const SE3& T_o_c);

 private:
  std::vector<std::unique_ptr<RouteLocalizer>> routes_;
};

}  // namespace retrace
