#pragma once
// MPDM (multi-policy decision making) for highway driving, seeded by behaviour prediction.
//
// One RunOnce per planning cycle:
//   1. every tracked vehicle gets P(LK), P(LCL), P(LCR) from the BehaviorPredictor;
//   2. joint neighbour scenarios are sampled from those likelihoods: the most likely joint
//      assignment first, then distinct assignments drawn by likelihood (the neighbours close to the
//      ego only; the others keep their most likely policy);
//   3. each candidate ego policy (lane keep / change left / change right x speed keep /
//      accelerate / decelerate, where the lane exists) is forward-simulated closed loop with every
//      scenario over the horizon and scored (reward.h);
//   4. the policy with the best risk-adjusted reward wins: likelihood-weighted expected reward
//      blended with the CVaR of the worst scenarios. When no policy is safe, the flagged fallback
//      (brake in lane) is returned.
// Anytime: scenarios are evaluated most likely first, for all policies at once, so a deadline cut
// leaves every policy scored on the same, most likely scenarios.
//
// The class is free of middleware: the DDS node (dds/) and the closed-loop evaluation feed it
// plain structs. Init/RunOnce seams after EPSILON's planners.

#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/vehicle.h"
#include "mpdm/planner/config.h"
#include "mpdm/policies/lane_policies.h"
#include "mpdm/prediction/behavior_predictor.h"

namespace mpdm {

// A candidate ego policy.
struct EgoPolicy {
  LateralIntent lateral = LateralIntent::kKeep;
  SpeedVariant speed = SpeedVariant::kKeep;
  bool operator==(const EgoPolicy&) const = default;
};
std::string ToString(const EgoPolicy& policy);  // e.g. "LK-keep", "LCL-accelerate"
// Parses ToString's form; std::nullopt on anything else.
std::optional<EgoPolicy> ParseEgoPolicy(const std::string& text);
// The 9 policies in a fixed order (LK first).
const std::vector<EgoPolicy>& AllEgoPolicies();

// A vehicle as tracked: its recent world-frame states, oldest first, one per 0.1 s (the last at
// the planning time). One state is enough for forward simulation; prediction uses up to 2 s.
struct TrackedVehicle {
  std::int64_t id = 0;
  VehicleShape shape;
  std::vector<VehicleState> history;
  const VehicleState& now() const { return history.back(); }
};

// Where the ego must go. target_lane 0: no preference. With an exit, the ego must be in
// target_lane before s = exit_s (the navigation term grows as the exit approaches).
struct RoutePreference {
  int target_lane = 0;
  double exit_s = std::numeric_limits<double>::infinity();
};

struct PreviousDecision {
  EgoPolicy policy;
  int target_lane = 0;  // the lane that policy was heading for
};

struct PlanningInput {
  double stamp = 0;  // s, of the states' last samples
  TrackedVehicle ego;
  std::vector<TrackedVehicle> vehicles;  // the others (not the ego)
  RoutePreference route;
  double desired_speed = 29.0;  // m/s, the ego's cruise speed
  std::optional<PreviousDecision> previous;
};

// A planning deadline on the steady clock (OMPL-style termination condition).
class Deadline {
 public:
  static Deadline Never();
  static Deadline In(double seconds);
  bool Expired() const;

