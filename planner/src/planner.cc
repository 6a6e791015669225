#include "mpdm/planner/planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <set>
#include <sstream>
#include <tuple>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/common/worker_pool.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/planner/reward.h"
#include "mpdm/planner/scenario_sampler.h"
#include "mpdm/prediction/batch.h"

namespace mpdm {
namespace {

constexpr std::size_t kEgo = 0;                     // the ego's index in every rollout world
constexpr double kExecutionPeriod = kFrameSeconds;  // MakeDecisionDriver is called every cycle

std::string VehicleName(std::int64_t id) { return "vehicle " + std::to_string(id); }

void CheckTracked(const TrackedVehicle& v, const std::string& who) {
  if (v.history.empty()) throw PlanningInputError(who + ": empty history");
  for (std::size_t k = 0; k < v.history.size(); ++k) {
    if (const std::optional<std::string> problem = StateProblem(v.history[k], v.shape)) {
      throw PlanningInputError(who + ": history state " + std::to_string(k) + ": " + *problem);
    }
  }
}

// The prediction's view of a tracked vehicle: road-frame states of the last 2 s.
VehicleHistory ObserveHistory(const Road& road, const TrackedVehicle& v) {
  VehicleHistory h;
  h.id = v.id;
  h.length = v.shape.length;
  const std::size_t n = std::min(v.history.size(), static_cast<std::size_t>(kHistoryFrames));
  std::optional<double> hint;
  for (std::size_t k = v.history.size() - n; k < v.history.size(); ++k) {
    const VehicleState& s = v.history[k];
    h.states.push_back(road.FrameOf({s.x, s.y}, s.heading, s.speed, hint));
    hint = h.states.back().s;
  }
  return h;
}

// Vehicles off the lanes (a shoulder, a gore) are obstacles that hold their speed and path.
class HoldCourse : public Driver {
 public:
  Control Act(const World& world, std::size_t self, double) override {
    return {0.0, world.vehicle(self).state.curvature};
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<HoldCourse>(*this); }
  std::string name() const override { return "hold-course"; }
};

// The fallback: keep the lane (pure pursuit, IDM for what is ahead) and brake at least at
// `decel` until standstill.
class BrakeInLane : public Driver {
 public:
  BrakeInLane(const PolicyParams& params, double decel)
      : keep_(params, SpeedVariant::kKeep), decel_(decel) {}
  Control Act(const World& world, std::size_t self, double t) override {
    Control c = keep_.Act(world, self, t);
    if (world.vehicle(self).state.speed > 0.0) c.accel = std::min(c.accel, -decel_);
    return c;
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<BrakeInLane>(*this); }
  std::string name() const override { return "brake-in-lane"; }

 private:
  LaneKeepPolicy keep_;
  double decel_;
};

// The executed command of a decision, with its change in acceleration bounded (the rollouts'
// policies jump between IDM answers, and so did the ego whenever the decision switched speed
// variant). Braking harder than `free_braking` is never held back: safety before comfort.
class JerkLimited : public Driver {
 public:
  JerkLimited(std::unique_ptr<Driver> inner, double max_jerk, double free_braking)
      : inner_(std::move(inner)), max_jerk_(max_jerk), free_braking_(free_braking) {}
  JerkLimited(const JerkLimited& o)
      : inner_(o.inner_->Clone()), max_jerk_(o.max_jerk_), free_braking_(o.free_braking_) {}
  Control Act(const World& world, std::size_t self, double t) override {
    Control c = inner_->Act(world, self, t);
    if (c.accel >= -free_braking_) {
      const double now = world.vehicle(self).state.accel;
      const double step = max_jerk_ * kExecutionPeriod;
      c.accel = std::clamp(c.accel, now - step, now + step);
    }
    return c;
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<JerkLimited>(*this); }
  std::string name() const override { return inner_->name(); }

