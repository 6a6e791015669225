#include "mpdm/planner/ego_loop.h"

#include <stdexcept>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

DecisionExecutor::DecisionExecutor(PlannerConfig config, double desired_speed)
    : config_(std::move(config)), desired_speed_(desired_speed) {
  Validate(config_);
  CheckPositive(desired_speed_, "DecisionExecutor: desired_speed");
}

DecisionExecutor::DecisionExecutor(const DecisionExecutor& o)
    : config_(o.config_),
      desired_speed_(o.desired_speed_),
      policy_(o.policy_),
      fallback_(o.fallback_),
      driver_(o.driver_ ? o.driver_->Clone() : nullptr) {}

void DecisionExecutor::Execute(const EgoPolicy& policy, bool fallback, double current_speed) {
  if (driver_ && policy == policy_ && fallback == fallback_) return;
  policy_ = policy;
  fallback_ = fallback;
  Decision d;
  d.policy = policy;
  d.fallback = fallback;
  driver_ = MakeDecisionDriver(config_, d, desired_speed_, current_speed);
}

Control DecisionExecutor::Act(const World& world, std::size_t self, double t) {
  if (!driver_) throw std::logic_error("DecisionExecutor::Act before the first Execute");
  return driver_->Act(world, self, t);
}

EgoLoop::EgoLoop(std::unique_ptr<MpdmPlanner> planner, const Road* road, EgoLoopOptions options)
    : planner_((CheckArgument(planner != nullptr && road != nullptr, "EgoLoop",
                              "planner and road must not be null"),
                std::move(planner))),
      options_((CheckPositive(options.planning_deadline_s, "EgoLoop: planning_deadline_s"),
                CheckPositive(options.desired_speed, "EgoLoop: desired_speed"), options)),
      tracker_(road, options_.tracker) {
  planner_->Init(road);
}

void EgoLoop::ChangeRoad(const Road* road) {
  tracker_.ChangeRoad(road);  // first: it refuses a null road before anything has changed
  planner_->Init(road);
  previous_.reset();
  last_.reset();
}

const EgoCycle& EgoLoop::Plan(double now, std::optional<std::string> stale) {
  if (!stale) stale = tracker_.Staleness(now);
  PlanningInput input = tracker_.Input();
  input.desired_speed = options_.desired_speed;
  input.route = options_.route;
  input.previous = previous_;
  EgoCycle cycle;
  if (stale) {
    cycle.decision = planner_->Fallback(input, *stale);
  } else {
    try {
      cycle.decision = planner_->RunOnce(input, Deadline::In(options_.planning_deadline_s));
    } catch (const std::exception& e) {
      // Input that passed the per-sample checks can still be unplannable (the ego off the road
      // at a lane's end): say so in a fallback rather than go silent.
      cycle.input_rejected = true;
      cycle.decision =
          planner_->Fallback(input, std::string("planning input rejected: ") + e.what());
    }
  }
  if (!cycle.decision.fallback) {
    previous_ = PreviousDecision{cycle.decision.policy, cycle.decision.target_lane};
  }
  last_ = std::move(cycle);  // moved, not copied: a decision holds every policy's trajectory
  return *last_;
}

}  // namespace mpdm
