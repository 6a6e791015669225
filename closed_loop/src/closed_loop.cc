#include "mpdm/closed_loop/closed_loop.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/common/statistics.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/traffic/human_driver.h"

namespace mpdm {
namespace {

constexpr double kDt = kFrameSeconds;

}  // namespace

std::unique_ptr<Driver> MakeRuleEgo(double desired_speed) {
  HumanDriverParams p;
  p.policy.idm.v0 = desired_speed;
  p.wander_amplitude_m = 0.0;
  return std::make_unique<HumanDriver>(p, HumanRoute{});
}

void Validate(const ClosedLoopOptions& o) {
  CheckArgument(o.ego == "mpdm" || o.ego == "rule", "ClosedLoopOptions::ego",
                "must be mpdm or rule, got '" + o.ego + "'");
  CheckPositive(o.episode_seconds, "ClosedLoopOptions::episode_seconds");
  CheckNonNegative(o.warmup_seconds, "ClosedLoopOptions::warmup_seconds");
  CheckNonNegative(o.road_extension, "ClosedLoopOptions::road_extension");
  CheckNonNegative(o.ego_start_s, "ClosedLoopOptions::ego_start_s");
  CheckNonNegative(o.desired_speed, "ClosedLoopOptions::desired_speed");
  CheckPositive(o.planning_deadline, "ClosedLoopOptions::planning_deadline");
  CheckPositive(o.sensing_range, "ClosedLoopOptions::sensing_range");
  CheckPositive(o.hard_brake, "ClosedLoopOptions::hard_brake");
  Validate(o.planner);
  MakeScenario(o.scenario);  // InputError naming the known scenarios
}

// ---------------------------------------------------------------------------------------------

struct PlannerEgoDriver::State {
  State(std::unique_ptr<MpdmPlanner> planner, const Road* road, EgoLoopOptions options)
      : executor(planner->config(), options.desired_speed),
        loop(std::move(planner), road, std::move(options)) {}
  DecisionExecutor executor;
  EgoLoop loop;
  std::shared_ptr<PlanningStats> stats = std::make_shared<PlanningStats>();
  double last_t = -std::numeric_limits<double>::infinity();
};

PlannerEgoDriver::PlannerEgoDriver(std::unique_ptr<MpdmPlanner> planner, const Road* road,
                                   double desired_speed, RoutePreference route, double deadline_s,
                                   double sensing_range) {
  CheckArgument(planner != nullptr && road != nullptr, "PlannerEgoDriver",
                "planner and road must not be null");
  EgoLoopOptions options;
  options.desired_speed = desired_speed;
  options.route = route;
  options.planning_deadline_s = deadline_s;
  options.tracker.sensing_range = sensing_range;
  state_ = std::make_unique<State>(std::move(planner), road, std::move(options));
}

PlannerEgoDriver::~PlannerEgoDriver() = default;

std::unique_ptr<Driver> PlannerEgoDriver::Clone() const {
  throw std::logic_error("PlannerEgoDriver owns its planner and is not cloned");
}

void PlannerEgoDriver::Observe(const World& world, std::size_t self, double t) {
  state_->loop.tracker().ObserveFrame(world, self, t);
  state_->last_t = t;
}

const Decision* PlannerEgoDriver::last_decision() const { return state_->loop.last_decision(); }

std::shared_ptr<const PlanningStats> PlannerEgoDriver::stats() const { return state_->stats; }

Control PlannerEgoDriver::Act(const World& world, std::size_t self, double t) {
  State& st = *state_;
  if (t > st.last_t) {
    Observe(world, self, t);
    const EgoCycle& cycle = st.loop.Plan(t);
    const Decision& d = cycle.decision;
    st.stats->input_errors += cycle.input_rejected ? 1 : 0;
    st.stats->planning_ms.push_back(1e3 * d.planning_seconds);
    st.stats->fallbacks += d.fallback ? 1 : 0;
    st.stats->no_safe_policy += d.no_safe_policy ? 1 : 0;
    st.stats->deadline_hits += d.deadline_hit ? 1 : 0;
    st.executor.Execute(d, world.vehicle(self).state.speed);
  }
  return st.executor.Act(world, self, t);
}

// ---------------------------------------------------------------------------------------------

ScenarioSpec ClosedLoopScenario(const ClosedLoopOptions& o) {
  ScenarioSpec spec = MakeScenario(o.scenario);
  spec.road.length += o.road_extension;
  return spec;
}

EpisodeStart StartEpisode(const ClosedLoopOptions& o, int k) {
  Validate(o);
  const ScenarioSpec spec = ClosedLoopScenario(o);
  EpisodeStart start;
  start.traffic_seed = o.seed * 1000 + static_cast<std::uint64_t>(k);
  start.traffic =
      std::make_unique<TrafficSimulation>(spec, start.traffic_seed, DefaultPopulation());
  TrafficSimulation& traffic = *start.traffic;
  TrafficCounters counters;
  const long warmup_steps = std::lround(o.warmup_seconds / kDt);
  for (long s = 0; s < warmup_steps; ++s) traffic.Step(counters);

  // A car (not a truck or motorcycle) on a main lane, nearest ego_start_s.
  const World& world = traffic.world();
  double best = std::numeric_limits<double>::infinity();
  for (const World::Vehicle& v : world.vehicles()) {
    if (!traffic.road().IsMain(v.pose.lane_id)) continue;
    if (traffic.vehicle_class(v.id) != VehicleClass::kAuto) continue;
    if (std::abs(v.pose.s - o.ego_start_s) < best) {
      best = std::abs(v.pose.s - o.ego_start_s);
      start.ego_id = v.id;
    }
  }
  if (!std::isfinite(best)) {
    throw InputError(o.scenario + ": no car on the main lanes after the warm-up");
  }
  start.desired_speed = o.desired_speed > 0 ? o.desired_speed : spec.free_flow_speed;
  return start;
}

EgoMetricsRecorder::EgoMetricsRecorder(std::int64_t ego_id, double hard_brake, const World& start)
    : ego_id_(ego_id), hard_brake_(hard_brake) {
  const int i = start.IndexOf(ego_id);
  CheckArgument(i >= 0, "EgoMetricsRecorder", "the ego is not in the world");
  s0_ = start.vehicle(static_cast<std::size_t>(i)).pose.s;
  m_.min_ttc = std::numeric_limits<double>::infinity();
}

bool EgoMetricsRecorder::Observe(
    const World& w, const std::vector<std::pair<std::int64_t, std::int64_t>>& new_collisions) {
  const int idx = w.IndexOf(ego_id_);
  if (idx < 0) return false;  // left the road at the downstream end
  const std::size_t ego = static_cast<std::size_t>(idx);
  const World::Vehicle& e = w.vehicle(ego);
  m_.distance_m = e.pose.s - s0_;
  const double jerk = steps_ == 0 ? 0.0 : (e.state.accel - prev_accel_) / kDt;
  ++steps_;
  prev_accel_ = e.state.accel;
  jerk2_ += jerk * jerk;
  const bool braking = e.state.accel < -hard_brake_;
  if (braking && !braking_) ++m_.ego_hard_brakes;
  braking_ = braking;
  const double ttc = TimeToCollision(w, ego);
  m_.min_ttc = std::min(m_.min_ttc, ttc);
  ttc_below_steps_ += ttc < kTtcBound ? 1 : 0;
  const double lat_accel = e.state.speed * e.state.speed * e.state.curvature;
  const bool comfortable = e.state.accel >= kComfortMinLongAccel &&
                           e.state.accel <= kComfortMaxLongAccel &&
                           std::abs(lat_accel) <= kComfortMaxLatAccel;
  uncomfortable_steps_ += comfortable ? 0 : 1;
  std::vector<std::int64_t> now_braking;
  for (const int l : {e.pose.lane_id, e.pose.other_lane_id}) {
    if (l == 0) continue;
    const Neighbor f = w.Follower(ego, l);
    if (!f.exists()) continue;
    const World::Vehicle& fv = w.vehicle(static_cast<std::size_t>(f.index));
    if (fv.state.accel >= -hard_brake_) continue;
    now_braking.push_back(fv.id);
    if (std::find(followers_braking_.begin(), followers_braking_.end(), fv.id) ==
        followers_braking_.end()) {
      ++m_.others_hard_brakes;
    }
  }
  followers_braking_ = std::move(now_braking);
  if (e.pose.lane_id != 0) {
    if (lane_ != 0 && e.pose.lane_id != lane_) ++m_.lane_changes;
    lane_ = e.pose.lane_id;
  }
  for (const auto& [a, b] : new_collisions) {
    if (a != ego_id_ && b != ego_id_) continue;
    ++m_.collisions;
    const int other = w.IndexOf(a == ego_id_ ? b : a);
    if (other >= 0 && AtFault(w, ego, static_cast<std::size_t>(other))) {
      ++m_.at_fault_collisions;
    }
  }
  return true;
}

void EgoMetricsRecorder::Finish(EpisodeMetrics& m) const {
  m.duration_s = static_cast<double>(steps_) * kDt;
  m.distance_m = m_.distance_m;
  m.mean_speed = m.duration_s > 0 ? m.distance_m / m.duration_s : 0.0;
  m.collisions = m_.collisions;
  m.at_fault_collisions = m_.at_fault_collisions;
  m.min_ttc = m_.min_ttc;
  m.ego_hard_brakes = m_.ego_hard_brakes;
  m.others_hard_brakes = m_.others_hard_brakes;
  m.lane_changes = m_.lane_changes;
  m.rms_jerk = steps_ > 0 ? std::sqrt(jerk2_ / static_cast<double>(steps_)) : 0.0;
  m.ttc_below_s = static_cast<double>(ttc_below_steps_) * kDt;
  m.uncomfortable_s = static_cast<double>(uncomfortable_steps_) * kDt;
  m.score = EpisodeScore(m);
}

double EpisodeScore(const EpisodeMetrics& m) {
  const bool has_reference = std::isfinite(m.progress_ratio);
  if (m.at_fault_collisions > 0) return 0.0;
  if (has_reference && m.progress_ratio < 0.2) return 0.0;
  double weighted =
      5.0 * (m.ttc_below_s > 0 ? 0.0 : 1.0) + 2.0 * (m.uncomfortable_s > 0 ? 0.0 : 1.0);
  double weights = 7.0;
  if (has_reference) {
    weighted += 5.0 * std::min(1.0, m.progress_ratio);
    weights += 5.0;
  }
  return weighted / weights;
}

void SetReference(EpisodeMetrics& m, double reference_distance_m) {
  m.reference_distance_m = reference_distance_m;
  m.progress_ratio = reference_distance_m > 0 ? m.distance_m / reference_distance_m
                                              : std::numeric_limits<double>::quiet_NaN();
  m.score = EpisodeScore(m);
}

void AddPlanningStats(const PlanningStats& stats, EpisodeMetrics& m) {
  m.planning_ms = stats.planning_ms;
  m.cycles = static_cast<int>(stats.planning_ms.size());
  m.fallbacks = stats.fallbacks;
  m.no_safe_policy = stats.no_safe_policy;
  m.deadline_hits = stats.deadline_hits;
  m.planning_ms_mean = 0;
  m.planning_ms_max = 0;
  for (const double v : m.planning_ms) {
    m.planning_ms_mean += v;
    m.planning_ms_max = std::max(m.planning_ms_max, v);
  }
  if (!m.planning_ms.empty()) m.planning_ms_mean /= static_cast<double>(m.planning_ms.size());
}

EpisodeMetrics RunEpisode(const ClosedLoopOptions& o, int k, const FrameCallback& on_frame) {
  EpisodeStart start = StartEpisode(o, k);
  TrafficSimulation& traffic = *start.traffic;
  EpisodeMetrics m;
  m.scenario = o.scenario;
  m.ego = o.label.empty() ? (o.ego == "rule" ? "rule" : "mpdm-" + o.predictor) : o.label;
  m.episode = k;
  m.traffic_seed = start.traffic_seed;
  m.ego_id = start.ego_id;

  PlannerEgoDriver* planner_ego = nullptr;  // valid while the ego is on the road
  std::shared_ptr<const PlanningStats> stats;
  if (o.ego == "rule") {
    traffic.SetDriver(m.ego_id, MakeRuleEgo(start.desired_speed));
  } else {
    auto planner = std::make_unique<MpdmPlanner>(o.planner, LoadBehaviorPredictor(o.predictor));
    auto driver =
        std::make_unique<PlannerEgoDriver>(std::move(planner), &traffic.road(), start.desired_speed,
                                           RoutePreference{}, o.planning_deadline, o.sensing_range);
    planner_ego = driver.get();
    stats = driver->stats();
    traffic.SetDriver(m.ego_id, std::move(driver));
  }

  EgoMetricsRecorder recorder(m.ego_id, o.hard_brake, traffic.world());
  TrafficCounters counters;
  const long steps = std::lround(o.episode_seconds / kDt);
  for (long step = 0; step < steps; ++step) {
    traffic.Step(counters);
    if (!recorder.Observe(traffic.world(), traffic.new_collisions())) break;
    if (on_frame) {
      on_frame({static_cast<double>(step + 1) * kDt, &traffic.world(),
                static_cast<std::size_t>(traffic.world().IndexOf(m.ego_id)),
                planner_ego != nullptr ? planner_ego->last_decision() : nullptr});
    }
  }
  recorder.Finish(m);
  if (stats) AddPlanningStats(*stats, m);
  return m;
}

ClosedLoopSummary Summarize(const std::vector<EpisodeMetrics>& episodes) {
  ClosedLoopSummary s;
  s.episodes = static_cast<int>(episodes.size());
  if (episodes.empty()) return s;
  std::set<std::string> scenarios, egos;
  double seconds = 0, distance = 0, jerk2 = 0, steps = 0;
  double ego_brakes = 0, other_brakes = 0, changes = 0, ttc_below = 0, comfortable = 0;
  double progress = 0, score = 0;
  int with_reference = 0;
  std::vector<double> ttc, planning;
  s.min_ttc = std::numeric_limits<double>::infinity();
  for (const EpisodeMetrics& e : episodes) {
    scenarios.insert(e.scenario);
    egos.insert(e.ego);
    seconds += e.duration_s;
    distance += e.distance_m;
    const double n = e.duration_s / kDt;
    steps += n;
    jerk2 += e.rms_jerk * e.rms_jerk * n;
    s.collisions += e.collisions;
    s.at_fault_collisions += e.at_fault_collisions;
    s.episodes_with_collision += e.collisions > 0 ? 1 : 0;
    s.min_ttc = std::min(s.min_ttc, e.min_ttc);
    ttc.push_back(e.min_ttc);
    ego_brakes += e.ego_hard_brakes;
    other_brakes += e.others_hard_brakes;
    changes += e.lane_changes;
    ttc_below += e.ttc_below_s;
    comfortable += e.uncomfortable_s > 0 ? 0 : 1;
    score += e.score;
    if (std::isfinite(e.progress_ratio)) {
      progress += e.progress_ratio;
      ++with_reference;
    }
    s.fallbacks += e.fallbacks;
    s.no_safe_policy += e.no_safe_policy;
    s.deadline_hits += e.deadline_hits;
    s.cycles += e.cycles;
    planning.insert(planning.end(), e.planning_ms.begin(), e.planning_ms.end());
    s.planning_ms_max = std::max(s.planning_ms_max, e.planning_ms_max);
  }
  const auto join = [](const std::set<std::string>& v) {
    std::string out;
    for (const std::string& x : v) out += (out.empty() ? "" : ",") + x;
    return out;
  };
  s.scenario = join(scenarios);
  s.ego = join(egos);
  s.hours = seconds / 3600.0;
  const double minutes = std::max(seconds / 60.0, 1e-9);
  s.ego_hard_brakes_per_min = ego_brakes / minutes;
  s.others_hard_brakes_per_min = other_brakes / minutes;
  s.lane_changes_per_min = changes / minutes;
  s.mean_speed = seconds > 0 ? distance / seconds : 0.0;
  s.rms_jerk = steps > 0 ? std::sqrt(jerk2 / steps) : 0.0;
  s.min_ttc_p5 = Percentile(ttc, 0.05);
  s.ttc_below_share = seconds > 0 ? ttc_below / seconds : 0.0;
  s.comfortable_share = comfortable / static_cast<double>(s.episodes);
  s.score = score / static_cast<double>(s.episodes);
  if (with_reference > 0) s.progress_ratio = progress / with_reference;
  if (!planning.empty()) {
    double sum = 0;
    for (const double v : planning) sum += v;
    s.planning_ms_mean = sum / static_cast<double>(planning.size());
    s.planning_ms_p99 = Percentile(planning, 0.99);
  }
  return s;
}

namespace {
nlohmann::json Finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
double FromFinite(const nlohmann::json& j) {
  return j.is_null() ? std::numeric_limits<double>::infinity() : j.get<double>();
}
// Quantities that may not exist (no reference): null or absent reads as NaN.
double NanIfNull(const nlohmann::json& j, const char* key) {
  return !j.contains(key) || j.at(key).is_null() ? std::numeric_limits<double>::quiet_NaN()
                                                 : j.at(key).get<double>();
}
}  // namespace

nlohmann::json ToJson(const EpisodeMetrics& m) {
  return {{"scenario", m.scenario},
          {"ego", m.ego},
          {"episode", m.episode},
          {"traffic_seed", m.traffic_seed},
          {"ego_id", m.ego_id},
          {"duration_s", m.duration_s},
          {"collisions", m.collisions},
          {"at_fault_collisions", m.at_fault_collisions},
          {"min_ttc_s", Finite(m.min_ttc)},
          {"ego_hard_brakes", m.ego_hard_brakes},
          {"others_hard_brakes", m.others_hard_brakes},
          {"distance_m", m.distance_m},
          {"mean_speed", m.mean_speed},
          {"lane_changes", m.lane_changes},
          {"rms_jerk", m.rms_jerk},
          {"ttc_below_0_95_s", m.ttc_below_s},
          {"uncomfortable_s", m.uncomfortable_s},
          {"reference_distance_m", Finite(m.reference_distance_m)},
          {"progress_ratio", Finite(m.progress_ratio)},
          {"score", m.score},
          {"cycles", m.cycles},
          {"fallbacks", m.fallbacks},
          {"no_safe_policy_cycles", m.no_safe_policy},
          {"deadline_hits", m.deadline_hits},
          {"planning_ms_mean", m.planning_ms_mean},
          {"planning_ms_max", m.planning_ms_max},
          {"planning_ms", m.planning_ms}};
}

EpisodeMetrics EpisodeMetricsFromJson(const nlohmann::json& j) {
  EpisodeMetrics m;
  try {
    m.scenario = j.at("scenario").get<std::string>();
    m.ego = j.at("ego").get<std::string>();
    m.episode = j.at("episode").get<int>();
    m.traffic_seed = j.at("traffic_seed").get<std::uint64_t>();
    m.ego_id = j.at("ego_id").get<std::int64_t>();
    m.duration_s = j.at("duration_s").get<double>();
    m.collisions = j.at("collisions").get<int>();
    m.at_fault_collisions = j.at("at_fault_collisions").get<int>();
    m.min_ttc = FromFinite(j.at("min_ttc_s"));
    m.ego_hard_brakes = j.at("ego_hard_brakes").get<int>();
    m.others_hard_brakes = j.at("others_hard_brakes").get<int>();
    m.distance_m = j.at("distance_m").get<double>();
    m.mean_speed = j.at("mean_speed").get<double>();
    m.lane_changes = j.at("lane_changes").get<int>();
    m.rms_jerk = j.at("rms_jerk").get<double>();
    // Absent in files of earlier versions (before the nuPlan-style metrics).
    m.ttc_below_s = j.value("ttc_below_0_95_s", 0.0);
    m.uncomfortable_s = j.value("uncomfortable_s", 0.0);
    m.reference_distance_m = NanIfNull(j, "reference_distance_m");
    m.progress_ratio = NanIfNull(j, "progress_ratio");
    m.score = j.contains("score") ? j.at("score").get<double>() : EpisodeScore(m);
    m.cycles = j.at("cycles").get<int>();
    m.fallbacks = j.at("fallbacks").get<int>();
    // Absent in files of earlier versions (which braked in lane instead: counted as fallbacks).
    m.no_safe_policy = j.value("no_safe_policy_cycles", 0);
    m.deadline_hits = j.at("deadline_hits").get<int>();
    m.planning_ms_mean = j.at("planning_ms_mean").get<double>();
    m.planning_ms_max = j.at("planning_ms_max").get<double>();
    m.planning_ms = j.at("planning_ms").get<std::vector<double>>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("episode metrics: ") + e.what());
  }
  return m;
}

