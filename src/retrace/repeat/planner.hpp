#pragma once
// Local motion planning and multi-goal tracking (paper Sec. III-C.4, Algorithm 1), structured as a
// candidate generator plus critics in the style of Nav2 DWB: pre-cached arcs, a robot-centric
// occupancy grid from the laser with inflation, feasibility against it, and the weighted critics
// of critics.hpp (the paper's goal angle among them). Every candidate's scores can be dumped.
#include "retrace/common/config.hpp"
#include "retrace/geometry/se3.hpp"
#include "retrace/repeat/critics.hpp"
#include "retrace/repeat/footprint.hpp"
#include "retrace/sensors/laser.hpp"

#include <memory>
#include <string>
#include <vector>

namespace retrace {

struct PlannerConfig {
  int candidates = 25;  ///< K arcs over [-max_angle, max_angle]
  double max_angle_deg = 60;
  double speed = 0.3;  ///< fixed forward speed of the arcs (paper: 0.3 m/s)
  double horizon_s = 1.0;
  bool second_stage = true;  ///< repeat the arc set at each end point (paper figure)
  double grid_resolution = 0.05;
  double grid_extent = 4.0;  ///< metres around the robot covered by the grid
  /// Rectangular footprint about the base; the defaults are the simulated robot's (sim/world.hpp
  /// RobotGeometry: chassis length x outer wheel width), which the simulator also sets here.
  double robot_length = 0.5, robot_width = 0.44;
  double inflation_margin = 0.06;   ///< clearance kept around the footprint
  double near_goal_distance = 0.5;  ///< Algorithm 1's near-goal branch
  double max_v = 0.35, max_w = 0.9;
  double max_accel = 0.5, max_angular_accel = 2.0;  ///< command limits per second
  double arrival_tolerance = 0.015;                 ///< final goal: arrived when closer than this
  double clearance_saturation = 0.8;  ///< the clearance critic: no better beyond this (m)
  /// What the laser could not see (laser.hpp, unseen_points): a run of unknown beams wider than
  /// this is blocked at unknown_range_m (narrower runs take their neighbours' ranges).
  double unknown_gap_deg = 3;
  double unknown_range_m = 0.5;
  CriticWeights critics;

  template <class V>
  void visit(V& v) {
    v("candidates", candidates), v("max_angle_deg", max_angle_deg), v("speed", speed),
        v("horizon_s", horizon_s);
    v("second_stage", second_stage), v("grid_resolution", grid_resolution),
        v("grid_extent", grid_extent);
    v("robot_length", robot_length), v("robot_width", robot_width),
        v("inflation_margin", inflation_margin);
    v("near_goal_distance", near_goal_distance), v("max_v", max_v), v("max_w", max_w);
    v("max_accel", max_accel), v("max_angular_accel", max_angular_accel);
    v("arrival_tolerance", arrival_tolerance), v("clearance_saturation", clearance_saturation);
    v("unknown_gap_deg", unknown_gap_deg), v("unknown_range_m", unknown_range_m);
    v.section("critics", critics);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
  Footprint footprint() const { return {robot_length, robot_width, inflation_margin}; }
};

/// Robot-centric occupancy grid (x forward, y left) from one scan, with a distance transform so
/// that a rectangular footprint can be checked quickly: surely free beyond the circumscribed
/// radius, surely blocked inside the inscribed one, checked against the scan points in between.
/// Its obstacles: the scan's returns, what the scan could not see (unseen_points, with
/// `unknown_gap_rad` and `unknown_range`) and the extra points given.
class OccupancyGrid {
 public:
  /// Unseen points inside `body` (the robot's own footprint: a sector its body hides from the
  /// laser) are left out; those beyond it along the same beams stay.
  OccupancyGrid(double extent, double resolution, double unknown_gap_rad = 3 * M_PI / 180,
                double unknown_range = 0.5, Footprint body = {});
  void build(const LaserScan& scan, const LaserGeometry& geom, const std::vector<Vec2>& extra = {});
  /// Distance (m) from `p` to the nearest obstacle cell (large when none).
  double clearance(const Vec2& p) const;
  /// True when the footprint (half extents hl, hw, plus margin) at `pose` touches an obstacle.
  bool footprint_blocked(const Pose2& pose, double hl, double hw, double margin) const;
  bool occupied_raw(const Vec2& p) const;
  const std::vector<Vec2>& points() const { return points_; }

