// SimNode: generated traffic in closed loop with the planner, and the roads nodes agree on.
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <random>

#include "mpdm/common/error.h"
#include "mpdm/dds/nodes.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/lane_policies.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/human_driver.h"
#include "mpdm/traffic/scenario.h"
#include "node_base.h"

namespace mpdm::dds {

using internal::Now;

namespace {

constexpr double kSimRoadLength = 3000.0;  // m
constexpr double kEgoStartS = 400.0;       // m
constexpr double kEndMargin = 150.0;       // m before the end where the run stops
constexpr double kStepS = 0.1;
constexpr dds_attach_t kDecisionToken = 2;

// The latest decision and when it arrived, shared between the node and the ego's driver.
struct DecisionBox {
  std::optional<EgoPolicy> policy;
  double received = -1e300;  // wall time
};

// Drives the ego by the latest fresh decision's policy; without one, lane keeping. The policy
// object is replaced only when the decided policy changes, so a lane change in progress keeps its
// state across the decisions that confirm it.
class DecisionDriver : public Driver {
 public:
  DecisionDriver(const DecisionBox* box, PolicyParams params, double timeout_s)
      : box_(box), params_(std::move(params)), timeout_s_(timeout_s) {}
  DecisionDriver(const DecisionDriver& o)
      : box_(o.box_),
        params_(o.params_),
        timeout_s_(o.timeout_s_),
        current_(o.current_),
        policy_(o.policy_ ? o.policy_->Clone() : nullptr),
        defaulted_(o.defaulted_) {}

  Control Act(const World& world, std::size_t self, double t) override {
    const bool fresh = box_->policy && Now() - box_->received <= timeout_s_;
    const EgoPolicy wanted = fresh ? *box_->policy : EgoPolicy{};
    defaulted_ = !fresh;
    if (!policy_ || !(wanted == current_)) {
      current_ = wanted;
      policy_ = MakePolicy(wanted.lateral, wanted.speed, params_);
    }
    return policy_->Act(world, self, t);
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<DecisionDriver>(*this); }
  std::string name() const override { return "decision(" + ToString(current_) + ")"; }
  bool defaulted() const { return defaulted_; }

 private:
  const DecisionBox* box_;
  PolicyParams params_;
  double timeout_s_;
  EgoPolicy current_;
  std::unique_ptr<Driver> policy_;
  bool defaulted_ = true;
};

SyntheticRoadSpec SimRoadSpec(const ScenarioSpec& scenario) {
  SyntheticRoadSpec spec = scenario.road;
  spec.extra_lanes.clear();
  spec.curvature = 0;
  spec.length = kSimRoadLength;
  return spec;
}

}  // namespace

Road SimRoad(const std::string& scenario) {
  return Road::FromSpec(SimRoadSpec(MakeScenario(scenario)));
}

Road LoadRoad(const std::string& spec) {
  if (spec.rfind("sim:", 0) == 0) return SimRoad(spec.substr(4));
  if (spec.rfind("scenario:", 0) == 0) return Road::FromSpec(MakeScenario(spec.substr(9)).road);
  std::vector<Recording> recordings = LoadRecordings(spec);
  if (recordings.empty()) throw InputError(spec + ": no recording to take the road from");
  return std::move(recordings.front().road);
}

struct SimNode::Impl {
  explicit Impl(SimNodeOptions o)
      : options((CheckPositive(o.seconds, "seconds"), CheckPositive(o.rate, "rate"),
                 CheckPositive(o.decision_timeout_s, "decision_timeout_s"), std::move(o))),
        scenario(MakeScenario(options.scenario)),
        road(Road::FromSpec(SimRoadSpec(scenario))),
        base(options.node),
        ego_topic(base.participant(), kEgoStateTopic),
        vehicle_topic(base.participant(), kTrackedVehiclesTopic),
        decision_topic(base.participant(), kPlannerDecisionTopic),
        ego_writer(base.participant(), ego_topic, StateQos(options.node.state_deadline_s)),
        vehicle_writer(base.participant(), vehicle_topic, StateQos(options.node.state_deadline_s)),
        decision_reader(base.participant(), decision_topic, OutputQos(kOutputDeadlineS)) {
    base.waitset().Attach(decision_reader.handle(), kDecisionToken);
  }