nlohmann::json ToJson(const ClosedLoopSummary& s) {
  return {{"scenario", s.scenario},
          {"ego", s.ego},
          {"episodes", s.episodes},
          {"hours", s.hours},
          {"collisions", s.collisions},
          {"at_fault_collisions", s.at_fault_collisions},
          {"episodes_with_collision", s.episodes_with_collision},
          {"min_ttc_s", Finite(s.min_ttc)},
          {"min_ttc_p5_s", Finite(s.min_ttc_p5)},
          {"ego_hard_brakes_per_min", s.ego_hard_brakes_per_min},
          {"others_hard_brakes_per_min", s.others_hard_brakes_per_min},
          {"mean_speed", s.mean_speed},
          {"lane_changes_per_min", s.lane_changes_per_min},
          {"rms_jerk", s.rms_jerk},
          {"ttc_below_0_95_share", s.ttc_below_share},
          {"comfortable_share", s.comfortable_share},
          {"progress_ratio", Finite(s.progress_ratio)},
          {"score", s.score},
          {"planning_ms_mean", s.planning_ms_mean},
          {"planning_ms_p99", s.planning_ms_p99},
          {"planning_ms_max", s.planning_ms_max},
          {"cycles", s.cycles},
          {"fallbacks", s.fallbacks},
          {"no_safe_policy_cycles", s.no_safe_policy},
          {"deadline_hits", s.deadline_hits}};
}

}  // namespace mpdm