 private:
  std::unique_ptr<Driver> inner_;
  double max_jerk_, free_braking_;
};

LateralIntent IntentOf(int behavior) {
  return behavior == 1 ? LateralIntent::kLeft
                       : (behavior == 2 ? LateralIntent::kRight : LateralIntent::kKeep);
}

std::optional<int> TargetLane(const Road& road, int lane, double s, LateralIntent intent) {
  if (intent == LateralIntent::kKeep) return lane;
  return intent == LateralIntent::kLeft ? road.LeftOf(lane, s) : road.RightOf(lane, s);
}

struct Candidate {
  EgoPolicy policy;
  int target_lane = 0;
  std::unique_ptr<Driver> driver;
};

struct RolloutResult {
  RewardTerms terms;
  bool collided = false;
  bool collided_at_fault = false;
  double at_fault_contact_s = 0;  // the horizon when none
  double min_ttc = std::numeric_limits<double>::infinity();
  std::vector<TrajectoryPoint> trajectory;  // scenario 0 only
};

// Mean of the lowest `alpha` of probability mass, the last scenario counted fractionally.
double ConditionalValueAtRisk(std::vector<std::pair<double, double>> reward_weight, double alpha) {
  std::sort(reward_weight.begin(), reward_weight.end());
  double mass = 0, sum = 0;
  for (const auto& [reward, weight] : reward_weight) {
    const double take = std::min(weight, alpha - mass);
    if (take <= 0) break;
    sum += take * reward;
    mass += take;
  }
  return mass > 0 ? sum / mass : 0.0;
}

}  // namespace

std::string ToString(const EgoPolicy& p) {
  const char* lateral = p.lateral == LateralIntent::kKeep
                            ? "LK"
                            : (p.lateral == LateralIntent::kLeft ? "LCL" : "LCR");
  return std::string(lateral) + "-" + ToString(p.speed);
}

std::optional<EgoPolicy> ParseEgoPolicy(const std::string& text) {
  for (const EgoPolicy& p : AllEgoPolicies()) {
    if (ToString(p) == text) return p;
  }
  return std::nullopt;
}

const std::vector<EgoPolicy>& AllEgoPolicies() {
  static const std::vector<EgoPolicy> all = [] {
    std::vector<EgoPolicy> v;
    for (const LateralIntent l :
         {LateralIntent::kKeep, LateralIntent::kLeft, LateralIntent::kRight}) {
      for (const SpeedVariant s :
           {SpeedVariant::kKeep, SpeedVariant::kAccelerate, SpeedVariant::kDecelerate}) {
        v.push_back({l, s});
      }
    }
    return v;
  }();
  return all;
}

std::unique_ptr<Driver> MakeEgoDriver(const PlannerConfig& config, const EgoPolicy& policy,
                                      double desired_speed, double current_speed) {
  PolicyParams params = config.ego;
  switch (policy.speed) {
    case SpeedVariant::kKeep:
      params.idm.v0 = desired_speed;
      break;
    case SpeedVariant::kAccelerate:
      params.idm.v0 = std::max(desired_speed, current_speed);
      break;
    case SpeedVariant::kDecelerate:
      // MakePolicy takes speed_delta off; keep v0 positive for IDM.
      params.idm.v0 = std::max(std::min(desired_speed, current_speed), params.speed_delta + 1.0);
      break;
  }
  return MakePolicy(policy.lateral, policy.speed, params);
}

std::unique_ptr<Driver> MakeFallbackDriver(const PlannerConfig& config, double desired_speed) {
  PolicyParams params = config.ego;
  params.idm.v0 = desired_speed;
  return std::make_unique<BrakeInLane>(params, config.fallback_decel);
}

std::unique_ptr<Driver> MakeDecisionDriver(const PlannerConfig& config, const Decision& decision,
                                           double desired_speed, double current_speed) {
  std::unique_ptr<Driver> driver =
      decision.fallback ? MakeFallbackDriver(config, desired_speed)
                        : MakeEgoDriver(config, decision.policy, desired_speed, current_speed);
  if (config.max_jerk <= 0.0) return driver;
  return std::make_unique<JerkLimited>(std::move(driver), config.max_jerk,
                                       config.jerk_free_braking);
}

Deadline Deadline::Never() { return Deadline(std::chrono::steady_clock::time_point::max()); }
Deadline Deadline::In(double seconds) {
  CheckArgument(std::isfinite(seconds), "Deadline::In", "seconds must be finite");
  return Deadline(std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(seconds)));
}
bool Deadline::Expired() const { return std::chrono::steady_clock::now() >= t_; }

