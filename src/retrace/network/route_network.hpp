#pragma once
// A network of taught routes. Each teach session adds a route, a keyframe chain with relative
// transforms (a Map, as the paper's); where a route starts on, meets or runs along another in the
// same direction, a junction edge links a keyframe of one to a keyframe of the other with the
// relative transform that place recognition and PnP measured. There is no global frame: a path
// across routes is composed from chain and junction transforms only, as a loop edge is.
//
// Places name keyframes ("dock-2"), so that a mission can say where to go.
#include "retrace/map/map.hpp"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace retrace {

/// A keyframe of the network: which route, which keyframe of it.
struct NodeRef {
  uint32_t route = 0;
  KeyframeId keyframe;
  auto operator<=>(const NodeRef&) const = default;
};

/// `a` and `b` saw the same place facing the same way: T_a_b is b's camera in a's camera. A
/// junction is driven either way (b after a, or a after b): both face along their routes.
struct Junction {
  NodeRef a, b;
  SE3 T_a_b = SE3::Identity();
  int inliers = 0;
};

struct Place {
  std::string name;
  NodeRef at;
};

struct Route {
  std::string name;
  Map map;
};

class RouteNetwork {
 public:
  RouteNetwork() = default;
  /// A network of the one route `map` (an old single-route map file loads so).
  static RouteNetwork of(Map map, std::string route_name = "route-0");

  /// Adds a route; its camera and vocabulary must be those of the routes before it (the
  /// keyframes of all of them are matched against one another). Returns its index.
  /// Throws InputError otherwise, naming what differs.
  uint32_t add_route(std::string name, Map map);
  /// Throws std::invalid_argument when an end is not a keyframe of the network or both ends are
  /// on one route (that is a loop edge, the route's own).
  void add_junction(const Junction& j);
  /// Names a keyframe. Throws InputError for an empty name, a name already given to another
  /// keyframe, or a keyframe that is not in the network.
  void add_place(const std::string& name, NodeRef at);

  const std::vector<Route>& routes() const { return routes_; }
  Route& route(uint32_t r);
  const Route& route(uint32_t r) const;
  const std::vector<Junction>& junctions() const { return junctions_; }
  const std::vector<Place>& places() const { return places_; }
  const Place* place(const std::string& name) const;  ///< nullptr when there is none
  std::optional<uint32_t> find_route(const std::string& name) const;  ///< its index, by name
  const Keyframe& keyframe(const NodeRef& n) const;
  bool contains(const NodeRef& n) const;
  /// The first and the last keyframe of route r.
  NodeRef route_start(uint32_t r) const;
  NodeRef route_end(uint32_t r) const;
  /// Resolves "NAME" (a place), "end:R" / "start:R" (route R by name or index) or "R:ID" (a
  /// keyframe id of route R). Throws InputError naming the places there are.
  NodeRef resolve(const std::string& where) const;
  std::string describe(const NodeRef& n) const;  ///< "office/kf 12 (dock-2)"
  bool empty() const { return routes_.empty(); }
  size_t keyframes() const;

  /// Versioned binary file with a checksum, written atomically. A single-route network is
  /// written as a plain map file, which every earlier version reads.
  void save(const std::filesystem::path& file) const;
  /// Reads a network file or a plain map file (one route). Throws InputError on bad files.
  static RouteNetwork load(const std::filesystem::path& file);

 private:
  std::vector<Route> routes_;
  std::vector<Junction> junctions_;
  std::vector<Place> places_;
};

}  // namespace retrace
