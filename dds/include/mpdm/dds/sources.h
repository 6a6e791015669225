#pragma once
// The sources that feed the planner service in tests, demos and evaluations (target
// mpdm::dds_sources, which links the traffic generator and the closed-loop evaluation; the
// service itself, planner_node.h, does not):
//   ReplayNode  a recording played as states (one vehicle as the ego);
//   SimNode     generated traffic in closed loop with the ego driven by the received decisions;
//   LoadRoad    the road a node works on, named as the CLI's --road names it.
// Each Run() blocks until its work ends or Stop() is called (from any thread).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "mpdm/common/recording.h"
#include "mpdm/common/road.h"
#include "mpdm/dds/convert.h"
#include "mpdm/dds/node_options.h"
#include "mpdm/planner/config.h"

namespace mpdm::dds {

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
  // The planner's configuration, whose executor (DecisionExecutor) drives the ego: the decisions
  // are executed as the planner's rollouts simulated them.
  PlannerConfig planner;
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