 private:
  explicit Deadline(std::chrono::steady_clock::time_point t) : t_(t) {}
  std::chrono::steady_clock::time_point t_;
};

// The reward of one rollout, split into terms (reward.h documents each term and its unit).
struct RewardTerms {
  double efficiency = 0;
  double safety = 0;
  double comfort = 0;
  double navigation = 0;
  double consistency = 0;
  double total() const { return efficiency + safety + comfort + navigation + consistency; }
};

struct TrajectoryPoint {
  double t = 0;  // s after the planning time
  double x = 0, y = 0, heading = 0, speed = 0, accel = 0;
};

struct PolicyEvaluation {
  EgoPolicy policy;
  int target_lane = 0;
  int scenarios = 0;    // scenarios evaluated (fewer than sampled when the deadline hit)
  double expected = 0;  // likelihood-weighted mean reward over the evaluated scenarios
  double worst = 0;     // lowest scenario reward
  double cvar = 0;      // mean reward of the worst config.cvar_alpha probability mass
  double score = 0;     // the ranking value: (1 - risk_weight) * expected + risk_weight * cvar
  RewardTerms terms;    // likelihood-weighted mean of each term
  double collision_probability = 0;  // weight of the scenarios where the ego collides
  // ... where the ego causes the collision (forward_sim's AtFault: it runs into a vehicle ahead
  // or moves sideways into one); being run into while keeping the lane is not the ego's doing.
  double at_fault_collision_probability = 0;
  // Likelihood-weighted mean time to that collision, the horizon where there is none, s: among
  // unsafe candidates the later contact is the lesser evil (braking buys time to react).
  double at_fault_contact_s = 0;
  double min_ttc = std::numeric_limits<double>::infinity();  // over all scenarios, s
  // at_fault_collision_probability <= config.max_collision_probability. A collision the ego does
  // not cause still costs its reward (the collision weight), so a candidate that avoids it wins
  // where one exists, but it cannot make every candidate unsafe.
  bool safe = true;
  std::vector<TrajectoryPoint> trajectory;  // the ego under this policy, most likely scenario
};

struct Decision {
  EgoPolicy policy;
  int target_lane = 0;
  std::vector<TrajectoryPoint> trajectory;  // the chosen policy in the most likely scenario
  // Every candidate whose target lane exists, in AllEgoPolicies() order.
  std::vector<PolicyEvaluation> evaluations;
  std::vector<BehaviorLikelihood> predictions;  // of input.vehicles, same order
  // The caller asked for Fallback() (no plan: stale or missing input, ...): `policy` reads
  // LK-decelerate and the executor brakes in lane (MakeDecisionDriver).
  bool fallback = false;
  std::string fallback_reason;  // why, when fallback
  // No candidate was safe: every one may cause a collision in some evaluated scenario. The
  // least-bad candidate is taken (lowest at-fault collision probability, then the latest at-fault
  // contact, then the highest score;
  // braking in lane is one of the candidates, LK-decelerate), not a blind brake in lane, which on a
  // highway is often the worst answer (a vehicle closing from behind).
  bool no_safe_policy = false;
  int scenarios_sampled = 0;
  int rollouts = 0;
  bool deadline_hit = false;
  double planning_seconds = 0;    // wall time of RunOnce
  double prediction_seconds = 0;  // of which the predictor
  double input_stamp = 0;
};

// Bad planning input (NaN, duplicate ids, ego off the road, empty ego history): what() names the
// vehicle and the field.
class PlanningInputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The drivers that execute a decision (the same objects the rollouts simulate): a candidate
// policy with the speed variants of config.h, or the fallback (lane keeping while braking at
// config.fallback_decel). A decision is executed by MakeDecisionDriver (jerk-limited by
// config.max_jerk, called every 0.1 s); keep the driver while the
// decision stays the same, so a lane change in progress keeps its path.
std::unique_ptr<Driver> MakeEgoDriver(const PlannerConfig& config, const EgoPolicy& policy,
                                      double desired_speed, double current_speed);
std::unique_ptr<Driver> MakeFallbackDriver(const PlannerConfig& config, double desired_speed);
std::unique_ptr<Driver> MakeDecisionDriver(const PlannerConfig& config, const Decision& decision,
                                           double desired_speed, double current_speed);

class MpdmPlanner {
 public:
  // Preconditions: a valid config (Validate), non-null predictor (std::invalid_argument).
  MpdmPlanner(PlannerConfig config, std::unique_ptr<BehaviorPredictor> predictor);
  ~MpdmPlanner();
  MpdmPlanner(const MpdmPlanner&) = delete;
  MpdmPlanner& operator=(const MpdmPlanner&) = delete;

  // The road of the next cycles; must outlive the planner (or the next Init).
  void Init(const Road* road);

  // One planning cycle. Throws PlanningInputError on bad input (see above) and std::logic_error
  // before Init. Vehicles off the lanes are kept as obstacles (lane keep, most likely only).
  // Deterministic for a given input and config seed when the deadline does not cut.
  Decision RunOnce(const PlanningInput& input, Deadline deadline = Deadline::Never());

  // The fallback decision alone (brake in lane), flagged with `reason`: for callers that cannot
  // plan at all (stale inputs).
  Decision Fallback(const PlanningInput& input, const std::string& reason);

  const PlannerConfig& config() const { return config_; }
  const BehaviorPredictor& predictor() const { return *predictor_; }

 private:
  struct Impl;
  PlannerConfig config_;
  std::unique_ptr<BehaviorPredictor> predictor_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpdm
