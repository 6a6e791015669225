#include "mpdm/planner/config.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

// One list of the configurable fields serves reading, writing and unknown-key detection, so the
// three cannot disagree. `visit(name, double&)` / `visit(name, int&)`.
template <typename Params, typename Visit>
void VisitPolicyParams(Params& p, const std::string& prefix, Visit&& visit) {
  visit(prefix + "idm_time_gap", p.idm.T);
  visit(prefix + "idm_jam_distance", p.idm.s0);
  visit(prefix + "idm_max_accel", p.idm.a);
  visit(prefix + "idm_comfortable_decel", p.idm.b);
  visit(prefix + "idm_delta", p.idm.delta);
  visit(prefix + "speed_delta", p.speed_delta);
  visit(prefix + "safe_braking", p.safe_braking);
  visit(prefix + "abort_braking", p.abort_braking);
  visit(prefix + "min_lead_gap", p.min_lead_gap);
  visit(prefix + "min_lag_gap", p.min_lag_gap);
  visit(prefix + "acc_coolness", p.acc_coolness);
  visit(prefix + "gap_coolness", p.gap_coolness);
  visit(prefix + "lane_change_max_lateral_accel", p.path.max_lateral_accel);
  visit(prefix + "lane_change_min_duration", p.path.min_duration);
}

template <typename Config, typename Visit>
void VisitFields(Config& c, Visit&& visit) {
  visit("horizon", c.horizon);
  visit("dt", c.dt);
  visit("max_scenarios", c.max_scenarios);
  visit("sampled_neighbors", c.sampled_neighbors);
  visit("interaction_radius", c.interaction_radius);
  visit("simulation_ahead", c.simulation_ahead);
  visit("simulation_behind", c.simulation_behind);
  visit("min_likelihood", c.min_likelihood);
  visit("cvar_alpha", c.cvar_alpha);
  visit("risk_weight", c.risk_weight);
  visit("max_collision_probability", c.max_collision_probability);
  visit("fallback_decel", c.fallback_decel);
  visit("max_jerk", c.max_jerk);
  visit("jerk_free_braking", c.jerk_free_braking);
  visit("threads", c.threads);
  visit("neighbor_speed_margin", c.neighbor_speed_margin);
  VisitPolicyParams(c.ego, "ego.", visit);
  VisitPolicyParams(c.neighbors, "neighbors.", visit);
  RewardWeights& w = c.weights;
  visit("weights.progress", w.progress);
  visit("weights.speed_deviation", w.speed_deviation);
  visit("weights.lane_speed", w.lane_speed);
  visit("weights.lane_speed_lookahead", w.lane_speed_lookahead);
  visit("weights.collision", w.collision);
  visit("weights.ttc", w.ttc);
  visit("weights.ttc_threshold", w.ttc_threshold);
  visit("weights.headway", w.headway);
  visit("weights.min_headway", w.min_headway);
  visit("weights.others_braking", w.others_braking);
  visit("weights.hard_braking", w.hard_braking);
  visit("weights.accel", w.accel);
  visit("weights.jerk", w.jerk);
  visit("weights.lateral_accel", w.lateral_accel);
  visit("weights.route_lane", w.route_lane);
  visit("weights.exit_urgency", w.exit_urgency);
  visit("weights.exit_horizon", w.exit_horizon);
  visit("weights.lane_change", w.lane_change);
  visit("weights.switch_target", w.switch_target);
  visit("weights.switch_speed", w.switch_speed);
}

// "a.b" -> json["a"]["b"].
const nlohmann::json* Find(const nlohmann::json& j, const std::string& dotted) {
  const nlohmann::json* node = &j;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    const std::string key = dotted.substr(start, dot - start);
    if (!node->is_object() || !node->contains(key)) return nullptr;
    node = &(*node)[key];
    if (dot == std::string::npos) return node;
    start = dot + 1;
  }
}

void CheckKnownKeys(const nlohmann::json& j, const std::string& prefix,
                    const std::function<bool(const std::string&)>& known) {
  for (const auto& [key, value] : j.items()) {
    const std::string name = prefix + key;
    if (value.is_object()) {
      CheckKnownKeys(value, name + ".", known);
    } else if (key != "comment" && !known(name)) {
      throw InputError("planner config: unknown key '" + name + "'");
    }
  }
}

}  // namespace

PolicyParams DefaultEgoPolicies() {
  PolicyParams p;
  p.acc_coolness = 0.99;
  return p;
}

PolicyParams AssertiveNeighbors() {
  PolicyParams p = DefaultEgoPolicies();
  p.safe_braking = 7.0;
  p.abort_braking = 8.0;
  return p;
}

