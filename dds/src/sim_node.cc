// SimNode: generated traffic in closed loop with the planner, and the roads nodes agree on.
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "mpdm/closed_loop/closed_loop.h"
#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/dds/sources.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/planner/ego_loop.h"
#include "mpdm/traffic/scenario.h"
#include "node_base.h"

namespace mpdm::dds {

using internal::Now;

namespace {

constexpr dds_attach_t kDecisionToken = 2;

// The latest decision and when it arrived, shared between the node and the ego's driver.
struct DecisionBox {
  std::optional<EgoPolicy> policy;
  bool fallback = false;
  double received = -1e300;  // wall time
};

// Drives the ego by the latest fresh decision with the planner's executor (DecisionExecutor:
// the policy, or braking in lane for a fallback, kept while the decisions confirm it); without a
// fresh one, lane keeping.
class DecisionDriver : public Driver {
 public:
  DecisionDriver(const DecisionBox* box, const PlannerConfig& config, double desired_speed,
                 double timeout_s)
      : box_(box), executor_(config, desired_speed), timeout_s_(timeout_s) {}

  Control Act(const World& world, std::size_t self, double t) override {
    const bool fresh = box_->policy && Now() - box_->received <= timeout_s_;
    defaulted_ = !fresh;
    executor_.Execute(fresh ? *box_->policy : EgoPolicy{}, fresh && box_->fallback,
                      world.vehicle(self).state.speed);
    return executor_.Act(world, self, t);
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<DecisionDriver>(*this); }
  std::string name() const override { return "decision(" + ToString(executor_.policy()) + ")"; }
  bool defaulted() const { return defaulted_; }

 private:
  const DecisionBox* box_;
  DecisionExecutor executor_;
  double timeout_s_;
  bool defaulted_ = true;
};

ClosedLoopOptions EpisodeOptions(const SimNodeOptions& o) {
  ClosedLoopOptions c;
  c.scenario = o.scenario;
  c.seed = o.seed;
  c.episode_seconds = o.seconds;
  return c;
}

}  // namespace

Road SimRoad(const std::string& scenario) {
  ClosedLoopOptions o;
  o.scenario = scenario;
  return Road::FromSpec(ClosedLoopScenario(o).road);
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
        base(options.node),
        ego_topic(base.participant(), kEgoStateTopic),
        vehicle_topic(base.participant(), kTrackedVehiclesTopic),
        decision_topic(base.participant(), kPlannerDecisionTopic),
        ego_writer(base.participant(), ego_topic, StateQos(options.node.state_deadline_s)),
        vehicle_writer(base.participant(), vehicle_topic, StateQos(options.node.state_deadline_s)),
        decision_reader(base.participant(), decision_topic, OutputQos(kOutputDeadlineS)),
        road_publisher(base.participant(), SimRoad(options.scenario)) {
    base.waitset().Attach(decision_reader.handle(), kDecisionToken);
  }

  void TakeDecisions();
  void Publish(const World& world, double stamp);

  SimNodeOptions options;
  std::int64_t ego_id = 0;
  internal::NodeBase base;
  Topic<mpdm_msgs_EgoState> ego_topic;
  Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic;
  Topic<mpdm_msgs_PlannerDecision> decision_topic;
  Writer<mpdm_msgs_EgoState> ego_writer;
  Writer<mpdm_msgs_TrackedVehicleState> vehicle_writer;
  Reader<mpdm_msgs_PlannerDecision> decision_reader;
  internal::RoadPublisher road_publisher;  // the road of --road sim:SCENARIO
  DecisionBox box;
  SimMetrics metrics;
  std::string last_decision = "none";
};

void SimNode::Impl::TakeDecisions() {
  const LoanedSamples<mpdm_msgs_PlannerDecision> samples = decision_reader.Take();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples.valid(i) || samples.sample(i).ego_id != ego_id) continue;
    const ReceivedDecision d = FromMsg(samples.sample(i));
    ++metrics.decisions;
    metrics.fallback_decisions += d.fallback ? 1 : 0;
    box.policy = d.policy;
    box.fallback = d.fallback;
    box.received = Now();
    last_decision = d.fallback ? "fallback (" + d.fallback_reason + ")" : d.policy_name;
  }
  decision_reader.TakeDeadlineMissed();  // resets the status so that it does not keep waking us
}

