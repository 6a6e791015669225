// PlannerNode: see nodes.h for the contract and docs/dds.md for the fault behaviour.
#include <algorithm>
#include <cstdio>
#include <mutex>

#include "mpdm/common/error.h"
#include "mpdm/dds/planner_node.h"
#include "node_base.h"

namespace mpdm::dds {

using internal::Now;

namespace {
constexpr dds_attach_t kEgoToken = 2;
constexpr dds_attach_t kVehiclesToken = 3;
constexpr dds_attach_t kRoadToken = 4;
// Samples taken per call: more than a frame of the densest scene.
constexpr int kTakeBatch = 512;
}  // namespace

struct PlannerNode::Impl {
  Impl(std::unique_ptr<MpdmPlanner> p, std::optional<Road> r, PlannerNodeOptions o)
      : options((CheckPositive(o.rate_hz, "rate_hz"), o)),
        follow_road_topic(!r.has_value()),
        planner_until_road(
            (CheckArgument(p != nullptr, "planner", "must not be null"), std::move(p))),
        base(options.node),
        ego_topic(base.participant(), kEgoStateTopic),
        vehicle_topic(base.participant(), kTrackedVehiclesTopic),
        prediction_topic(base.participant(), kBehaviorPredictionTopic),
        decision_topic(base.participant(), kPlannerDecisionTopic),
        ego_reader(base.participant(), ego_topic, StateQos(options.node.state_deadline_s)),
        vehicle_reader(base.participant(), vehicle_topic, StateQos(options.node.state_deadline_s)),
        prediction_writer(base.participant(), prediction_topic, OutputQos()),
        decision_writer(base.participant(), decision_topic, OutputQos()),
        road_topic(base.participant(), kRoadTopic),
        road_reader(base.participant(), road_topic, RoadQos()) {
    base.waitset().Attach(ego_reader.handle(), kEgoToken);
    base.waitset().Attach(vehicle_reader.handle(), kVehiclesToken);
    base.waitset().Attach(road_reader.handle(), kRoadToken);
    if (r) UseRoad(std::move(*r));
  }

  // Plans on `r` from now on (the first road builds the loop).
  void UseRoad(Road r) {
    auto next = std::make_unique<Road>(std::move(r));
    if (loop) {
      loop->ChangeRoad(next.get());
    } else {
      loop.emplace(std::move(planner_until_road), next.get(), options.loop);
    }
    road = std::move(next);  // the old road goes only once nothing points to it
  }
  // Takes the road topic's samples: with follow_road_topic, a valid road replaces the current one;
  // a bad one is logged and counted, and the current road kept.
  void TakeRoad();

  // Takes everything the readers hold; returns whether a new ego state was accepted.
  bool Drain(double now);
  void Cycle(double now, const std::optional<std::string>& stale);
  void Publish(const Decision& decision, double cycle_s);
  std::string StatusLine() const;

  PlannerNodeOptions options;
  bool follow_road_topic;
  std::unique_ptr<MpdmPlanner> planner_until_road;  // moved into the loop with the first road
  std::unique_ptr<Road> road;                       // null until the first road
  std::optional<EgoLoop> loop;                      // empty until the first road
  SceneTracker& tracker() { return loop->tracker(); }
  internal::NodeBase base;
  Topic<mpdm_msgs_EgoState> ego_topic;
  Topic<mpdm_msgs_TrackedVehicleState> vehicle_topic;
  Topic<mpdm_msgs_BehaviorPrediction> prediction_topic;
  Topic<mpdm_msgs_PlannerDecision> decision_topic;
  Reader<mpdm_msgs_EgoState> ego_reader;
  Reader<mpdm_msgs_TrackedVehicleState> vehicle_reader;
  Writer<mpdm_msgs_BehaviorPrediction> prediction_writer;
  Writer<mpdm_msgs_PlannerDecision> decision_writer;
  Topic<mpdm_msgs_RoadDescription> road_topic;
  Reader<mpdm_msgs_RoadDescription> road_reader;
  bool told_road_ignored = false;

  bool ego_deadline_missed = false;  // since the last accepted ego sample

