#pragma once
// Closed-loop evaluation: an ego driven by the MPDM planner (or by a rule-based IDM + MOBIL
// driver) inside the calibrated traffic of traffic/, re-planning at 10 Hz, scored on safety,
// progress and comfort. One episode = one traffic seed; episodes are independent, so a large
// evaluation can be split into shards and the per-episode results merged.

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "mpdm/forward_sim/simulator.h"
#include "mpdm/planner/ego_loop.h"
#include "mpdm/planner/planner.h"
#include "mpdm/traffic/scenario.h"
#include "mpdm/traffic/traffic_simulation.h"

namespace mpdm {

// "mpdm" (the planner with the given predictor) or "rule" (IDM + MOBIL, the traffic's own
// human-driver model with nominal parameters, no planner).
struct ClosedLoopOptions {
  std::string scenario = "us101-dense";
  std::string ego = "mpdm";      // "mpdm" or "rule"
  std::string predictor = "cv";  // for "mpdm": "cv" or a model file (LoadBehaviorPredictor)
  std::string label;             // how reports name this ego ("" = ego / predictor file stem)
  PlannerConfig planner;
  double episode_seconds = 60.0;    // s of ego driving
  double warmup_seconds = 120.0;    // s of traffic before the ego is chosen
  double road_extension = 2200.0;   // m of plain main lanes added downstream of the scenario's
                                    // section, so that 60 s of driving stays on the road
  double ego_start_s = 150.0;       // the ego is the main-lane vehicle nearest this s
  double desired_speed = 0.0;       // m/s; 0: the scenario's free-flow speed
  double planning_deadline = 0.08;  // s per cycle (the cycle is 0.1 s)
  double sensing_range = 150.0;     // m along the road: vehicles the planner is told about
  double hard_brake = 3.0;          // m/s^2: a hard brake is a deceleration beyond this
  std::uint64_t seed = 1;           // episode k runs traffic seed seed * 1000 + k
};

// Throws std::invalid_argument naming the bad field.
void Validate(const ClosedLoopOptions& options);

// The rule-based ego: the traffic's human-driver model (IDM + MOBIL) with nominal parameters, no
// lateral wander, cruising at `desired_speed`.
std::unique_ptr<Driver> MakeRuleEgo(double desired_speed);

// nuPlan's closed-loop bounds (nuplan-devkit, ego_is_comfortable and time_to_collision_within_
// bound): TTC to a leader below 0.95 s is unsafe; comfortable is a longitudinal acceleration in
// [-4.05, 2.40] m/s^2 and a lateral one of at most 4.89 m/s^2 in magnitude.
inline constexpr double kTtcBound = 0.95;
inline constexpr double kComfortMinLongAccel = -4.05;
inline constexpr double kComfortMaxLongAccel = 2.40;
inline constexpr double kComfortMaxLatAccel = 4.89;

struct EpisodeMetrics {
  std::string scenario, ego;
  int episode = 0;
  std::uint64_t traffic_seed = 0;
  std::int64_t ego_id = 0;
  double duration_s = 0;        // driven (less than episode_seconds if the ego left the road)
  int collisions = 0;           // the ego's box started to overlap another's
  int at_fault_collisions = 0;  // ... and the ego hit it from behind or moved into it
  double min_ttc = 0;           // s, to the ego's leader (+inf: never closing)
  int ego_hard_brakes = 0;      // entries into a deceleration beyond hard_brake
  int others_hard_brakes = 0;   // the same, of the ego's followers
  double distance_m = 0;        // along the road
  double mean_speed = 0;        // m/s
  int lane_changes = 0;         // completed changes between lanes
  double rms_jerk = 0;          // m/s^3
  double ttc_below_s = 0;       // s with the TTC to a leader below kTtcBound
  double uncomfortable_s = 0;   // s outside the comfort bounds above
  // The recorded human's distance along the road over the same time (recorded episodes), and
  // distance_m over it; NaN where there is no human to compare with (generated traffic).
  double reference_distance_m = std::numeric_limits<double>::quiet_NaN();
  double progress_ratio = std::numeric_limits<double>::quiet_NaN();
  double score = 0;  // EpisodeScore
  int cycles = 0, fallbacks = 0, deadline_hits = 0;
  int no_safe_policy = 0;  // cycles where no candidate was safe (the least-bad one was taken)
  double planning_ms_mean = 0, planning_ms_max = 0;
  std::vector<double> planning_ms;  // every cycle (for percentiles when merging)
};

// One episode's score in [0, 1], in the manner of nuPlan's closed-loop score: multipliers (0 on
// an at-fault collision; 0 when a progress ratio exists and is below 0.2, nuPlan's "making
// progress") times the weighted mean of TTC within bound (1 if ttc_below_s is 0, weight 5),
// progress (min(1, progress_ratio), weight 5, left out where there is no reference) and comfort
// (1 if uncomfortable_s is 0, weight 2). nuPlan's speed-limit, drivable-area and direction terms
// are left out: the recordings give no speed limit the ego could be held to, and the ego cannot
// leave the lanes or turn round.
double EpisodeScore(const EpisodeMetrics& m);

// Sets m.reference_distance_m, m.progress_ratio (NaN for a non-positive reference) and m.score.
void SetReference(EpisodeMetrics& m, double reference_distance_m);

// What the renderer of a demo needs at each 0.1 s step.
struct ClosedLoopFrame {
  double t = 0;  // s since the ego took over
  const World* world = nullptr;
  std::size_t ego = 0;                 // index in world
  const Decision* decision = nullptr;  // the latest decision (null for the rule ego)
};
using FrameCallback = std::function<void(const ClosedLoopFrame&)>;

// The scenario as the closed loop drives it: its section with road_extension metres of plain
// main lanes added downstream (ramps, bottleneck and lanes of the section stay in place).
ScenarioSpec ClosedLoopScenario(const ClosedLoopOptions& options);

// Episode k's traffic after the warm-up, with its ego chosen (the main-lane car nearest
// ego_start_s), still driven by its human driver: the caller hands it over with SetDriver.
struct EpisodeStart {
  std::unique_ptr<TrafficSimulation> traffic;
  std::int64_t ego_id = 0;
  std::uint64_t traffic_seed = 0;
  double desired_speed = 0;  // options.desired_speed, or the scenario's free-flow speed
};
EpisodeStart StartEpisode(const ClosedLoopOptions& options, int k);

// The ego's metrics, observed after every 0.1 s step of the traffic (shared by RunEpisode and
// the DDS simulator node, so both report the same quantities the same way).
class EgoMetricsRecorder {
 public:
  EgoMetricsRecorder(std::int64_t ego_id, double hard_brake, const World& start);
  // False (and nothing recorded) once the ego has left the road.
  bool Observe(const World& world,
               const std::vector<std::pair<std::int64_t, std::int64_t>>& new_collisions);
  // Fills the driving fields of `m` (duration, distance, speed, collisions, TTC, brakes, lane
  // changes, jerk, time below the TTC bound and outside the comfort bounds) and the score
  // without a progress reference (SetReference adds one).
  void Finish(EpisodeMetrics& m) const;