void SimNode::Impl::Publish(const World& world, double stamp) {
  const World::Vehicle* ego = nullptr;
  for (const World::Vehicle& v : world.vehicles()) {
    if (v.id == ego_id) {
      ego = &v;
    } else {
      vehicle_writer.Write(ToTrackedMsg(SampleOf(v, stamp)));
    }
  }
  if (ego != nullptr) ego_writer.Write(ToEgoMsg(SampleOf(*ego, stamp)));
}

SimNode::SimNode(SimNodeOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
SimNode::~SimNode() = default;

SimMetrics SimNode::Run() {
  Impl& m = *impl_;
  // The closed-loop evaluation's traffic and ego choice (episode 0 of the seed), so that the DDS
  // loop and `mpdm closed-loop` drive in the same traffic and report the same metrics.
  EpisodeStart start = StartEpisode(EpisodeOptions(m.options), 0);
  TrafficSimulation& traffic = *start.traffic;
  m.ego_id = start.ego_id;
  traffic.SetDriver(m.ego_id,
                    std::make_unique<DecisionDriver>(&m.box, m.options.planner, start.desired_speed,
                                                     m.options.decision_timeout_s));
  EgoMetricsRecorder recorder(m.ego_id, ClosedLoopOptions{}.hard_brake, traffic.world());
  TrafficCounters counters;
  SimMetrics& metrics = m.metrics;
  const long steps = std::lround(m.options.seconds / kFrameSeconds);
  const double period = kFrameSeconds / m.options.rate;
  const double t0 = traffic.time();
  double next = Now();
  const auto wake = [&] { m.TakeDecisions(); };
  for (long step = 0; step < steps; ++step) {
    m.Publish(traffic.world(), traffic.time() - t0);
    if (!m.base.SleepUntil(next + period, wake)) break;
    next = std::max(next + period, Now() - period);
    traffic.Step(counters);
    if (!recorder.Observe(traffic.world(), traffic.new_collisions())) {
      metrics.road_end = true;
      break;
    }
    ++metrics.steps;
    const World& w = traffic.world();
    const World::Vehicle& v = w.vehicle(static_cast<std::size_t>(w.IndexOf(m.ego_id)));
    const auto& driver = static_cast<const DecisionDriver&>(
        traffic.simulator().driver(static_cast<std::size_t>(w.IndexOf(m.ego_id))));
    metrics.steps_without_decision += driver.defaulted() ? 1 : 0;
    m.base.ReportIncompatibleQos("sim", m.ego_writer, m.vehicle_writer, m.decision_reader);
    m.base.MaybeLog(Now(), [&] {
      char line[200];
      std::snprintf(line, sizeof line,
                    "sim: t %.1f s | ego lane %d speed %.1f m/s s %.0f m | decisions %ld "
                    "(fallback %ld) | ",
                    traffic.time() - t0, v.pose.lane_id, v.state.speed, v.pose.s, metrics.decisions,
                    metrics.fallback_decisions);
      return line + m.last_decision;
    });
  }
  EpisodeMetrics e;
  recorder.Finish(e);
  metrics.simulated_s = traffic.time() - t0;
  metrics.collisions = e.collisions;
  metrics.min_ttc_s = e.min_ttc;
  metrics.mean_speed = e.mean_speed;
  metrics.distance_m = e.distance_m;
  metrics.lane_changes = e.lane_changes;
  return metrics;
}

void SimNode::Stop() { impl_->base.Stop(); }

}  // namespace mpdm::dds
