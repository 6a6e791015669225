#pragma once
// The nodes of the planner service, free of main() (cli/node_command.cc runs them):
//   PlannerNode  states in, BehaviorPrediction and PlannerDecision out, at the planning rate;
//   ReplayNode   an NGSIM recording played as states (one vehicle as the ego);
//   SimNode      generated traffic in closed loop with the ego driven by the received decisions.
// Each Run() blocks until its work ends or Stop() is called (from any thread, e.g. a signal
// watcher); Stop() wakes it through a guard condition, so shutdown takes no longer than the
// current planning cycle or simulation step.
//
// Timing (docs/dds.md): a source writes each frame's vehicles first, then the ego; the ego sample
// triggers the planning cycle (at most twice the planning rate), so the decision follows a frame
// by the planning time alone. Without a new ego sample for a period the cycle runs on the planning
// clock: it publishes a flagged fallback when the inputs are stale.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "mpdm/common/recording.h"
#include "mpdm/common/road.h"
#include "mpdm/dds/convert.h"
#include "mpdm/dds/topics.h"
#include "mpdm/dds/tracker.h"
#include "mpdm/planner/planner.h"

namespace mpdm::dds {

struct NodeOptions {
  int domain = 0;  // DDS domain id (0..230 with the loopback configuration's port scheme)
  double state_deadline_s = kDefaultStateDeadlineS;  // offered / requested on the state topics
  double log_interval_s = 1.0;  // one status line per this many seconds (<= 0: none)
  std::function<void(const std::string&)> log;  // where status lines go (empty: nowhere)
};

// The road a node works on, from the text the CLI's --road takes:
//   "sim:NAME"       the road SimNode drives on for scenario NAME (SimRoad);
//   "scenario:NAME"  the synthetic road of a built-in traffic scenario;
//   anything else    an NGSIM file: the road estimated from its first recording, as the replay
//                    of that file uses it.
// Throws InputError (unknown scenario) or FileError (unreadable file).
Road LoadRoad(const std::string& spec);

// SimNode's road for a scenario: the closed-loop evaluation's (the scenario's section with its
// ramps, extended downstream by plain main lanes; evaluation/closed_loop.h).
Road SimRoad(const std::string& scenario);

struct PlannerNodeOptions {
  NodeOptions node;
  double rate_hz = 10.0;              // planning clock, > 0
  double planning_deadline_s = 0.06;  // per RunOnce, > 0 (a cut cycle is flagged deadline_hit)
  TrackerOptions tracker;
  double desired_speed = 29.0;  // m/s, the ego's cruise speed
  RoutePreference route;
};

struct PlannerNodeStats {
  long cycles = 0;           // decisions published
  long fallbacks = 0;        // ... of which flagged fallbacks
  long planning_errors = 0;  // cycles whose input the planner rejected (then a fallback)
  long ego_samples = 0, vehicle_samples = 0;  // valid samples received
  DropCounters drops;
  long ego_deadline_missed = 0, vehicle_deadline_missed = 0;  // DDS status counts
  std::size_t vehicles = 0;                                   // tracked now
  double last_cycle_s = 0, max_cycle_s = 0;                   // wall time of a cycle
  std::string last_decision;  // e.g. "LK-keep lane 3" or "fallback (ego stale: ...)"
};

class PlannerNode {
 public:
  // Creates the participant, topics, readers and writers on options.node.domain; the planner is
  // Init'ed on `road`. Throws DdsError, std::invalid_argument (bad options, null planner).
  PlannerNode(std::unique_ptr<MpdmPlanner> planner, Road road, PlannerNodeOptions options);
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

struct ReplayNodeOptions {
  NodeOptions node;
  std::int64_t ego_id = 0;  // the recording's vehicle published as the ego
  double rate = 1.0;        // playback speed, > 0 (2: twice real time)
  // Window in seconds from the recording's first frame; by default the ego's frames.
  std::optional<double> from_s, to_s;
  bool loop = false;  // start over at the end (stamps keep increasing)
};

struct ReplayNodeStats {
  long frames = 0;
  long vehicle_samples = 0, ego_samples = 0;
  long loops = 0;
  double stamp = 0;  // of the last frame written
};

class ReplayNode {
 public:
  // Throws InputError when the ego is not in the recording or the window holds no frame of it.
  ReplayNode(Recording recording, ReplayNodeOptions options);
  ~ReplayNode();
  ReplayNode(const ReplayNode&) = delete;
  ReplayNode& operator=(const ReplayNode&) = delete;

  void Run();  // returns at the end of the window (unless looping) or on Stop()
  void Stop();
  ReplayNodeStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct SimNodeOptions {
  NodeOptions node;
  std::string scenario = "us101-dense";  // traffic demand and lane layout (scenario.h)
  double seconds = 60.0;                 // simulated, > 0
  std::uint64_t seed = 1;
  double rate = 1.0;  // simulated seconds per wall second, > 0
  // A decision older than this (wall time) no longer drives the ego, which then keeps its lane
  // (lane keeping at the scenario's free-flow speed).
  double decision_timeout_s = 0.5;
};

struct SimMetrics {
  double simulated_s = 0;
  long steps = 0;
  long collisions = 0;    // new overlaps of the ego with another vehicle
  double min_ttc_s = 0;   // of the ego, over the run (+inf: never closing on a leader)
  double mean_speed = 0;  // of the ego, m/s
  double distance_m = 0;  // ego travel along the road
  long lane_changes = 0;  // ego crossings into another lane
  long decisions = 0;     // decisions received
  long fallback_decisions = 0;
  long steps_without_decision = 0;  // steps driven by the default policy (no fresh decision)
  bool road_end = false;  // the run ended early because the ego reached the end of the road
};

class SimNode {
 public:
  // Throws InputError (unknown scenario), std::invalid_argument (bad options), DdsError.
  explicit SimNode(SimNodeOptions options);
  ~SimNode();
  SimNode(const SimNode&) = delete;
  SimNode& operator=(const SimNode&) = delete;

  SimMetrics Run();
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpdm::dds
