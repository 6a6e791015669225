#pragma once
// The planner service's node, free of main() (cli/node_command.cc runs it): states in,
// BehaviorPrediction and PlannerDecision out, at the planning rate. It runs the ego loop of
// planner/ego_loop.h (tracker, planner, fallbacks) and links no simulator: the sources that feed
// it in tests and demos are in sources.h (target mpdm::dds_sources).
// Run() blocks until Stop() is called (from any thread, e.g. a signal watcher), logging a status
// line every log_interval_s and once more at the end; Stop() wakes it
// through a guard condition, so shutdown takes no longer than the current planning cycle.
//
// Timing (docs/dds.md): a source writes each frame's vehicles first, then the ego; the ego sample
// triggers the planning cycle (at most twice the planning rate), so the decision follows a frame
// by the planning time alone. Without a new ego sample for a period the cycle runs on the planning
// clock: it publishes a flagged fallback when the inputs are stale.

#include <memory>
#include <optional>
#include <string>

#include "mpdm/common/road.h"
#include "mpdm/dds/convert.h"
#include "mpdm/dds/node_options.h"
#include "mpdm/planner/ego_loop.h"
#include "mpdm/planner/planner.h"

namespace mpdm::dds {

struct PlannerNodeOptions {
  NodeOptions node;
  double rate_hz = 10.0;  // planning clock, > 0
  EgoLoopOptions loop;    // the tracker's rules, the cruise speed, the route, the deadline
};

struct PlannerNodeStats {
  long cycles = 0;           // decisions published
  long fallbacks = 0;        // ... of which flagged fallbacks
  long planning_errors = 0;  // cycles whose input the planner rejected (then a fallback)
  long ego_samples = 0, vehicle_samples = 0;  // valid samples received
  DropCounters drops;
  long ego_deadline_missed = 0, vehicle_deadline_missed = 0;  // DDS status counts
  std::size_t vehicles = 0;                                   // tracked now
  long qos_mismatches = 0;  // remote endpoints DDS refused to match (logged, docs/dds.md)
  long roads = 0;           // roads taken from mpdm/road
  long road_errors = 0;     // road messages refused (logged; the current road kept)
  double last_cycle_s = 0, max_cycle_s = 0;  // wall time of a cycle
  std::string last_decision;                 // e.g. "LK-keep lane 3" or "fallback (ego stale: ...)"
};

class PlannerNode {
 public:
  // Creates the participant, topics, readers and writers on options.node.domain; the planner
  // runs in an EgoLoop (planner/ego_loop.h) on `road`. Without a road (nullopt) it takes the
  // road from mpdm/road: Run() waits for one (logging that it does, states meanwhile not kept)
  // and follows its changes (the tracked scene starting afresh on each). With a road, a road on
  // the topic is ignored (logged once). Throws DdsError, std::invalid_argument (bad options, null
  // planner).
  PlannerNode(std::unique_ptr<MpdmPlanner> planner, std::optional<Road> road,
              PlannerNodeOptions options);
  ~PlannerNode();
  PlannerNode(const PlannerNode&) = delete;
  PlannerNode& operator=(const PlannerNode&) = delete;

  void Run();
  void Stop();
  PlannerNodeStats stats() const;  // a consistent snapshot, from any thread

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpdm::dds