  std::unique_ptr<Simulator> MakeTraffic();
  void TakeDecisions();
  void Publish(const World& world, double stamp);

  SimNodeOptions options;
  ScenarioSpec scenario;
  Road road;
  internal::NodeBase base;
  Topic<mpdm_msgs_EgoState> ego_topic;
  Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic;
  Topic<mpdm_msgs_PlannerDecision> decision_topic;
  Writer<mpdm_msgs_EgoState> ego_writer;
  Writer<mpdm_msgs_TrackedVehicleState> vehicle_writer;
  Reader<mpdm_msgs_PlannerDecision> decision_reader;
  DecisionBox box;
  SimMetrics metrics;
  std::string last_decision = "none";
};

// Traffic at the scenario's mainline density (inflow / free-flow speed per lane), drivers drawn
// from the default population, the ego in the middle lane at kEgoStartS.
std::unique_ptr<Simulator> SimNode::Impl::MakeTraffic() {
  std::mt19937_64 rng(options.seed);
  const DriverPopulation population = DefaultPopulation();
  const double spacing_mean =
      std::max(12.0, scenario.free_flow_speed * 3600.0 / std::max(scenario.mainline_inflow, 1.0));
  std::exponential_distribution<double> extra_gap(1.0 / (spacing_mean - 10.0));
  const int ego_lane = (scenario.road.main_lanes + 1) / 2;
  std::vector<World::Vehicle> vehicles;
  std::vector<std::unique_ptr<Driver>> drivers;
  const auto place = [&](std::int64_t id, int lane, double s, double speed) {
    World::Vehicle v;
    v.id = id;
    const Eigen::Vector2d p = road.reference().ToCartesian({s, road.lane(lane).centre_offset(s)});
    v.state = {.x = p.x(), .y = p.y(), .heading = road.reference().HeadingAt(s), .speed = speed};
    vehicles.push_back(v);
  };
  std::int64_t next_id = 1;
  for (int lane = 1; lane <= scenario.road.main_lanes; ++lane) {
    for (double s = 10.0 + extra_gap(rng); s < kSimRoadLength - 20.0; s += 10.0 + extra_gap(rng)) {
      if (lane == ego_lane && std::abs(s - kEgoStartS) < 25.0) continue;  // the ego's slot
      HumanDriverParams params = DrawHumanDriverParams(
          population, scenario.free_flow_speed, VehicleClass::kAuto, scenario.road.lane_width, rng);
      place(next_id++, lane, s, 0.8 * params.policy.idm.v0);
      drivers.push_back(std::make_unique<HumanDriver>(params, HumanRoute{}));
    }
  }
  PolicyParams ego_params;
  ego_params.idm.v0 = scenario.free_flow_speed;
  place(options.ego_id, ego_lane, kEgoStartS, 0.8 * scenario.free_flow_speed);
  drivers.push_back(std::make_unique<DecisionDriver>(&box, ego_params, options.decision_timeout_s));
  return std::make_unique<Simulator>(World(&road, std::move(vehicles)), std::move(drivers),
                                     SimulationOptions{.dt = kStepS});
}

void SimNode::Impl::TakeDecisions() {
  const LoanedSamples<mpdm_msgs_PlannerDecision> samples = decision_reader.Take();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples.valid(i) || samples.sample(i).ego_id != options.ego_id) continue;
    const ReceivedDecision d = FromMsg(samples.sample(i));
    ++metrics.decisions;
    metrics.fallback_decisions += d.fallback ? 1 : 0;
    // A fallback brakes in lane whatever policy name it carries.
    box.policy = d.fallback ? EgoPolicy{LateralIntent::kKeep, SpeedVariant::kDecelerate} : d.policy;
    box.received = Now();
    last_decision = d.fallback ? "fallback (" + d.fallback_reason + ")" : d.policy_name;
  }
  decision_reader.TakeDeadlineMissed();  // resets the status so that it does not keep waking us
}