struct MpdmPlanner::Impl {
  explicit Impl(int threads) : pool(threads) {}
  const Road* road = nullptr;
  WorkerPool pool;
};

MpdmPlanner::MpdmPlanner(PlannerConfig config, std::unique_ptr<BehaviorPredictor> predictor)
    : config_(std::move(config)), predictor_(std::move(predictor)) {
  Validate(config_);
  CheckArgument(predictor_ != nullptr, "MpdmPlanner", "predictor must not be null");
  impl_ = std::make_unique<Impl>(config_.threads);
}

MpdmPlanner::~MpdmPlanner() = default;

void MpdmPlanner::Init(const Road* road) {
  CheckArgument(road != nullptr, "MpdmPlanner::Init", "road must not be null");
  impl_->road = road;
}

namespace {

// Everything a cycle's rollouts share, built once per RunOnce.
struct CycleSetup {
  World base;
  // Per simulated neighbour (world index k + 1): drivers for LK, LCL, LCR (null: that lane does
  // not exist, LK stands in).
  std::vector<std::array<std::unique_ptr<Driver>, 3>> prototypes;
  std::vector<Scenario> scenarios;
  std::vector<Candidate> candidates;
};

// `histories`: the road frames of input.vehicles, then of the ego (ObserveHistory).
std::vector<World::Vehicle> SimulatedVehicles(const PlanningInput& input,
                                              const std::vector<VehicleHistory>& histories,
                                              const PlannerConfig& config,
                                              std::vector<std::size_t>& input_index) {
  std::vector<World::Vehicle> vehicles;
  World::Vehicle ego;
  ego.id = input.ego.id;
  ego.shape = input.ego.shape;
  ego.state = input.ego.now();
  vehicles.push_back(ego);
  const double ego_s = histories.back().last().s;
  for (std::size_t i = 0; i < input.vehicles.size(); ++i) {
    const TrackedVehicle& t = input.vehicles[i];
    const double s = histories[i].last().s;
    if (s > ego_s + config.simulation_ahead || s < ego_s - config.simulation_behind) continue;
    World::Vehicle v;
    v.id = t.id;
    v.shape = t.shape;
    v.state = t.now();
    vehicles.push_back(v);
    input_index.push_back(i);
  }
  return vehicles;
}

}  // namespace

