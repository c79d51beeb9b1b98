#include "retrace/network/junctions.hpp"

#include "retrace/common/log.hpp"

#include <cmath>
#include <optional>

namespace retrace {
namespace {

/// Angle between the viewing directions (camera z axes) of a transform's two cameras.
double view_angle_deg(const SE3& T) {
  const double c = std::clamp(T.rotation()(2, 2), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

bool agree(const SE3& a, const SE3& b, const JunctionConfig& cfg) {
  const SE3 d = a.inverse() * b;
  const Eigen::AngleAxisd aa(d.rotation());
  return d.translation().norm() <= cfg.agree_m &&
         std::abs(aa.angle()) * 180 / M_PI <= cfg.agree_deg;
}

}  // namespace

FrameFeatures keyframe_as_frame(const Keyframe& k, const PinholeCamera& camera) {
  FrameFeatures f;
  f.width = camera.width, f.height = camera.height;
  f.keypoints.reserve(k.features.size());
  for (size_t i = 0; i < k.features.size(); ++i)
    f.keypoints.push_back({k.features.pixels[i].x(), k.features.pixels[i].y(), 0, 0});
  f.descriptors = k.features.descriptors;
  return f;
}

std::vector<Junction> find_junctions(const RouteNetwork& net, uint32_t route, const Vocabulary& voc,
                                     const JunctionConfig& cfg) {
  std::vector<Junction> out;
  const Map& mine = net.route(route).map;
  LocalizerConfig lc = cfg.localizer;
  lc.unpredicted_min_inliers = std::max(lc.unpredicted_min_inliers, cfg.min_inliers);
  for (uint32_t r = 0; r < net.routes().size(); ++r) {
    if (r == route) continue;
    const Map& other = net.route(r).map;
    const Localizer loc(other, voc, lc);
    // Each keyframe's match to route r (T_a_b: it in the matched keyframe's camera), if it is
    // close and faces the same way.
    std::vector<std::optional<Localization>> match(mine.size());
    for (size_t i = 0; i < mine.size(); ++i) {
      const auto m = loc.localize(keyframe_as_frame(mine.keyframes()[i], mine.camera()), {});
      if (!m || m->inliers < cfg.min_inliers) continue;
      if (m->T_k_c.translation().norm() > cfg.max_distance_m) continue;
      if (view_angle_deg(m->T_k_c) > cfg.max_angle_deg) continue;
      match[i] = m;
    }
    // Confirmed by a neighbour: the two matches, composed through both chains, agree.
    double since_last = cfg.spacing_m;  // driven along `mine` since the last junction kept
    const KeyframeId other_first = other.keyframes().front().id,
                     other_last = other.keyframes().back().id;
    for (size_t i = 0; i < mine.size(); ++i) {
      if (i > 0) since_last += mine.keyframes()[i].T_prev_this.translation().norm();
      if (!match[i]) continue;
      // A route's first and last keyframes are kept whatever the spacing: a route that ends on
      // another (or starts on it, or meets its end) is left or joined there, and a mission from
      // a place at a route's end needs the junction at that very keyframe (chains are driven
      // forwards only).
      const bool at_an_end = i == 0 || i + 1 == mine.size() || match[i]->keyframe == other_first ||
                             match[i]->keyframe == other_last;
      if (since_last < cfg.spacing_m && !at_an_end) continue;
      bool confirmed = false;
      for (size_t j : {i + 1, i - 1}) {
        if (j >= mine.size() || !match[j]) continue;
        // b_j seen from a_i through route r's chain, and through the new route's chain.
        const SE3 via_other =
            other.relative(match[i]->keyframe, match[j]->keyframe) * match[j]->T_k_c;
        const SE3 via_mine =
            match[i]->T_k_c * mine.relative(mine.keyframes()[i].id, mine.keyframes()[j].id);
        confirmed = confirmed || agree(via_other, via_mine, cfg);
      }
      if (!confirmed) continue;
      Junction jn;
      jn.a = {r, match[i]->keyframe};
      jn.b = {route, mine.keyframes()[i].id};
      jn.T_a_b = match[i]->T_k_c;
      jn.inliers = match[i]->inliers;
      out.push_back(jn);
      since_last = 0;
      log().debug("network: junction {} <-> {} ({:.2f} m apart)", net.describe(jn.a),
                  net.describe(jn.b), jn.T_a_b.translation().norm());
    }
  }
  return out;
}

uint32_t add_taught_route(RouteNetwork& net, std::string name, Map map, const Vocabulary& voc,
                          std::vector<Junction>* added, const JunctionConfig& cfg) {
  const uint32_t r = net.add_route(std::move(name), std::move(map));
  for (const Junction& j : find_junctions(net, r, voc, cfg)) {
    net.add_junction(j);
    if (added) added->push_back(j);
  }
  return r;
}

void JunctionConfig::validate(const ConfigCheck& c) const {
  c.in_range("min_inliers", min_inliers, 4, 100000);
  c.in_range("max_angle_deg", max_angle_deg, 0, 90);
  c.in_range("max_distance_m", max_distance_m, 0, 100);
  c.in_range("agree_m", agree_m, 0, 100);
  c.in_range("agree_deg", agree_deg, 0, 180);
  c.in_range("spacing_m", spacing_m, 0, 1000);
}

}  // namespace retrace
