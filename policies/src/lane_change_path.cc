#include "mpdm/policies/lane_change_path.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <ompl/base/spaces/DubinsStateSpace.h>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

namespace ob = ompl::base;

// Shortest S-curve without a straight part: two arcs of radius R shift by dd over 2 sqrt(R dd).
// A margin above that leaves a straight middle, so the shortest Dubins word is the S-curve.
constexpr double kSCurveMargin = 1.1;
// A Dubins path this much longer than the straight line to the goal is a loop or a detour: the
// goal was too close for the turning radius.
constexpr double kMaxDetour = 1.05;
constexpr double kGrowth = 1.25;
constexpr int kMaxAttempts = 40;

// OMPL states are raw allocations of the space; this frees them on every exit path.
class ScopedState {
 public:
  explicit ScopedState(const ob::DubinsStateSpace& space)
      : space_(space), state_(space.allocState()) {}
  ~ScopedState() { space_.freeState(state_); }
  ScopedState(const ScopedState&) = delete;
  ScopedState& operator=(const ScopedState&) = delete;

  ob::State* get() const { return state_; }
  ob::DubinsStateSpace::StateType* se2() const {
    return state_->as<ob::DubinsStateSpace::StateType>();
  }

 private:
  const ob::DubinsStateSpace& space_;
  ob::State* state_;
};

}  // namespace

void Validate(const LaneChangePathParams& p) {
  // Reasons are formatted only on failure: this runs for every path planned.
  const auto positive = [](double value, std::string_view name) {
    if (std::isfinite(value) && value > 0.0) return;
    MPDM_CHECK_ARGUMENT(false, name, "must be positive and finite, got " + FormatNumber(value));
  };
  positive(p.max_lateral_accel, "max_lateral_accel");
  positive(p.min_duration, "min_duration");
  if (!(std::isfinite(p.settle_length) && p.settle_length >= 0.0)) {
    MPDM_CHECK_ARGUMENT(false, "settle_length",
                        "must be non-negative and finite, got " + FormatNumber(p.settle_length));
  }
  positive(p.sample_step, "sample_step");
}

LaneChangePath PlanLaneChangePath(const Road& road, const RoadPose& pose, double speed,
                                  int target_lane, const LaneChangePathParams& params) {
  Validate(params);
  MPDM_CHECK_ARGUMENT(
      std::isfinite(pose.s) && std::isfinite(pose.d) && std::isfinite(pose.heading_rel), "pose",
      "must be finite");
  MPDM_CHECK_ARGUMENT(!std::isnan(speed), "speed", "must not be NaN");
  if (!(road.HasLane(target_lane) && road.lane(target_lane).ExistsAt(pose.s))) {
    MPDM_CHECK_ARGUMENT(false, "target_lane",
                        "lane " + std::to_string(target_lane) + " does not exist at s = " +
                            FormatNumber(pose.s) + " m on road " + road.location());
  }
  const Lane& lane = road.lane(target_lane);
  const double v = std::max(speed, 1.0);
  const double radius = v * v / params.max_lateral_accel;

  // The manoeuvre is planned in the Frenet frame (s as x, d as y), where every lane centre is a
  // horizontal line on a straight road and close to one on a gently curved road.
  ob::DubinsStateSpace space(radius);
  ScopedState start(space), goal(space), sample(space);
  start.se2()->setXY(pose.s, pose.d);
  start.se2()->setYaw(pose.heading_rel);

  const double shift0 = std::abs(lane.centre_offset(pose.s) - pose.d);
  double length =
      std::max(v * params.min_duration, kSCurveMargin * 2.0 * std::sqrt(radius * shift0));
  length = std::max(length, params.sample_step);
  double dubins_length = 0.0;
  for (int attempt = 0;; ++attempt) {
    const double s_goal = pose.s + length;
    const double d_goal = lane.centre_offset(s_goal);
    goal.se2()->setXY(s_goal, d_goal);
    goal.se2()->setYaw(0.0);
    dubins_length = space.distance(start.get(), goal.get());
    const double chord = std::hypot(length, d_goal - pose.d);
    if (dubins_length <= kMaxDetour * chord) break;
    // A vehicle already heading away from the target (an abort mid-manoeuvre) needs more room.
    if (attempt + 1 >= kMaxAttempts) {
      MPDM_CHECK_ARGUMENT(false, "pose",
                          "no lane change path without a loop found (heading_rel " +
                              FormatNumber(pose.heading_rel) + " rad)");
    }
    length *= kGrowth;
  }

  const double s_goal = goal.se2()->getX();
  const auto steps =
      static_cast<std::size_t>(std::max(1.0, std::ceil(dubins_length / params.sample_step)));
  const auto settle_steps =
      static_cast<std::size_t>(std::ceil(params.settle_length / params.sample_step));
  std::vector<Eigen::Vector2d> points;
  points.reserve(steps + 1 + settle_steps);
  bool first_time = true;
  ob::DubinsStateSpace::DubinsPath dubins;  // computed once, reused for every sample
  for (std::size_t k = 0; k <= steps; ++k) {
    const double t = static_cast<double>(k) / static_cast<double>(steps);
    space.interpolate(start.get(), goal.get(), t, first_time, dubins, sample.get());
    points.push_back(road.reference().ToCartesian({sample.se2()->getX(), sample.se2()->getY()}));
  }
  for (std::size_t k = 1; k <= settle_steps; ++k) {
    const double s =
        s_goal + params.settle_length * static_cast<double>(k) / static_cast<double>(settle_steps);
    points.push_back(road.reference().ToCartesian({s, lane.centre_offset(s)}));
  }

  return LaneChangePath{Polyline(std::move(points)), s_goal, 1.0 / radius};
}

}  // namespace mpdm