Decision MpdmPlanner::RunOnce(const PlanningInput& input, Deadline deadline) {
  const auto t0 = std::chrono::steady_clock::now();
  if (impl_->road == nullptr) throw std::logic_error("MpdmPlanner::RunOnce before Init");
  const Road& road = *impl_->road;

  // Input checks: everything named, nothing silently dropped.
  CheckTracked(input.ego, "ego (" + VehicleName(input.ego.id) + ")");
  if (!(std::isfinite(input.desired_speed) && input.desired_speed > 0)) {
    throw PlanningInputError("desired_speed must be positive and finite, got " +
                             FormatNumber(input.desired_speed));
  }
  std::set<std::int64_t> ids{input.ego.id};
  for (const TrackedVehicle& v : input.vehicles) {
    CheckTracked(v, VehicleName(v.id));
    if (!ids.insert(v.id).second) {
      throw PlanningInputError(VehicleName(v.id) + ": the id is used more than once (" +
                               (v.id == input.ego.id ? "also the ego's" : "two vehicles") + ")");
    }
  }
  // Every state's road frame, computed once per cycle: prediction, the range of the rollouts
  // and the ego's lane all read them.
  std::vector<VehicleHistory> histories;
  histories.reserve(input.vehicles.size() + 1);
  for (const TrackedVehicle& v : input.vehicles) histories.push_back(ObserveHistory(road, v));
  histories.push_back(ObserveHistory(road, input.ego));
  const VehicleState& ego_now = input.ego.now();
  if (histories.back().last().lane_id == 0) {
    throw PlanningInputError("ego (" + VehicleName(input.ego.id) + "): off the road at x = " +
                             FormatNumber(ego_now.x) + ", y = " + FormatNumber(ego_now.y));
  }

  Decision decision;
  decision.input_stamp = input.stamp;

  // 1. Behaviour likelihoods of everyone (the ego is part of its neighbours' scene).
  const auto tp = std::chrono::steady_clock::now();
  std::vector<BehaviorLikelihood> predicted = predictor_->Predict(road, histories);
  decision.prediction_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - tp).count();
  predicted.pop_back();
  decision.predictions = predicted;

  // 2. The rollout world: the ego first, then the vehicles near enough to matter.
  std::vector<std::size_t> input_index;
  CycleSetup setup{
      World(&road, SimulatedVehicles(input, histories, config_, input_index)), {}, {}, {}};
  const World& base = setup.base;
  const double ego_s = base.vehicle(kEgo).pose.s;
  const int ego_lane = base.vehicle(kEgo).pose.lane_id;

  std::vector<std::array<double, 3>> likelihoods;
  std::vector<char> sampled;
  std::vector<std::pair<double, std::size_t>> by_distance;
  for (std::size_t k = 0; k < input_index.size(); ++k) {
    const World::Vehicle& v = base.vehicle(k + 1);
    const BehaviorLikelihood& b = predicted[input_index[k]];
    likelihoods.push_back(b.p);
    sampled.push_back(0);
    const double ds = std::abs(v.pose.s - ego_s);
    if (ds <= config_.interaction_radius && v.pose.lane_id != 0) by_distance.emplace_back(ds, k);

    PolicyParams params = config_.neighbors;
    params.idm.v0 = std::max(v.pose.v_long, 0.0) + config_.neighbor_speed_margin + 0.1;
    std::array<std::unique_ptr<Driver>, 3> drivers;
    if (v.pose.lane_id == 0) {
      drivers[0] = std::make_unique<HoldCourse>();
    } else {
      for (int behavior = 0; behavior < kBehaviors; ++behavior) {
        const LateralIntent intent = IntentOf(behavior);
        if (TargetLane(road, v.pose.lane_id, v.pose.s, intent)) {
          drivers[static_cast<std::size_t>(behavior)] =
              MakePolicy(intent, SpeedVariant::kKeep, params);
        }
      }
    }
    setup.prototypes.push_back(std::move(drivers));
  }
  std::sort(by_distance.begin(), by_distance.end());
  for (std::size_t r = 0;
       r < by_distance.size() && r < static_cast<std::size_t>(config_.sampled_neighbors); ++r) {
    sampled[by_distance[r].second] = 1;
  }
  ScenarioSamplerOptions sampler;
  sampler.max_scenarios = config_.max_scenarios;
  sampler.min_likelihood = config_.min_likelihood;
  sampler.draws = 4 * config_.max_scenarios;
  // Seeded by the input stamp too: the same input plans the same, consecutive cycles differ.
  sampler.seed = config_.seed ^ (static_cast<std::uint64_t>(std::llround(input.stamp * 1000.0)) *
                                 0x9E3779B97F4A7C15ull);
  setup.scenarios = SampleScenarios(likelihoods, sampled, sampler);
  decision.scenarios_sampled = static_cast<int>(setup.scenarios.size());

  // 3. Candidates: every policy whose target lane exists. An off-ramp is a target only when the
  // route asks for it: a change into it is a change of route, not of lane. An on-ramp never is:
  // it ends, and an ego that moved into it from the mainline drives off the road where it does
  // (I-80's on-ramp: 46 refused cycles in 60 generated episodes before this rule).
  for (const EgoPolicy& p : AllEgoPolicies()) {
    const std::optional<int> target = TargetLane(road, ego_lane, ego_s, p.lateral);
    if (!target) continue;
    const LaneKind kind = road.lane(*target).kind;
    if (*target != ego_lane && kind == LaneKind::kOffRamp && *target != input.route.target_lane) {
      continue;
    }
    if (*target != ego_lane && kind == LaneKind::kOnRamp) continue;
    setup.candidates.push_back(
        {p, *target, MakeEgoDriver(config_, p, input.desired_speed, ego_now.speed)});
  }

  // 4. Rollouts, scenario-major so that a deadline leaves every policy the same scenarios; the
  // most likely scenario always runs for every candidate, so a decision always exists.
  const std::size_t nc = setup.candidates.size();
  const std::size_t ns = setup.scenarios.size();
  const int steps = static_cast<int>(std::lround(config_.horizon / config_.dt));
  std::vector<RolloutResult> results(nc * ns);
  // One closed-loop rollout of `ego_driver` in scenario k.
  const auto simulate = [&](const Driver& ego_driver, std::size_t k, RolloutResult& out) {
    const Scenario& scenario = setup.scenarios[k];
    std::vector<std::unique_ptr<Driver>> drivers;
    drivers.reserve(base.size());
    drivers.push_back(ego_driver.Clone());
    for (std::size_t j = 0; j < setup.prototypes.size(); ++j) {
      const auto& options = setup.prototypes[j];
      const Driver* d = options[static_cast<std::size_t>(scenario.behavior[j])].get();
      drivers.push_back((d != nullptr ? d : options[0].get())->Clone());
    }
    Simulator sim(base, std::move(drivers), SimulationOptions{config_.dt});
    RolloutScorer scorer(config_.weights, input.route, input.desired_speed, config_.horizon, base,
                         kEgo);
    for (int step = 0; step < steps; ++step) {
      sim.Step();
      scorer.Observe(sim.world(), config_.dt);
      if (k == 0) {
        const VehicleState& s = sim.world().vehicle(kEgo).state;
        out.trajectory.push_back({sim.time(), s.x, s.y, s.heading, s.speed, s.accel});
      }
      if (scorer.collided() && k != 0) break;  // the penalty decides; the rest is moot
    }
    out.terms = scorer.Finish(sim.world());
    out.collided = scorer.collided();
    out.collided_at_fault = scorer.collided_at_fault();
    out.at_fault_contact_s = std::min(scorer.at_fault_contact_s(), config_.horizon);
    out.min_ttc = scorer.min_ttc();
  };
  const auto rollout = [&](std::size_t task) {
    const Candidate& candidate = setup.candidates[task % nc];
    RolloutResult& out = results[task];
    simulate(*candidate.driver, task / nc, out);
    out.terms.consistency =
        ConsistencyReward(config_.weights, candidate.policy, candidate.target_lane, input.previous);
  };
  const auto claim = [&](std::size_t task) { return task < nc || !deadline.Expired(); };
  const std::size_t claimed = impl_->pool.Run(nc * ns, claim, rollout);
  const std::size_t evaluated = std::max<std::size_t>(1, claimed / std::max<std::size_t>(nc, 1));
  decision.deadline_hit = evaluated < ns;
  decision.rollouts = static_cast<int>(evaluated * nc);

  // 5. Aggregate per candidate over the evaluated scenarios.
  double weight_sum = 0;
  for (std::size_t k = 0; k < evaluated; ++k) weight_sum += setup.scenarios[k].weight;
  int best = -1;
  for (std::size_t c = 0; c < nc; ++c) {
    PolicyEvaluation e;
    e.policy = setup.candidates[c].policy;
    e.target_lane = setup.candidates[c].target_lane;
    e.scenarios = static_cast<int>(evaluated);
    e.worst = std::numeric_limits<double>::infinity();
    std::vector<std::pair<double, double>> reward_weight;
    for (std::size_t k = 0; k < evaluated; ++k) {
      const RolloutResult& r = results[k * nc + c];
      const double w = setup.scenarios[k].weight / weight_sum;
      const double total = r.terms.total();
      e.expected += w * total;
      e.worst = std::min(e.worst, total);
      e.terms.efficiency += w * r.terms.efficiency;
      e.terms.safety += w * r.terms.safety;
      e.terms.comfort += w * r.terms.comfort;
      e.terms.navigation += w * r.terms.navigation;
      e.terms.consistency += w * r.terms.consistency;
      if (r.collided) e.collision_probability += w;
      if (r.collided_at_fault) e.at_fault_collision_probability += w;
      e.at_fault_contact_s += w * r.at_fault_contact_s;
      e.min_ttc = std::min(e.min_ttc, r.min_ttc);
      reward_weight.emplace_back(total, w);
    }
    e.cvar = ConditionalValueAtRisk(std::move(reward_weight), config_.cvar_alpha);
    e.score = (1.0 - config_.risk_weight) * e.expected + config_.risk_weight * e.cvar;
    e.safe = e.at_fault_collision_probability <= config_.max_collision_probability;
    e.trajectory = results[c].trajectory;
    if (e.safe &&
        (best < 0 || e.score > decision.evaluations[static_cast<std::size_t>(best)].score)) {
      best = static_cast<int>(c);
    }
    decision.evaluations.push_back(std::move(e));
  }

  if (best < 0) {
    // No candidate is free of a collision the ego causes in every evaluated scenario: the
    // least-bad one, by the same evaluations.
    const auto rank = [](const PolicyEvaluation& x) {
      return std::make_tuple(-x.at_fault_collision_probability, x.at_fault_contact_s, x.score);
    };
    for (std::size_t c = 0; c < nc; ++c) {
      if (best < 0 || rank(decision.evaluations[c]) >
                          rank(decision.evaluations[static_cast<std::size_t>(best)])) {
        best = static_cast<int>(c);
      }
    }
    decision.no_safe_policy = true;
  }
  if (best < 0) {
    // No candidate at all (no lane to keep): brake where it stands, flagged.
    RolloutResult brake;
    simulate(*MakeFallbackDriver(config_, input.desired_speed), 0, brake);
    decision.trajectory = std::move(brake.trajectory);
    decision.policy = {LateralIntent::kKeep, SpeedVariant::kDecelerate};
    decision.target_lane = ego_lane;
    decision.fallback = true;
    decision.fallback_reason = "no candidate policy: the ego's lane has no neighbour to keep";
  } else {
    const PolicyEvaluation& chosen = decision.evaluations[static_cast<std::size_t>(best)];
    decision.policy = chosen.policy;
    decision.target_lane = chosen.target_lane;
    decision.trajectory = chosen.trajectory;
  }
  decision.planning_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return decision;
}

