#pragma once
// Configuration of the MPDM planner, as data: every field has a default here and can be set from
// a JSON file (planner/data/planner.json documents the shipped values). Units in the comments.

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "mpdm/policies/lane_policies.h"

namespace mpdm {

// Weights of the reward terms (reward.h). Each weight multiplies a term in the unit given, so the
// total reward is dimensionless "points"; higher is better, every term is a cost <= 0 except
// progress.
struct RewardWeights {
  // Efficiency.
  double progress = 1.0;         // per (m travelled / (desired speed * horizon)), i.e. 1 at v0
  double speed_deviation = 1.0;  // per mean |v - v_des| / v_des
  // The speed the final lane allows: a rollout that ends behind a slow leader will keep losing
  // time after the horizon. Per max(0, v_des - v_leader) / v_des, for a leader of the ego's final
  // lane closer than lane_speed_lookahead.
  double lane_speed = 1.0;
  double lane_speed_lookahead = 100.0;  // m
  // Safety.
  double collision = 100.0;     // per rollout in which the ego collides
  double ttc = 2.0;             // per mean over steps of max(0, 1 - TTC / ttc_threshold)
  double ttc_threshold = 3.0;   // s
  double headway = 1.0;         // per mean over steps of max(0, 1 - headway / min_headway)
  double min_headway = 1.0;     // s, time gap to the leader
  double others_braking = 0.5;  // per mean over steps of sum of (others' decel beyond
                                // hard_braking) / hard_braking, of the ego's followers
  double hard_braking = 3.0;    // m/s^2
  // Comfort.
  double accel = 0.02;          // per mean a^2, (m/s^2)^2
  double jerk = 0.01;           // per mean jerk^2, (m/s^3)^2
  double lateral_accel = 0.02;  // per mean lateral a^2, (m/s^2)^2
  // Navigation.
  double route_lane = 0.3;      // per lane between the end lane and the route's target lane
  double exit_urgency = 2.0;    // extra per lane when the exit is closer than exit_horizon
  double exit_horizon = 400.0;  // m
  double lane_change = 0.15;    // per lane change started
  // Consistency.
  double switch_target = 0.2;  // when the target lane differs from the previous decision's
  double switch_speed = 0.05;  // when only the speed variant differs
};

// The ego's default policy parameters: PolicyParams following leaders with the ACC model
// (acc_coolness 0.99). Measured on highD's cut-in episodes (docs/planning.md): plain IDM, the
// previous default (planner/data/planner-idm.json), brakes hard 2.7 times as often.
PolicyParams DefaultEgoPolicies();
// The neighbours': DefaultEgoPolicies with safe_braking 7 and abort 8 m/s^2.
PolicyParams AssertiveNeighbors();

struct PlannerConfig {
  double horizon = 4.0;       // s
  double dt = 0.2;            // s, rollout step
  int max_scenarios = 16;     // joint neighbour scenarios per cycle (the most likely included)
  int sampled_neighbors = 8;  // the nearest ones whose behaviour is sampled; others most likely
  double interaction_radius = 60.0;  // m along the road: sampled neighbours must be this close
  double simulation_ahead = 150.0;   // m: vehicles farther ahead of the ego are not simulated
  double simulation_behind = 80.0;   // m: ... or farther behind
  double min_likelihood = 0.02;      // behaviours below this are never sampled
  double cvar_alpha = 0.2;           // the worst 20 % of scenario probability mass
  double risk_weight = 0.5;          // score = (1 - w) * expected + w * CVaR
  // A policy is unsafe when its collision probability exceeds this; when all are, fallback.
  double max_collision_probability = 0.0;
  double fallback_decel = 4.0;  // m/s^2, the braking of the fallback (at least; IDM may add)
  // The executed decision (MakeDecisionDriver) changes its acceleration by at most max_jerk
  // (m/s^3; nuPlan's comfort bound is 4.13; 0: unlimited) per control period of 0.1 s, except
  // towards braking harder than jerk_free_braking (m/s^2), which is never delayed. Off by
  // default: 4 m/s^3 (planner/data/planner-smooth.json) cuts the RMS jerk on generated traffic
  // from 2.20 to 0.86 m/s^3 but on highD's cut-ins costs 1.5 % of speed and makes reactive
  // followers brake hard more often (docs/planning.md).
  double max_jerk = 0.0;
  double jerk_free_braking = 3.0;
  int threads = 2;         // rollout workers (1: the calling thread only)
  std::uint64_t seed = 1;  // scenario sampling
  // The ego's closed-loop policies. Speed variants are relative to the present: keep drives at
  // the desired speed, accelerate at max(desired, current) + speed_delta, decelerate at
  // min(desired, current) - speed_delta.
  PolicyParams ego = DefaultEgoPolicies();
  // The neighbours' (idm.v0 = their speed + neighbor_speed_margin). A neighbour sampled to change
  // lanes is assumed to do it assertively (it accepts gaps that make its new follower brake up
  // to safe_braking), so a predicted cut-in is simulated as one.
  PolicyParams neighbors = AssertiveNeighbors();
  double neighbor_speed_margin = 1.0;  // m/s over a neighbour's current speed as its v0
  RewardWeights weights;
};

// Throws std::invalid_argument naming the first bad field (non-positive horizon or dt, horizon
// not a multiple of dt, counts < 1, alpha outside (0, 1], weight outside [0, 1], ...).
void Validate(const PlannerConfig& config);

// JSON <-> config. Unknown keys are an error (a typo must not silently keep a default); missing
// keys keep the default. Throws mpdm::InputError naming the key.
PlannerConfig PlannerConfigFromJson(const nlohmann::json& json);
nlohmann::json ToJson(const PlannerConfig& config);
// Reads a JSON file (FileError naming the file on a parse error).
PlannerConfig LoadPlannerConfig(const std::string& path);

}  // namespace mpdm