void Validate(const PlannerConfig& c) {
  CheckPositive(c.horizon, "PlannerConfig::horizon");
  CheckPositive(c.dt, "PlannerConfig::dt");
  const double steps = c.horizon / c.dt;
  CheckArgument(std::abs(steps - std::round(steps)) < 1e-9, "PlannerConfig::horizon",
                "must be a multiple of dt");
  CheckArgument(c.max_scenarios >= 1, "PlannerConfig::max_scenarios", "must be at least 1");
  CheckArgument(c.sampled_neighbors >= 0, "PlannerConfig::sampled_neighbors",
                "must be non-negative");
  CheckNonNegative(c.interaction_radius, "PlannerConfig::interaction_radius");
  CheckPositive(c.simulation_ahead, "PlannerConfig::simulation_ahead");
  CheckPositive(c.simulation_behind, "PlannerConfig::simulation_behind");
  CheckArgument(c.min_likelihood >= 0 && c.min_likelihood < 1, "PlannerConfig::min_likelihood",
                "must be in [0, 1)");
  CheckArgument(c.cvar_alpha > 0 && c.cvar_alpha <= 1, "PlannerConfig::cvar_alpha",
                "must be in (0, 1]");
  CheckArgument(c.risk_weight >= 0 && c.risk_weight <= 1, "PlannerConfig::risk_weight",
                "must be in [0, 1]");
  CheckArgument(c.max_collision_probability >= 0 && c.max_collision_probability < 1,
                "PlannerConfig::max_collision_probability", "must be in [0, 1)");
  CheckArgument(c.threads >= 1 && c.threads <= 64, "PlannerConfig::threads", "must be in [1, 64]");
  CheckNonNegative(c.neighbor_speed_margin, "PlannerConfig::neighbor_speed_margin");
  CheckPositive(c.fallback_decel, "PlannerConfig::fallback_decel");
  CheckNonNegative(c.max_jerk, "PlannerConfig::max_jerk");
  CheckNonNegative(c.jerk_free_braking, "PlannerConfig::jerk_free_braking");
  Validate(c.ego);
  Validate(c.neighbors);
  PlannerConfig copy = c;
  VisitFields(copy, [](const std::string& name, auto& value) {
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, double>) {
      CheckNonNegative(value, "PlannerConfig::" + name);
    }
  });
  CheckPositive(c.weights.ttc_threshold, "PlannerConfig::weights.ttc_threshold");
  CheckPositive(c.weights.min_headway, "PlannerConfig::weights.min_headway");
  CheckPositive(c.weights.hard_braking, "PlannerConfig::weights.hard_braking");
  CheckPositive(c.weights.exit_horizon, "PlannerConfig::weights.exit_horizon");
}

PlannerConfig PlannerConfigFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw InputError("planner config: expected a JSON object");
  PlannerConfig c;
  if (const nlohmann::json* seed = Find(j, "seed")) {
    if (!seed->is_number_unsigned()) throw InputError("planner config: 'seed' must be unsigned");
    c.seed = seed->get<std::uint64_t>();
  }
  VisitFields(c, [&](const std::string& name, auto& value) {
    const nlohmann::json* v = Find(j, name);
    if (v == nullptr) return;
    if (!v->is_number()) throw InputError("planner config: '" + name + "' must be a number");
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, int>) {
      if (!v->is_number_integer()) {
        throw InputError("planner config: '" + name + "' must be an integer");
      }
    }
    value = v->get<T>();
  });
  CheckKnownKeys(j, "", [&](const std::string& name) {
    if (name == "seed") return true;
    bool found = false;
    VisitFields(c, [&](const std::string& field, auto&) { found = found || field == name; });
    return found;
  });
  try {
    Validate(c);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("planner config: ") + e.what());
  }
  return c;
}

nlohmann::json ToJson(const PlannerConfig& config) {
  nlohmann::json j = nlohmann::json::object();
  j["seed"] = config.seed;
  PlannerConfig copy = config;
  VisitFields(copy, [&](const std::string& name, auto& value) {
    nlohmann::json* node = &j;
    std::size_t start = 0;
    for (std::size_t dot = name.find('.'); dot != std::string::npos;
         start = dot + 1, dot = name.find('.', start)) {
      node = &(*node)[name.substr(start, dot - start)];
    }
    (*node)[name.substr(start)] = value;
  });
  return j;
}

PlannerConfig LoadPlannerConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path, 0, "cannot open the planner config");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  try {
    return PlannerConfigFromJson(j);
  } catch (const InputError& e) {
    throw FileError(path, 0, e.what());
  }
}

}  // namespace mpdm
