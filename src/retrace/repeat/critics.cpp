#include "retrace/repeat/critics.hpp"

#include "retrace/repeat/planner.hpp"

#include <algorithm>
#include <cmath>

namespace retrace {
namespace {

/// The paper's goal critic (Algorithm 1): s_i = 1/3 sum_m (1 - sqrt(0.005 * theta_m[deg])).
class GoalAngleCritic : public Critic {
 public:
  std::string_view name() const override { return "goal_angle"; }
  CriticVerdict score(const Candidate& c, const CriticContext& ctx) const override {
    return {LocalPlanner::goal_score(c.end, ctx.goals), {}};
  }
};

/// Room around the arc's end, saturating: an arc that keeps off the walls scores better, and
/// beyond the saturation distance all score alike.
class ClearanceCritic : public Critic {
 public:
  explicit ClearanceCritic(double saturation_m) : saturation_m_(saturation_m) {}
  std::string_view name() const override { return "clearance"; }
  CriticVerdict score(const Candidate& c, const CriticContext& ctx) const override {
    return {std::min(ctx.grid.clearance(c.end), saturation_m_) / saturation_m_, {}};
  }

 private:
  double saturation_m_;
};

/// Distance from the arc's end to where each moving person will be when the robot gets there
/// (constant velocity), saturating: the side of the corridor away from people scores better.
class AwayFromPeopleCritic : public Critic {
 public:
  static constexpr double kSaturationM = 1.5;  ///< farther than this from everyone: all alike
  std::string_view name() const override { return "away_from_people"; }
  CriticVerdict score(const Candidate& c, const CriticContext& ctx) const override {
    double nearest = kSaturationM;
    for (const MovingObstacle& m : ctx.movers) {
      const Vec2 there = m.position_o + m.velocity_o * ctx.horizon_s;
      nearest = std::min(nearest, std::max(0.0, (c.end - there).norm() - m.radius));
    }
    return {nearest / kSaturationM, {}};
  }
};

template <class C>
std::unique_ptr<Critic> make_plain(const PlannerConfig&) {
  return std::make_unique<C>();
}

std::unique_ptr<Critic> make_clearance(const PlannerConfig& cfg) {
  return std::make_unique<ClearanceCritic>(cfg.clearance_saturation);
}

}  // namespace

const std::vector<CriticEntry>& critic_registry() {
  static const std::vector<CriticEntry> registry{
      {"goal_angle", &CriticWeights::goal_angle, &make_plain<GoalAngleCritic>},
      {"clearance", &CriticWeights::clearance, &make_clearance},
      {"away_from_people", &CriticWeights::away_from_people, &make_plain<AwayFromPeopleCritic>},
  };
  return registry;
}

std::vector<std::pair<std::unique_ptr<Critic>, double>> make_critics(const PlannerConfig& cfg) {
  std::vector<std::pair<std::unique_ptr<Critic>, double>> out;
  for (const CriticEntry& e : critic_registry())
    if (const double w = cfg.critics.*e.weight; w != 0) out.emplace_back(e.make(cfg), w);
  return out;
}

void CriticWeights::validate(const ConfigCheck& c) const {
  c.in_range("goal_angle", goal_angle, 0, 100);
  c.in_range("clearance", clearance, 0, 100);
  c.in_range("away_from_people", away_from_people, 0, 100);
}

}  // namespace retrace
