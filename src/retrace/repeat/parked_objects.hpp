#pragma once
// Parked objects: compact things that stand in the corridor in front of its walls (a cart
// parked at the wall, a bin, a standing person), seen as a foreground blob in the scan. A cart
// pushed without looking may set off from its place at any moment, straight across the corridor;
// a robot passing it close cannot leave the cart's lane in the second it takes to arrive, and the
// laser cannot tell a parked cart from a cabinet. So the repeat gives every parked object a wide
// berth: the detour planner prefers paths `berth_m` further from it (within the route's band),
// and the robot passes on the far side of the corridor when there is room.
#include "retrace/common/config.hpp"
#include "retrace/geometry/se3.hpp"

#include <functional>
#include <vector>

namespace retrace {

struct ParkedConfig {
  /// Extra distance the detour planner prefers to keep from a parked object's edge (beyond the
  /// robot's minimum clearance); 0 turns the berth off.
  double berth_m = 1.0;
  double berth_weight = 4.0;  ///< cost factor of a path cell at the object's minimum clearance
  /// Blobs seen narrower are clutter or a person seen face-on (whose lane, once they walk, is not
  /// a cart's: attentive people stop for the robot)...
  double min_extent_m = 0.47;
  double max_extent_m = 1.0;  ///< ...wider ones structure (a wall between two doors)
  int min_points = 6;         ///< beams on the blob
  /// A blob ends where the next return is this much further along its beam (a shadow edge)...
  double depth_jump_m = 0.05;
  double gap_m = 0.15;    ///< ...or further than this from it
  int confirm_scans = 3;  ///< seen at the same place in this many scans before it counts
  double same_place_m = 0.25;
  double keep_s = 60;  ///< forgotten this long after last seen (or when seen gone)

  template <class V>
  void visit(V& v) {
    v("berth_m", berth_m), v("berth_weight", berth_weight), v("min_extent_m", min_extent_m),
        v("max_extent_m", max_extent_m);
    v("min_points", min_points), v("depth_jump_m", depth_jump_m), v("gap_m", gap_m),
        v("confirm_scans", confirm_scans);
    v("same_place_m", same_place_m), v("keep_s", keep_s);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

struct ForegroundBlob {
  Vec2 centre{0, 0};  ///< frame of the points given
  double radius = 0;  ///< half the distance between its end points
};

/// Blobs of one scan that stand in front of what is beside them: runs of neighbouring returns
/// (`points` in beam order, with `origin` the laser's position in the same frame) that end, on
/// both sides, at a shadow edge where the next return lies further away (or at the scan's end is
/// not allowed: a blob cut by the field's edge is not seen whole). A wall between two recessed
/// doors ends where the next return is nearer or level, and is no blob.
std::vector<ForegroundBlob> foreground_blobs(const std::vector<Vec2>& points, const Vec2& origin,
                                             const ParkedConfig& cfg);

struct ParkedObject {
  Vec2 position_o{0, 0};  ///< odometry frame
  double radius = 0;
  double last_seen_s = 0;
  int sightings = 0;
  /// A mover at `mover_o` is this object setting off: within 0.3 m beyond its radius (the
  /// tracker's association distance).
  bool set_off_by(const Vec2& mover_o) const {
    return (mover_o - position_o).norm() < radius + 0.3;
  }
};

class ParkedObjects {
 public:
  explicit ParkedObjects(ParkedConfig cfg = {}) : cfg_(cfg) {}
  /// One scan's blobs (odometry frame) at time `now`. `still_there(p, r)`: the obstacle memory
  /// still holds something within r of p (a parked object beside or behind the robot is out of
  /// the laser's view, and kept while the memory keeps it). `movers_o`: an object with a mover
  /// near it set off (it is a mover now, and tracked as one).
  void update(const std::vector<ForegroundBlob>& blobs_o, double now,
              const std::function<bool(const Vec2&, double)>& still_there,
              const std::vector<Vec2>& movers_o);
  /// Those seen often enough to count.
  std::vector<ParkedObject> confirmed() const;
  const ParkedConfig& config() const { return cfg_; }

 private:
  ParkedConfig cfg_;
  std::vector<ParkedObject> objects_;
};

}  // namespace retrace