Decision MpdmPlanner::Fallback(const PlanningInput& input, const std::string& reason) {
  const auto t0 = std::chrono::steady_clock::now();
  if (impl_->road == nullptr) throw std::logic_error("MpdmPlanner::Fallback before Init");
  const Road& road = *impl_->road;
  CheckTracked(input.ego, "ego (" + VehicleName(input.ego.id) + ")");
  Decision decision;
  decision.input_stamp = input.stamp;
  decision.policy = {LateralIntent::kKeep, SpeedVariant::kDecelerate};
  decision.fallback = true;
  decision.fallback_reason = reason;
  // The ego alone: whatever the others do is unknown, the trajectory is the braking profile.
  World::Vehicle ego;
  ego.id = input.ego.id;
  ego.shape = input.ego.shape;
  ego.state = input.ego.now();
  World world(&road, {ego});
  decision.target_lane = world.vehicle(kEgo).pose.lane_id;
  const double v0 = std::isfinite(input.desired_speed) && input.desired_speed > 0
                        ? input.desired_speed
                        : std::max(ego.state.speed, 1.0);
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(MakeFallbackDriver(config_, v0));
  if (world.vehicle(kEgo).pose.lane_id != 0) {
    Simulator sim(std::move(world), std::move(drivers), SimulationOptions{config_.dt});
    const int steps = static_cast<int>(std::lround(config_.horizon / config_.dt));
    for (int step = 0; step < steps; ++step) {
      sim.Step();
      const VehicleState& s = sim.world().vehicle(kEgo).state;
      decision.trajectory.push_back({sim.time(), s.x, s.y, s.heading, s.speed, s.accel});
    }
  }
  decision.planning_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return decision;
}

}  // namespace mpdm
