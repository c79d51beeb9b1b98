#pragma once
// Junction edges between a new route and the routes taught before it: each keyframe of the new
// route is matched, as a repeat frame without prediction, against each earlier route (BoW
// candidates, radius-window matching, PnP and the strict verdict). A match is a junction only
// when it faces the same way, and when the next keyframe of the new route agrees with it through
// both routes' own relative transforms: one aliased match (a look-alike corridor) is not enough
// to link two places. Along a stretch where the routes run together one junction is kept every
// `spacing_m`, and always at either route's first or last keyframe (where missions leave a place
// at a route's end).
#include "retrace/bow/vocabulary.hpp"
#include "retrace/common/config.hpp"
#include "retrace/network/route_network.hpp"
#include "retrace/repeat/localizer.hpp"

#include <vector>

namespace retrace {

struct JunctionConfig {
  int min_inliers = 40;         ///< stricter than a repeat's start: a junction is permanent
  double max_angle_deg = 30;    ///< between the two cameras' viewing directions
  double max_distance_m = 1.5;  ///< between the two cameras
  double agree_m = 0.25;        ///< the next keyframe's match agrees within this...
  double agree_deg = 5;         ///< ...and this
  double spacing_m = 2.0;       ///< along the new route between junctions to one route
  LocalizerConfig localizer;

  template <class V>
  void visit(V& v) {
    v("min_inliers", min_inliers), v("max_angle_deg", max_angle_deg);
    v("max_distance_m", max_distance_m), v("agree_m", agree_m), v("agree_deg", agree_deg);
    v("spacing_m", spacing_m);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// Junctions from route `route` to every other route of the network (not added to it).
std::vector<Junction> find_junctions(const RouteNetwork& net, uint32_t route, const Vocabulary& voc,
                                     const JunctionConfig& cfg = {});

/// Adds a newly taught route to the network and links it by the junctions found to the routes
/// before it (teach --into, a scenario's routes, the ROS node's teach into a map). Returns the
/// route's index; the junctions added are appended to `added` when given. Throws InputError as
/// RouteNetwork::add_route does.
uint32_t add_taught_route(RouteNetwork& net, std::string name, Map map, const Vocabulary& voc,
                          std::vector<Junction>* added = nullptr, const JunctionConfig& cfg = {});

/// A keyframe's own features as a frame to localise (pixels and descriptors).
FrameFeatures keyframe_as_frame(const Keyframe& k, const PinholeCamera& camera);

}  // namespace retrace
