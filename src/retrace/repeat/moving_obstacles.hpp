#pragma once
// Moving obstacles (people, carts, beds) from successive laser scans: the scan is split into
// clusters of neighbouring points, clusters up to 1.6 m are tracked in the odometry frame by
// nearest-neighbour association (small and large ones apart, each judged by its own test), and
// their velocity is estimated; a track that keeps moving is a moving obstacle.
// The repeater stops by time to collision against them and never stores them as static obstacles.
#include "retrace/common/config.hpp"
#include "retrace/geometry/se3.hpp"

#include <algorithm>
#include <deque>
#include <functional>
#include <vector>

namespace retrace {

struct MovingObstacleConfig {
  double cluster_gap_m = 0.15;  ///< neighbouring scan points closer than this form one object
  double max_size_m = 0.9;      ///< larger clusters are judged by the stricter test below
  /// Clusters up to this size (a wide cart or a bed seen head-on, people walking abreast; a
  /// 0.8 m cart seen at a slant is 1 m across) are tracked, and judged moving only when their
  /// face itself moved: over the window, its points' median distance to the face seen then
  /// (taken both ways) must grow at more than half the speed threshold, and its centre move
  /// faster than it. A wall's piece changes at its ends as the robot drives or as noise splits
  /// it anew, which moves its centre, but not its points off the line they lay on. The
  /// threshold is min_speed, or min_speed_still / min_speed_ahead when they apply now. Larger
  /// clusters are structure; at most max_size_m (0): no large clusters.
  double max_large_size_m = 1.6;
  int min_points = 4;         ///< an object shows at least this many points facing the laser
  double associate_m = 0.45;  ///< a track continues to the nearest cluster within this
  double min_speed = 0.2;     ///< m/s; slower tracks count as static...
  /// ...unless seen moving faster than this while the robot stood still (m/s): without the
  /// robot's own motion a static object's centroid does not wander, and a cart pushed slowly
  /// at a waiting robot is a mover all the same.
  double min_speed_still = 0.08;
  /// ...or faster than this straight ahead of the robot (within ahead_cone_deg of its heading,
  /// nearer than ahead_range_m), moving along the line of sight: a face seen square-on does
  /// not wander as the robot drives up to it, and a slow cart pushed ahead on the route is a
  /// mover all the same (it may stop and turn back at the robot).
  double min_speed_ahead = 0.1;
  double ahead_cone_deg = 20;
  double ahead_range_m = 5;
  /// An object that stood long enough to be structure and sets off is judged over this
  /// shorter window, against start_speed: a cart that starts beside the robot is a mover a
  /// few scans sooner, when every tenth of a second counts.
  double start_window_s = 0.3;
  double start_speed = 0.25;
  double window_s = 1.0;          ///< speed is judged from the displacement over this long...
  double min_static_share = 0.4;  ///< ...and a cluster this much on old structure is static
  double static_age_s = 0.7;      ///< structure: obstacle cells first seen this long ago
  double smoothing = 0.5;         ///< weight of the newest velocity in the running estimate
  double forget_s = 1.0;          ///< a track unseen for this long is dropped

