#pragma once
// The ego's loop around the planner, the one the DDS planner node, the closed-loop evaluation and
// the demos run:
//   samples -> SceneTracker -> PlanningInput -> MpdmPlanner::RunOnce -> Decision -> executor.
// EgoLoop owns the tracker and the planner and makes one decision per cycle (a flagged fallback
// when the inputs are stale or refused); DecisionExecutor turns decisions into controls where the
// ego is driven (a simulator, or the vehicle's controller adapter).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "mpdm/forward_sim/simulator.h"
#include "mpdm/planner/planner.h"
#include "mpdm/planner/tracker.h"

namespace mpdm {

// Executes decisions with the drivers the rollouts simulate (MakeDecisionDriver, the planner's
// config). The executing driver is kept while the decisions confirm it (same policy, same
// fallback flag), so a lane change in progress keeps its path and the speed variant its target
// speed; a different decision replaces it.
class DecisionExecutor {
 public:
  // Preconditions: a valid config, desired_speed > 0 (std::invalid_argument).
  DecisionExecutor(PlannerConfig config, double desired_speed);
  DecisionExecutor(const DecisionExecutor& other);
  DecisionExecutor& operator=(const DecisionExecutor&) = delete;

  // Executes `policy` (or the fallback: braking in lane) from now on; `current_speed` is the
  // ego's, which the speed variants start from.
  void Execute(const EgoPolicy& policy, bool fallback, double current_speed);
  void Execute(const Decision& decision, double current_speed) {
    Execute(decision.policy, decision.fallback, current_speed);
  }

  bool executing() const { return driver_ != nullptr; }
  const EgoPolicy& policy() const { return policy_; }
  bool fallback() const { return fallback_; }
  // The executing driver's control. Precondition: executing() (std::logic_error).
  Control Act(const World& world, std::size_t self, double t);

 private:
  PlannerConfig config_;
  double desired_speed_;
  EgoPolicy policy_;
  bool fallback_ = false;
  std::unique_ptr<Driver> driver_;
};

struct EgoLoopOptions {
  TrackerOptions tracker;
  double desired_speed = 29.0;  // m/s, the ego's cruise speed
  RoutePreference route;
  double planning_deadline_s = 0.06;  // per RunOnce, > 0 (a cut cycle is flagged deadline_hit)
};

// One planning cycle's outcome.
struct EgoCycle {
  Decision decision;
  // The planner refused the input (e.g. the ego off the road): `decision` is the flagged
  // fallback, its reason naming the refusal.
  bool input_rejected = false;
};

class EgoLoop {
 public:
  // The planner is Init'ed on `road`, which must outlive the loop. Preconditions: non-null
  // planner and road, positive deadline, desired speed and tracker options
  // (std::invalid_argument).
  EgoLoop(std::unique_ptr<MpdmPlanner> planner, const Road* road, EgoLoopOptions options);

  SceneTracker& tracker() { return tracker_; }
  const SceneTracker& tracker() const { return tracker_; }
  const MpdmPlanner& planner() const { return *planner_; }
  const EgoLoopOptions& options() const { return options_; }

  // One cycle at receive time `now` on the tracker's scene. The flagged fallback (braking in
  // lane) when `stale` is given (a reason the caller knows, e.g. a missed DDS deadline) or the
  // tracker finds the inputs stale; else RunOnce within options.planning_deadline_s, and the
  // flagged fallback when the planner refuses the input. The last planned (non-fallback)
  // decision seeds the next cycle's consistency term. Precondition: tracker().has_ego()
  // (std::logic_error). The cycle is the loop's own, valid until the next Plan.
  const EgoCycle& Plan(double now, std::optional<std::string> stale = std::nullopt);

  // Plans on `road` from now on (the planner re-Init'ed, the tracker starting afresh, no previous
  // decision: lane ids may mean other lanes). `road` must outlive the loop; not null.
  void ChangeRoad(const Road* road);

  // The decision of the last cycle, null before the first.
  const Decision* last_decision() const { return last_ ? &last_->decision : nullptr; }

 private:
  std::unique_ptr<MpdmPlanner> planner_;
  EgoLoopOptions options_;
  SceneTracker tracker_;
  std::optional<PreviousDecision> previous_;
  std::optional<EgoCycle> last_;
};

}  // namespace mpdm