  mutable std::mutex mutex;  // guards stats
  PlannerNodeStats stats;
};

void PlannerNode::Impl::TakeRoad() {
  const LoanedSamples<mpdm_msgs_RoadDescription> samples = road_reader.Take(4);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples.valid(i)) continue;
    if (!follow_road_topic) {
      if (!told_road_ignored) base.Log("planner: a road arrived on mpdm/road; keeping --road");
      told_road_ignored = true;
      continue;
    }
    const mpdm_msgs_RoadDescription& msg = samples.sample(i);
    try {
      Road next = RoadFromMsg(msg);
      base.Log("planner: " + std::string(loop ? "road changed" : "road received") +
               " on mpdm/road: version " + std::to_string(msg.version) + ", " +
               std::to_string(next.lanes().size()) + " lanes, " +
               FormatNumber(next.reference().length()) + " m (" + next.location() + ")" +
               (loop ? "; the tracked scene starts afresh" : ""));
      UseRoad(std::move(next));
      const std::lock_guard lock(mutex);
      ++stats.roads;
    } catch (const InputError& e) {
      base.Log(std::string("planner: road refused, keeping the current one: ") + e.what());
      const std::lock_guard lock(mutex);
      ++stats.road_errors;
    }
  }
}

bool PlannerNode::Impl::Drain(double now) {
  TakeRoad();
  // Before the road too: a mismatched source is what a planner waiting for input must hear of.
  if (const long refused = base.ReportIncompatibleQos("planner", ego_reader, vehicle_reader,
                                                      prediction_writer, decision_writer)) {
    const std::lock_guard lock(mutex);
    stats.qos_mismatches += refused;
  }
  if (!loop) {  // no road yet: states cannot be checked against lanes, so they are not kept
    ego_reader.Take(kTakeBatch);
    vehicle_reader.Take(kTakeBatch);
    return false;
  }
  bool new_ego = false;
  long ego_in = 0, vehicles_in = 0;
  for (;;) {
    const LoanedSamples<mpdm_msgs_EgoState> samples = ego_reader.Take(kTakeBatch);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (!samples.valid(i)) continue;  // the ego's writer went away: staleness tells
      ++ego_in;
      if (tracker().AddEgo(FromMsg(samples.sample(i)), samples.info(i).publication_handle, now)) {
        new_ego = true;
        ego_deadline_missed = false;
      }
    }
    if (samples.size() < static_cast<std::size_t>(kTakeBatch)) break;
  }
  for (;;) {
    const LoanedSamples<mpdm_msgs_TrackedVehicleState> samples = vehicle_reader.Take(kTakeBatch);
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const dds_sample_info_t& info = samples.info(i);
      if (!samples.valid(i)) {
        // Disposed (the vehicle left the source's scene) or its writer is gone.
        if (info.instance_state == DDS_IST_NOT_ALIVE_DISPOSED) {
          tracker().RemoveVehicle(samples.sample(i).vehicle_id);
        }
        continue;
      }
      ++vehicles_in;
      tracker().AddVehicle(FromMsg(samples.sample(i)), info.publication_handle, now);
    }
    if (samples.size() < static_cast<std::size_t>(kTakeBatch)) break;
  }
  const DeadlineMissed ego_missed = ego_reader.TakeDeadlineMissed();
  const DeadlineMissed vehicle_missed = vehicle_reader.TakeDeadlineMissed();
  if (ego_missed.change > 0 && !new_ego) ego_deadline_missed = true;
  tracker().Forget(now);

  const std::lock_guard lock(mutex);
  stats.ego_samples += ego_in;
  stats.vehicle_samples += vehicles_in;
  stats.drops = tracker().drops();
  stats.ego_deadline_missed = ego_missed.total;
  stats.vehicle_deadline_missed = vehicle_missed.total;
  stats.vehicles = tracker().vehicle_count();
  return new_ego;
}

void PlannerNode::Impl::Cycle(double now, const std::optional<std::string>& stale) {
  const EgoCycle* cycle = nullptr;
  try {
    cycle = &loop->Plan(now, stale);
  } catch (const std::exception& e) {
    base.Log(std::string("planner: no decision for this cycle: ") + e.what());
    const std::lock_guard lock(mutex);
    ++stats.planning_errors;
    return;
  }
  Publish(cycle->decision, Now() - now);
  const std::lock_guard lock(mutex);
  stats.planning_errors += cycle->input_rejected ? 1 : 0;
}

