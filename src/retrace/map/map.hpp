#pragma once
#include "retrace/geometry/camera.hpp"
#include "retrace/map/keyframe.hpp"

#include <filesystem>
#include <map>
#include <optional>
#include <string>

namespace retrace {

struct MapStats {
  size_t keyframes = 0, points = 0, loops = 0, expanded_frames = 0, merged_keyframes = 0;
  double route_length_m = 0;  ///< sum of relative translations along the chain
};

/// The map owns its keyframes, kept in chain (route) order; other modules hold ids.
class Map {
 public:
  Map() = default;
  Map(PinholeCamera camera, SE3 T_robot_camera)
      : camera_(camera), T_robot_camera_(T_robot_camera) {}

  /// Assigns the id; appends to the chain. Expanded frames that come with it keep their ids,
  /// and later ones are numbered after them.
  KeyframeId add(Keyframe kf);
  const Keyframe& at(KeyframeId id) const;
  Keyframe& at(KeyframeId id);
  bool contains(KeyframeId id) const { return index_.count(id.value) > 0; }
  /// Position in the chain (0 = start) of a keyframe.
  size_t position(KeyframeId id) const;
  const std::vector<Keyframe>& keyframes() const { return keyframes_; }
  size_t size() const { return keyframes_.size(); }
  bool empty() const { return keyframes_.empty(); }
  /// Next keyframe along the chain, if any.
  std::optional<KeyframeId> next(KeyframeId id) const;
  /// T_a_b by composing relative transforms along the chain (a before or after b).
  SE3 relative(KeyframeId a, KeyframeId b) const;
  /// Replaces the whole chain (redundancy reduction does): the keyframes keep their ids, which
  /// must be ids this map assigned, each at most once; loop edges must point into the new chain.
  /// Throws std::invalid_argument otherwise (the map is then unchanged).
  void replace_chain(std::vector<Keyframe> chain);
  /// Sets (or replaces) keyframe `id`'s loop edge; its target must be another keyframe of the
  /// map. Throws std::out_of_range / std::invalid_argument otherwise.
  void set_loop(KeyframeId id, const LoopEdge& edge);
  /// Attaches a frame seen during repeat to keyframe `id` (paper Sec. III-C.2) and assigns its
  /// id; returns its position in the keyframe's `expanded` list.
  /// The frame belongs to the experience begun by begin_experience (unlabelled before any);
  /// `uses` carries a count over when frames move between maps.
  size_t attach_expanded(KeyframeId id, const SE3& T_keyframe_frame, FeatureSet features,
                         std::optional<uint32_t> experience = std::nullopt, uint32_t uses = 0);

  /// Frames attached from now on belong to a new experience (a repeat): `label` says which run,
  /// `when` when (free text). It enters experiences() with its first frame, so a repeat that
  /// expands nothing leaves no trace. Returns its id.
  uint32_t begin_experience(std::string label, std::string when);
  /// The experiences that have frames in the map, oldest first.
  const std::vector<Experience>& experiences() const { return experiences_; }
  /// Expanded frames of experience `id` (0: the unlabelled ones).
  size_t expanded_of(uint32_t experience) const;
  /// Expanded frame `e` of keyframe `k`, or null.
  const ExpandedFrame* expanded(KeyframeId k, ExpandedFrameId e) const;
  ExpandedFrame* expanded(KeyframeId k, ExpandedFrameId e);
  /// A trusted match on expanded frame `e` of keyframe `k`: counts towards its usefulness.
  void count_use(KeyframeId k, ExpandedFrameId e);
  /// Bounds the map: keeps at most `cap_per_keyframe` expanded frames on each keyframe, dropping
  /// the least used first (ties: the older experience, then the older frame), and forgets the
  /// experiences left without frames. Returns how many frames were dropped. Expanded-frame
  /// positions change: a Localizer built before must be rebuilt.
  size_t prune_expanded(size_t cap_per_keyframe);
  /// The experience frames are attached to now (begin_experience), if one was begun.
  std::optional<uint32_t> current_experience() const;
  /// Removes experience `id` and every expanded frame of it (a repeat whose frames are not to
  /// be trusted); returns how many frames went. Positions change as for prune_expanded.
  size_t forget_experience(uint32_t id);

  const PinholeCamera& camera() const { return camera_; }
  const SE3& T_robot_camera() const { return T_robot_camera_; }
  uint64_t vocabulary_checksum = 0;  ///< vocabulary the map was taught with (0 = unknown)
  /// How the teach computed the descriptors (files of version 1: BRIEF at scale 1, then the
  /// only way).
  DescriptorSettings descriptors;
  bool clustered = false;
  size_t raw_keyframes = 0;  ///< before clustering

  MapStats stats() const;

  /// Versioned binary file (magic, version, sizes, checksum), written atomically.
  void save(const std::filesystem::path& file) const;
  static Map load(const std::filesystem::path& file);  ///< throws InputError on bad files
  /// The file's payload without its checksum (a route network embeds its routes' maps so), and
  /// back; `name` names the map in errors.
  std::vector<uint8_t> serialize() const;
  static Map deserialize(const std::vector<uint8_t>& payload, const std::string& name);
  static bool is_map_payload(const std::vector<uint8_t>& payload);  ///< starts with the magic

 private:
  void reindex();  ///< rebuilds the id -> chain position index

  PinholeCamera camera_;
  SE3 T_robot_camera_ = SE3::Identity();
  std::vector<Keyframe> keyframes_;
  std::map<uint32_t, size_t> index_;
  uint32_t next_id_ = 0;
  uint32_t next_expanded_ = 0;
  bool has_experience(uint32_t id) const;  ///< listed in experiences_
  std::vector<Experience> experiences_;
  /// The experience frames are attached to now (begin_experience), entered in experiences_
  /// with its first frame.
  std::optional<Experience> current_experience_;
  uint32_t next_experience_ = 1;
};

/// How far the camera's mount on the robot now (`T_robot_camera_now`) is from the one the map
/// was taught with, as "0.12 m and 4.0 deg from ..." when beyond `tolerance_m` or
/// `tolerance_deg`; empty when within both. A repeat computes the robot's pose from the camera's
/// through the taught mount. When the mount now differs, either the camera moved (each match
/// would then give a pose off by the difference, and the robot would steer off its route by it)
/// or the mount now is wrong; which one cannot be told from the images, so a repeat refuses.
std::string camera_mount_difference(const Map& map, const SE3& T_robot_camera_now,
                                    double tolerance_m = 0.03, double tolerance_deg = 2.0);

}  // namespace retrace