  template <class V>
  void visit(V& v) {
    v("cluster_gap_m", cluster_gap_m), v("max_size_m", max_size_m), v("min_points", min_points),
        v("associate_m", associate_m), v("min_speed", min_speed);
    v("min_speed_still", min_speed_still), v("min_speed_ahead", min_speed_ahead),
        v("ahead_cone_deg", ahead_cone_deg), v("ahead_range_m", ahead_range_m);
    v("start_window_s", start_window_s), v("start_speed", start_speed);
    v("window_s", window_s), v("min_static_share", min_static_share),
        v("static_age_s", static_age_s);
    v("smoothing", smoothing), v("forget_s", forget_s);
    v("max_large_size_m", max_large_size_m);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

struct MovingObstacle {
  int id = 0;
  Vec2 position_o{0, 0};  ///< centre, odometry frame
  Vec2 velocity_o{0, 0};  ///< m/s, odometry frame
  double radius = 0.2;    ///< half the cluster's extent
  /// Slower than this it counts as static: MovingObstacleConfig::min_speed, or the lower
  /// min_speed_still / min_speed_ahead for a track seen moving while the robot stood still or
  /// straight ahead of it.
  double min_speed = 0.2;
  /// Its size while it stood parked before it set off (parked_objects.hpp: seen from more
  /// sides than as it starts), 0 when it was never seen parked.
  double parked_radius = 0;
  double size_radius() const { return std::max(radius, parked_radius); }
};

class MovingObstacleTracker {
 public:
  explicit MovingObstacleTracker(MovingObstacleConfig cfg = {}) : cfg_(cfg) {}
  /// One scan's end points in the robot frame (in beam order) at pose T_o_r. `on_structure`
  /// tells whether a point (odometry frame) lies on long-known static structure. Returns, per
  /// point, whether it lies on an obstacle currently judged to be moving.
  std::vector<bool> update(const std::vector<Vec2>& points_r, const Pose2& T_o_r, double time_s,
                           const std::function<bool(const Vec2&)>& on_structure = {});
  /// Tracks currently judged to be moving.
  std::vector<MovingObstacle> moving() const;
  /// Where the moving tracks were over the last window (odometry frame), with their radius.
  std::vector<std::pair<Vec2, double>> moving_trails() const;

 private:
  struct Track {
    int id = 0;
    Vec2 position_o{0, 0}, velocity_o{0, 0};
    double radius = 0.2, last_s = 0;
    int updates = 0;
    bool on_structure = false;
    /// Its clusters are larger than max_size_m: the stricter test applies. A track only ever
    /// takes clusters of its own size class.
    bool large = false;
    /// How fast its face moved off the face seen a window before (m/s; -1: not yet known),
    /// and the speed threshold that applies to it now.
    double face_speed = -1, large_min_speed = 0;
    std::deque<std::pair<double, std::vector<Vec2>>> faces;  ///< (time, points, odometry frame)
    double left_structure_s = -1;  ///< when it last stopped lying on structure
    /// Judged moving at its last update. A slow mover's face lands within a cell of where it
    /// stood moments ago, which the memory may hold as structure: once moving, only its speed
    /// decides.
    bool moving = false;
    /// Seen moving while the robot stood (faster than min_speed_still) or straight ahead of
    /// it (faster than min_speed_ahead): its lower threshold, kept for the track's life.
    double seen_moving_at = -1;
    std::deque<std::pair<double, Vec2>> history;  ///< (time, centre) over the last window
  };
  bool is_moving(const Track& t) const;
  /// Keeps `face` (a large cluster's points) in the track's faces; how fast it moved off the
  /// oldest one kept (m/s), or -1 before it has been seen for 0.4 of the window.
  double face_speed(Track& t, std::vector<Vec2> face, double time_s) const;
  /// Speed from the displacement over the last `window` seconds; -1 while not yet seen so long.
  double speed_over(const Track& t, double window) const;
  double speed_over_window(const Track& t) const { return speed_over(t, cfg_.window_s); }
  /// Whether `t` stood as structure until moments ago and now moves off it fast.
  bool just_set_off(const Track& t) const;
  double min_speed(const Track& t) const;
  /// Whether the robot stood still (within the odometry's noise) over the last window.
  bool robot_still() const;
  /// The lower threshold that applies to `t` now (straight ahead of the robot at T_o_r, or the
  /// robot standing still), or -1 when none does.
  double low_threshold(const Track& t, const Pose2& T_o_r, bool still) const;
  MovingObstacleConfig cfg_;
  std::vector<Track> tracks_;
  std::deque<std::pair<double, Pose2>> robot_poses_;  ///< (time, pose) over the last window
  bool still_ = false;  ///< the robot stood still over the window, as of the last update
  int next_id_ = 0;
};

/// First time (s) within `horizon_s` at which a robot driving the arc (v, w) from the origin of
/// its frame comes closer than `clearance` to the obstacle's predicted position (constant
/// velocity), or a negative value when it never does. `obstacle` is in the robot frame.
double time_to_conflict(const MovingObstacle& obstacle_r, double v, double w, double clearance,
                        double horizon_s, double step_s = 0.1);

}  // namespace retrace