void SimNode::Impl::Publish(const World& world, double stamp) {
  const auto sample = [&](const World::Vehicle& v) {
    return StateSample{
        .id = v.id, .stamp = stamp, .state = v.state, .shape = v.shape, .lane_id = v.pose.lane_id};
  };
  const World::Vehicle* ego = nullptr;
  for (const World::Vehicle& v : world.vehicles()) {
    if (v.id == options.ego_id) {
      ego = &v;
    } else {
      vehicle_writer.Write(ToTrackedMsg(sample(v)));
    }
  }
  if (ego != nullptr) ego_writer.Write(ToEgoMsg(sample(*ego)));
}

SimNode::SimNode(SimNodeOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
SimNode::~SimNode() = default;

SimMetrics SimNode::Run() {
  Impl& m = *impl_;
  std::unique_ptr<Simulator> sim = m.MakeTraffic();
  SimMetrics& metrics = m.metrics;
  metrics.min_ttc_s = std::numeric_limits<double>::infinity();
  const long steps = std::lround(m.options.seconds / kStepS);
  const double period = kStepS / m.options.rate;
  std::vector<std::pair<int, int>> touching;  // ego overlaps of the previous step
  double speed_sum = 0;
  int last_lane = 0;
  double start_s = 0;
  double next = Now();
  const auto wake = [&] { m.TakeDecisions(); };
  for (long step = 0; step < steps; ++step) {
    const World& world = sim->world();
    const int ego = world.IndexOf(m.options.ego_id);
    const World::Vehicle& e = world.vehicle(static_cast<std::size_t>(ego));
    if (step == 0) {
      start_s = e.pose.s;
      last_lane = e.pose.lane_id;
    }
    if (e.pose.s > m.road.reference().length() - kEndMargin) {
      metrics.road_end = true;
      break;
    }
    m.Publish(world, sim->time());
    if (!m.base.SleepUntil(next + period, wake)) break;
    next = std::max(next + period, Now() - period);
    sim->Step();

    // Metrics of the ego after the step.
    const World& w = sim->world();
    const int i = w.IndexOf(m.options.ego_id);
    const World::Vehicle& v = w.vehicle(static_cast<std::size_t>(i));
    ++metrics.steps;
    speed_sum += v.state.speed;
    metrics.distance_m = v.pose.s - start_s;
    metrics.min_ttc_s =
        std::min(metrics.min_ttc_s, TimeToCollision(w, static_cast<std::size_t>(i)));
    if (v.pose.lane_id != 0 && v.pose.lane_id != last_lane) {
      ++metrics.lane_changes;
      last_lane = v.pose.lane_id;
    }
    std::vector<std::pair<int, int>> now_touching;
    for (const auto& [a, b] : FindCollisions(w)) {
      if (a != i && b != i) continue;
      const std::pair<int, int> ids{static_cast<int>(w.vehicle(a).id),
                                    static_cast<int>(w.vehicle(b).id)};
      now_touching.push_back(ids);
      if (std::find(touching.begin(), touching.end(), ids) == touching.end()) ++metrics.collisions;
    }
    touching = std::move(now_touching);
    const auto& driver =
        static_cast<const DecisionDriver&>(sim->driver(static_cast<std::size_t>(i)));
    metrics.steps_without_decision += driver.defaulted() ? 1 : 0;
    m.base.MaybeLog(Now(), [&] {
      char line[200];
      std::snprintf(line, sizeof line,
                    "sim: t %.1f s | ego lane %d speed %.1f m/s s %.0f m | decisions %ld "
                    "(fallback %ld) | collisions %ld | ",
                    sim->time(), v.pose.lane_id, v.state.speed, v.pose.s, metrics.decisions,
                    metrics.fallback_decisions, metrics.collisions);
      return line + m.last_decision;
    });
    // Vehicles reaching the end of the road leave it (after the last use of `v`: removal
    // reorders the world).
    for (std::size_t k = w.size(); k-- > 0;) {
      if (w.vehicle(k).id != m.options.ego_id &&
          w.vehicle(k).pose.s > m.road.reference().length() - 10.0) {
        sim->RemoveVehicle(k);
      }
    }
  }
  metrics.simulated_s = sim->time();
  metrics.mean_speed = metrics.steps > 0 ? speed_sum / static_cast<double>(metrics.steps) : 0;
  return metrics;
}

void SimNode::Stop() { impl_->base.Stop(); }

}  // namespace mpdm::dds