void PlannerNode::Impl::Publish(const Decision& decision, double cycle_s) {
  const std::int64_t ego = tracker().ego_id();
  const PredictionMessage prediction(decision.predictions, decision.input_stamp, ego,
                                     loop->planner().predictor().name());
  prediction_writer.Write(prediction.msg());
  const DecisionMessage message(decision, ego);
  decision_writer.Write(message.msg());

  const std::lock_guard lock(mutex);
  ++stats.cycles;
  stats.fallbacks += decision.fallback ? 1 : 0;
  stats.last_cycle_s = cycle_s;
  stats.max_cycle_s = std::max(stats.max_cycle_s, cycle_s);
  stats.last_decision = decision.fallback ? "fallback (" + decision.fallback_reason + ")"
                                          : ToString(decision.policy) + " lane " +
                                                std::to_string(decision.target_lane);
}

std::string PlannerNode::Impl::StatusLine() const {
  const std::lock_guard lock(mutex);
  char line[256];
  std::snprintf(line, sizeof line,
                "planner: cycles %ld (fallback %ld, errors %ld) | in ego %ld vehicles %ld, "
                "tracking %zu | cycle %.1f ms (max %.1f) | ",
                stats.cycles, stats.fallbacks, stats.planning_errors, stats.ego_samples,
                stats.vehicle_samples, stats.vehicles, 1e3 * stats.last_cycle_s,
                1e3 * stats.max_cycle_s);
  return line + ("dropped " + stats.drops.Summary() + " | " +
                 (stats.last_decision.empty() ? "no decision yet" : stats.last_decision));
}

PlannerNode::PlannerNode(std::unique_ptr<MpdmPlanner> planner, std::optional<Road> road,
                         PlannerNodeOptions options)
    : impl_(std::make_unique<Impl>(std::move(planner), std::move(road), std::move(options))) {}

PlannerNode::~PlannerNode() = default;

void PlannerNode::Run() {
  Impl& m = *impl_;
  const double period = 1.0 / m.options.rate_hz;
  double last_cycle = Now() - period;  // when a decision was last published
  double next_tick = Now();            // the planning clock, for stale inputs
  bool pending_ego = false;            // an ego state arrived too early after the last cycle
  double next_wait_log = Now();        // "waiting for the road" while there is none
  while (!m.base.stopped()) {
    const double wake = pending_ego ? std::min(next_tick, last_cycle + 0.5 * period) : next_tick;
    m.base.waitset().Wait(std::max(0.0, wake - Now()));
    if (m.base.stopped()) break;
    const double now = Now();
    pending_ego = m.Drain(now) || pending_ego;
    // An ego sample closes a source frame: plan right away, but at most at twice the rate.
    const bool triggered = pending_ego && now >= last_cycle + 0.5 * period;
    const bool tick = now >= next_tick;
    if (tick) next_tick = std::max(next_tick + period, now);
    if (!m.loop && now >= next_wait_log) {
      m.base.Log("planner: waiting for the road on mpdm/road (a source publishes it)");
      next_wait_log = now + std::max(2.0, m.options.node.log_interval_s);
    }
    if (m.loop && m.tracker().has_ego() && (triggered || tick)) {
      std::optional<std::string> stale = m.tracker().Staleness(now);
      if (!stale && m.ego_deadline_missed) {
        stale = "ego stale: EgoState deadline (" + FormatNumber(m.options.node.state_deadline_s) +
                " s) missed";
      }
      // On the clock alone only a stale input makes a cycle (the fallback); fresh input waits
      // for its ego sample.
      if (triggered || stale) {
        m.Cycle(now, stale);
        pending_ego = false;
        last_cycle = now;
      }
    }
    m.base.MaybeLog(Now(), [&] { return m.StatusLine(); });
  }
  // The last status, whatever the interval: a run shorter than one interval still says how it
  // went.
  if (m.options.node.log_interval_s > 0) m.base.Log(m.StatusLine());
}

void PlannerNode::Stop() { impl_->base.Stop(); }

PlannerNodeStats PlannerNode::stats() const {
  const std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

}  // namespace mpdm::dds
