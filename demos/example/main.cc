// Plans once on a hand-made scene with the installed vbin-mpdm package: a straight 3-lane road,
// the ego at 27 m/s in the middle lane 40 m behind a leader doing 18 m/s, the left lane free.
// Prints the decision and every policy's score; exit 0 when a (non-fallback) decision was made.
#include <cstdio>
#include <memory>

#include "mpdm/planner/planner.h"

namespace {

// A vehicle on `lane` at x = s, driven at constant speed for the last 2 s (20 states, 0.1 s).
mpdm::TrackedVehicle OnLane(const mpdm::Road& road, std::int64_t id, int lane, double s,
                            double speed) {
  mpdm::TrackedVehicle v;
  v.id = id;
  for (int k = 19; k >= 0; --k) {
    mpdm::VehicleState state;
    state.x = s - speed * 0.1 * k;
    state.y = road.lane(lane).centre_offset(s);
    state.speed = speed;
    v.history.push_back(state);
  }
  return v;
}

}  // namespace

int main() {
  mpdm::SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 2000;
  const mpdm::Road road = mpdm::Road::FromSpec(spec);
  mpdm::PlanningInput input;
  input.ego = OnLane(road, 0, 2, 100, 27);
  input.vehicles = {OnLane(road, 1, 2, 140, 18), OnLane(road, 2, 3, 90, 25)};
  input.desired_speed = 29;

  mpdm::MpdmPlanner planner(mpdm::PlannerConfig{}, mpdm::MakeConstantVelocityPredictor());
  planner.Init(&road);
  const mpdm::Decision d = planner.RunOnce(input);

  std::printf("decision %s -> lane %d%s, %.1f ms\n", mpdm::ToString(d.policy).c_str(),
              d.target_lane, d.fallback ? " [FALLBACK]" : "", 1e3 * d.planning_seconds);
  std::printf("%-15s %5s %8s %8s %8s %6s\n", "policy", "lane", "score", "expected", "CVaR",
              "P(col)");
  for (const mpdm::PolicyEvaluation& e : d.evaluations) {
    std::printf("%-15s %5d %8.3f %8.3f %8.3f %6.3f%s\n", mpdm::ToString(e.policy).c_str(),
                e.target_lane, e.score, e.expected, e.cvar, e.collision_probability,
                e.policy == d.policy ? "  <- chosen" : "");
  }
  return d.fallback || d.evaluations.empty() ? 1 : 0;
}
