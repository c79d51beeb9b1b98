#pragma once
// The local planner's critics, in the style of Nav2's DWB: each scores a feasible candidate arc in
// [0, 1] (higher is better) or rejects it with a reason; the planner picks the candidate with the
// largest weighted sum. A new critic is a class (here or in a file of its own), a weight in
// CriticWeights and one line in critic_registry().
#include "retrace/common/config.hpp"
#include "retrace/repeat/moving_obstacles.hpp"

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace retrace {

struct Candidate;
class OccupancyGrid;
struct PlannerConfig;

/// Weights of the critics; 0 leaves a critic out.
struct CriticWeights {
  double goal_angle = 1.0;      ///< the paper's s_i: the arc's end towards the first three goals
  double clearance = 0.15;      ///< ours: room around the arc's end
  double away_from_people = 0;  ///< ours: the arc's end far from where moving people will be

  template <class V>
  void visit(V& v) {
    v("goal_angle", goal_angle), v("clearance", clearance), v("away_from_people", away_from_people);
  }
  void validate(const ConfigCheck& c) const;  ///< throws InputError naming the key
};

/// What the critics see in one planning cycle (robot frame: x forward, y left).
struct CriticContext {
  const std::vector<Vec2>& goals;  ///< nearest first
  const OccupancyGrid& grid;
  const std::vector<MovingObstacle>& movers;  ///< position and velocity in the robot frame
  double horizon_s = 1;                       ///< the time an arc's first stage takes
};

struct CriticVerdict {
  double score = 0;      ///< in [0, 1], higher is better
  std::string rejected;  ///< not empty: the candidate is rejected, and this is why
};

class Critic {
 public:
  virtual ~Critic() = default;
  virtual std::string_view name() const = 0;
  /// Once per cycle, before the candidates are scored.
  virtual void prepare(const CriticContext&) {}
  virtual CriticVerdict score(const Candidate& c, const CriticContext& ctx) const = 0;
};

struct CriticEntry {
  const char* name;
  double CriticWeights::*weight;
  std::unique_ptr<Critic> (*make)(const PlannerConfig&);
};

/// Every critic, in the order their weighted scores are summed.
const std::vector<CriticEntry>& critic_registry();

/// The critics of non-zero weight, with their weights, in registry order.
std::vector<std::pair<std::unique_ptr<Critic>, double>> make_critics(const PlannerConfig& cfg);

}  // namespace retrace