 private:
  int index(const Vec2& p) const;
  double extent_, res_, unknown_gap_rad_, unknown_range_;
  Footprint body_;
  int n_;
  std::vector<uint8_t> raw_;
  std::vector<float> dist_;
  std::vector<Vec2> points_;
};

struct Candidate {
  double omega = 0;                               ///< first-stage angular velocity
  std::vector<Pose2> samples;                     ///< first-stage poses in the robot frame
  std::vector<std::vector<Pose2>> continuations;  ///< second stage: the arc fan from the end point
  Vec2 end{0, 0};
  bool feasible = true;
  std::string infeasible_reason;
  std::vector<double> scores;  ///< one per critic of the planner, in its order
  std::string rejected;        ///< by a critic: its name and reason
  double total = 0;            ///< the weighted sum of the scores
};

enum class PlanBranch { Candidates, NearGoal, Blocked };

struct PlanResult {
  double v = 0, w = 0;
  PlanBranch branch = PlanBranch::Candidates;
  int best = -1;
  int feasible = 0;
  bool way_free = true;  ///< NearGoal: the straight way to the goal is free
};

/// Laser end points of a scan in the robot frame.
std::vector<Vec2> scan_points(const LaserScan& scan, const LaserGeometry& geom);

class LocalPlanner {
 public:
  explicit LocalPlanner(PlannerConfig cfg = {});
  /// Adds a critic after those of the config (one not in critic_registry(), e.g. an
  /// application's own).
  void add_critic(std::unique_ptr<Critic> critic, double weight) {
    critics_.emplace_back(std::move(critic), weight);
  }
  /// Moving obstacles in the robot frame for the critics of the next select().
  void set_movers(std::vector<MovingObstacle> movers_r) { movers_ = std::move(movers_r); }
  /// Algorithm 1: goals in the robot frame (nearest first, the first three are scored).
  /// `final_goal`: the first goal is the route's end (Algorithm 1 stops before it when blocked;
  /// an intermediate goal behind an obstacle is instead tracked through the candidates).
  PlanResult plan(const LaserScan& scan, const LaserGeometry& geom, const std::vector<Vec2>& goals,
                  bool final_goal = true);
  /// Lifecycle split of plan(): build the grid and check the candidates once per cycle...
  /// `remembered`: obstacle points from recent scans, in the current robot frame (the laser sees
  /// only the front half; the memory covers the robot's sides while it turns past an object).
  void prepare(const LaserScan& scan, const LaserGeometry& geom,
               const std::vector<Vec2>& remembered = {});
  /// ...then score them against the goals.
  PlanResult select(const std::vector<Vec2>& goals, bool final_goal);
  /// A goal so close to an obstacle that the robot cannot stand there.
  bool goal_unreachable(const Vec2& g) const;
  /// Paper's score of one end point against goals: 1/3 sum_m (1 - sqrt(0.005 * theta_m[deg])).
  static double goal_score(const Vec2& end, const std::vector<Vec2>& goals);
  const std::vector<Candidate>& candidates() const { return cands_; }
  const OccupancyGrid& grid() const { return grid_; }
  /// One line per candidate: omega, feasibility and reason, each critic's score and the total.
  std::string dump() const;
  const PlannerConfig& config() const { return cfg_; }
  /// Straight drive (turning first to face `to`) from the robot to `to` is collision-free.
  bool path_free(const Vec2& from, const Vec2& to) const;
  bool pose_blocked(const Pose2& p) const;
  /// Rotating in place is safe (nothing within the footprint's circumscribed radius).
  bool can_rotate() const;

 private:
  void check(Candidate& c) const;
  PlannerConfig cfg_;
  std::vector<Candidate> cached_;  ///< pre-computed arcs (the paper's InitCandidateTrajectory)
  std::vector<Candidate> cands_;
  OccupancyGrid grid_;
  std::vector<std::pair<std::unique_ptr<Critic>, double>> critics_;  ///< with their weights
  std::vector<MovingObstacle> movers_;
};

}  // namespace retrace
