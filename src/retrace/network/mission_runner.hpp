#pragma once
// A mission over a route network, one cycle at a time, with the Repeater's inputs and outputs:
//   locating  the robot stands (or turns in place to look around, where the laser leaves room)
//             while the NetworkLocator finds where it is on the whole network; nothing within
//             `locate_timeout_s`: Lost, unmoved;
//   planning  the shortest path to the goal from the keyframe found; none: refused (Lost, with
//             the reason), unmoved;
//   driving   a Repeater on the path as one chain (linearize). Lost on it (the view matched
//             nothing for the repeat's lost_timeout_s), the robot stops and localises on the
//             whole network again, and plans anew from there, up to `relocalizations` times.
// The simulator's missions and the ROS node run this same loop.
#include "retrace/network/mission.hpp"
#include "retrace/network/network_locator.hpp"
#include "retrace/repeat/repeater.hpp"

#include <memory>
#include <optional>
#include <string>

namespace retrace {

struct MissionRunnerConfig {
  double locate_timeout_s = 15;  ///< not localised on the network by then: lost
  int relocalizations = 2;       ///< lost on the path: localise on the whole network again
  LookAroundConfig look;
  MissionConfig plan;
};

/// Whether the laser sees the first metres of a path planned from a start fix where the fix
/// puts them: each of the path's keyframes 0.5-3 m from the robot (robot-base positions, from
/// the fix and the chain's relative transforms) that lies in the laser's field is checked
/// along its beam, and a return more than 0.3 m short of it means the path runs into something
/// (a wall): the fix is wrong (a look-alike place elsewhere) or the way is blocked, and the robot
/// must not drive on it. Beams without a valid return say nothing. Returns "" when the laser
/// agrees, else why not; a path whose first metres the laser cannot check at all does not agree.
std::string start_path_against_laser(const Map& chain, const SE3& T_k_c, const SE3& T_robot_camera,
                                     const LaserScan& scan, const LaserGeometry& laser);

class MissionRunner {
 public:
  /// The network must outlive the runner; its routes get the frames the repeat expands the
  /// path with when merge_expanded() is called.
  MissionRunner(RouteNetwork& net, NodeRef goal, const Vocabulary& voc, const StereoCamera& camera,
                const LaserGeometry& laser, RepeatConfig cfg, MissionRunnerConfig mcfg = {});
  RepeatOutput step(const RepeatInput& in);

  bool refused() const { return !refusal_.empty(); }
  const std::string& refusal() const { return refusal_; }
  /// The path planned last, the fix it was planned from, and when that fix came (input time).
  const std::optional<MissionPath>& path() const { return path_; }
  const std::optional<NetworkFix>& fix() const { return fix_; }
  double first_fix_s() const { return first_fix_s_; }  ///< since the first step; -1: none yet
  double fix_s() const { return fix_s_; }              ///< of fix(), since the first step
  int relocalizations_used() const { return relocalized_; }
  /// The chain being driven (null while locating) and the network keyframe of each of its
  /// keyframes.
  Map* chain() { return mission_ ? &mission_->map : nullptr; }
  const Repeater* repeater() const { return repeater_.get(); }
  RepeatStats stats() const;      ///< over every path driven, and the frames spent locating
  double route_progress() const;  ///< of the path being driven
  /// Frames the repeats attached go back to the network's keyframes; returns how many.
  size_t merge_expanded();

 private:
  RepeatOutput locate(const RepeatInput& in);
  void start_locating(double now);
  RouteNetwork& net_;
  NodeRef goal_;
  const Vocabulary& voc_;
  StereoCamera camera_;
  LaserGeometry laser_;
  RepeatConfig cfg_;
  MissionRunnerConfig mcfg_;
  Frontend frontend_;
  std::unique_ptr<NetworkLocator> locator_;
  LookAround look_;
  double started_s_ = -1, locate_since_s_ = -1, first_fix_s_ = -1, fix_s_ = -1;
  std::optional<NetworkFix> fix_;
  std::optional<MissionPath> path_;
  std::unique_ptr<MissionMap> mission_;
  std::unique_ptr<Repeater> repeater_;
  RepeatStats done_stats_;  ///< of the paths given up, and the locating frames
  std::vector<std::unique_ptr<MissionMap>> driven_;  ///< paths given up (their expanded frames)
  int relocalized_ = 0;
  int laser_refused_ = 0;  ///< fixes whose path the laser contradicted (start_path_against_laser)
  bool done_ = false;
  std::string refusal_;
};

}  // namespace retrace
