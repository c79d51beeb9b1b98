#include "retrace/network/network_locator.hpp"

namespace retrace {

NetworkLocator::NetworkLocator(const RouteNetwork& net, const Vocabulary& voc,
                               LocalizerConfig cfg) {
  for (const Route& r : net.routes())
    routes_.push_back(std::make_unique<RouteLocalizer>(r.map, voc, cfg));
}

std::optional<NetworkFix> NetworkLocator::localize(const FrameFeatures& frame, const SE3& T_o_c) {
  std::optional<NetworkFix> best;
  for (uint32_t r = 0; r < routes_.size(); ++r) {
    // Every route sees every frame, so that each keeps its own run of agreeing frames.
    const auto m = routes_[r]->localize(frame, T_o_c);
    if (m && (!best || m->inliers > best->match.inliers))
      best = NetworkFix{NodeRef{r, m->keyframe}, *m};
  }
  return best;
}

}  // namespace retrace