 private:
  std::int64_t ego_id_;
  double hard_brake_, s0_;
  EpisodeMetrics m_;
  double prev_accel_ = 0, jerk2_ = 0;
  bool braking_ = false;
  std::vector<std::int64_t> followers_braking_;
  int lane_ = 0;
  long steps_ = 0;
  long ttc_below_steps_ = 0, uncomfortable_steps_ = 0;
};

// Runs episode `k`. Throws SimulationError / PlanningInputError on a broken simulation (named).
EpisodeMetrics RunEpisode(const ClosedLoopOptions& options, int k,
                          const FrameCallback& on_frame = {});

struct ClosedLoopSummary {
  std::string scenario, ego;
  int episodes = 0;
  double hours = 0;  // of ego driving
  int collisions = 0, at_fault_collisions = 0;
  int episodes_with_collision = 0;
  double min_ttc = 0;     // over all episodes
  double min_ttc_p5 = 0;  // 5th percentile of the episodes' minimum TTC
  double ego_hard_brakes_per_min = 0, others_hard_brakes_per_min = 0;
  double mean_speed = 0;  // distance-weighted: total distance / total time
  double lane_changes_per_min = 0;
  double rms_jerk = 0;           // over all steps
  double ttc_below_share = 0;    // of the driving time, TTC below kTtcBound
  double comfortable_share = 0;  // of the episodes, never outside the comfort bounds
  // Mean over the episodes that have a reference (NaN: none has); distance-weighted would let
  // the long episodes decide.
  double progress_ratio = std::numeric_limits<double>::quiet_NaN();
  double score = 0;  // mean EpisodeScore
  double planning_ms_mean = 0, planning_ms_p99 = 0, planning_ms_max = 0;
  int fallbacks = 0, deadline_hits = 0, cycles = 0, no_safe_policy = 0;
};

// Aggregates episodes (any order, from any number of shards).
ClosedLoopSummary Summarize(const std::vector<EpisodeMetrics>& episodes);

nlohmann::json ToJson(const EpisodeMetrics& m);
EpisodeMetrics EpisodeMetricsFromJson(const nlohmann::json& j);  // InputError naming the field
nlohmann::json ToJson(const ClosedLoopSummary& s);

// What a planner-driven ego did, kept apart from the driver so that it outlives it (the traffic
// destroys a driver whose vehicle leaves the road).
struct PlanningStats {
  std::vector<double> planning_ms;  // per cycle
  int fallbacks = 0, deadline_hits = 0, no_safe_policy = 0;
  int input_errors = 0;  // cycles whose input the planner refused (flagged fallback instead)
};

// The planner's cycle statistics into `m` (cycles, fallbacks, deadline hits, planning times with
// their mean and maximum).
void AddPlanningStats(const PlanningStats& stats, EpisodeMetrics& m);

// The planner-driven ego as a Driver: the ego loop the DDS planner node runs (planner/ego_loop.h)
// with the simulated world as its sensor. Every 0.1 s the whole world is one frame of samples
// for the tracker (as the DDS simulator node publishes it), the loop plans (the flagged fallback
// when the planner refuses the input, counted) and the DecisionExecutor executes the decision.
// Not clonable (it owns the planner): Clone throws std::logic_error.
class PlannerEgoDriver : public Driver {
 public:
  PlannerEgoDriver(std::unique_ptr<MpdmPlanner> planner, const Road* road, double desired_speed,
                   RoutePreference route, double deadline_s, double sensing_range);
  ~PlannerEgoDriver() override;
  Control Act(const World& world, std::size_t self, double t) override;
  std::unique_ptr<Driver> Clone() const override;
  std::string name() const override { return "mpdm"; }

  // Gives the tracker the frame at time `t` without planning: a tracker running before the
  // planner takes over (a recorded ego's first 2 s), so the first cycle sees full histories. Call
  // once per 0.1 s frame, with increasing t, before the first Act.
  void Observe(const World& world, std::size_t self, double t);

  const Decision* last_decision() const;
  std::shared_ptr<const PlanningStats> stats() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace mpdm
