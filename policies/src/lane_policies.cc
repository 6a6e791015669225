#include "mpdm/policies/lane_policies.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// IDM divides by v0: the decelerate variant of a slow driver still wants to creep forward.
constexpr double kMinDesiredSpeed = 0.1;  // m/s
// A lane change (or its abort) is over when the vehicle is this close to the lane centre and
// this close to parallel to it; lane keeping removes what is left.
constexpr double kCentredOffset = 0.2;    // m
constexpr double kCentredHeading = 0.02;  // rad

// Nested parameter structs name their fields without the parent; the prefix makes "idm.v0" out
// of "v0" so the message points at the right struct.
template <typename Params>
void ValidateNested(const Params& p, std::string_view prefix) {
  try {
    Validate(p);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(prefix) + "." + e.what());
  }
}

double DesiredSpeed(const PolicyParams& p, SpeedVariant variant) {
  switch (variant) {
    case SpeedVariant::kKeep:
      return p.idm.v0;
    case SpeedVariant::kAccelerate:
      return p.idm.v0 + p.speed_delta;
    case SpeedVariant::kDecelerate:
      return std::max(p.idm.v0 - p.speed_delta, kMinDesiredSpeed);
  }
  return p.idm.v0;
}

IdmParams VariantIdm(const PolicyParams& p, SpeedVariant variant) {
  IdmParams idm = p.idm;
  idm.v0 = DesiredSpeed(p, variant);
  return idm;
}

// The lane a policy adopts when it first sees its vehicle: the lane holding the centre, else
// (off the lanes, e.g. on the shoulder) the lane with the nearest centre, preferring lanes that
// exist at s. 0 on a road without lanes.
int InitialLane(const Road& road, const RoadPose& pose) {
  if (pose.lane_id != 0 && road.HasLane(pose.lane_id)) return pose.lane_id;
  int best = 0;
  bool best_exists = false;
  double best_gap = kInf;
  for (const Lane& lane : road.lanes()) {
    const bool exists = lane.ExistsAt(pose.s);
    const double gap = std::abs(pose.d - lane.centre_offset(pose.s));
    if ((exists && !best_exists) || (exists == best_exists && gap < best_gap)) {
      best = lane.id;
      best_exists = exists;
      best_gap = gap;
    }
  }
  return best;
}

// Centred in `lane`, or in it and past the end of the path: beyond its end a path continues as a
// straight line, which on a curved road would lead off the lane, so lane keeping takes over.
bool Arrived(const RoadPose& pose, int lane, const LaneChangePath& path,
             const LaneChangePathParams& params) {
  if (pose.lane_id != lane) return false;
  return (std::abs(pose.d_centre) < kCentredOffset &&
          std::abs(pose.heading_rel) < kCentredHeading) ||
         pose.s > path.s_end + params.settle_length;
}

double LeaderAcceleration(const World& world, std::size_t self, int lane, const IdmParams& p,
                          double coolness) {
  const Neighbor leader = world.Leader(self, lane);
  const double v = world.vehicle(self).state.speed;
  if (!leader.exists()) return IdmAcceleration(p, v, kInf, 0.0);
  const double a_lead = world.vehicle(static_cast<std::size_t>(leader.index)).state.accel;
  return AccAcceleration(p, v, leader.gap, leader.speed, a_lead, coolness);
}

// IDM on every lane the vehicle is bound by: `lane` (kept or origin), optionally a second one
// (the target of a lane change), and whatever lanes its footprint currently occupies.
double BoundAcceleration(const World& world, std::size_t self, int lane, int second,
                         const IdmParams& p, double coolness) {
  const RoadPose& pose = world.vehicle(self).pose;
  double accel = LeaderAcceleration(world, self, lane, p, coolness);
  const int others[] = {second, pose.lane_id, pose.other_lane_id};
  for (std::size_t k = 0; k < std::size(others); ++k) {
    const int other = others[k];
    if (other == 0 || other == lane) continue;
    bool seen = false;
    for (std::size_t j = 0; j < k; ++j) seen = seen || others[j] == other;
    if (!seen) accel = std::min(accel, LeaderAcceleration(world, self, other, p, coolness));
  }
  return accel;
}

// Pure pursuit on a lane centre without building its polyline: the target point is evaluated
// directly on the reference line. Look-ahead is measured along the reference, which on a curved
// road differs from arc length along the centre by the factor (1 - kappa d); the curvature law
// uses the true distance to the target, so only the effective look-ahead changes, slightly.
double LaneCentreCurvature(const Road& road, int lane_id, const World::Vehicle& v,
                           const PurePursuitParams& pp) {
  if (lane_id == 0) return 0.0;
  const Lane& lane = road.lane(lane_id);
  const double s = v.pose.s + LookaheadDistance(pp, v.state.speed);
  return PurePursuitCurvatureTo(v.state, road.reference().ToCartesian({s, lane.centre_offset(s)}));
}

Control LaneKeepControl(const World& world, std::size_t self, int lane, const IdmParams& idm,
                        const PurePursuitParams& pp, double coolness) {
  const World::Vehicle& v = world.vehicle(self);
  Control control;
  control.accel = lane == 0 ? IdmAcceleration(idm, v.state.speed, kInf, 0.0)
                            : BoundAcceleration(world, self, lane, 0, idm, coolness);
  control.curvature = LaneCentreCurvature(world.road(), lane, v, pp);
  return control;
}

// Pure pursuit turns harder than the path where the vehicle lags behind it (the curvature rate is
// limited; at low speed the S-curve is short and tight), so the lateral acceleration the path was
// planned for is enforced on the command as well. It bounds the manoeuvre, not the road: the
// lane's own bend is followed whatever it demands.
double ManoeuvreCurvature(const Road& road, const World::Vehicle& v, double pursuit,
                          double max_lateral_accel) {
  const double kappa_ref = road.reference().CurvatureAt(v.pose.s);
  const double kappa_lane = kappa_ref / (1.0 - kappa_ref * v.pose.d);
  const double speed = std::max(v.state.speed, 1.0);
  const double margin = max_lateral_accel / (speed * speed);
  return std::clamp(pursuit, kappa_lane - margin, kappa_lane + margin);
}

std::optional<int> Adjacent(const Road& road, int lane, double s, LateralIntent direction) {
  if (lane == 0 || !road.HasLane(lane) || !road.lane(lane).ExistsAt(s)) return std::nullopt;
  return direction == LateralIntent::kLeft ? road.LeftOf(lane, s) : road.RightOf(lane, s);
}

// The new follower behind the changing vehicle `self`. Its own parameters are unknown: it is
// assumed to drive like the nominal IDM.
double FollowerCost(const World& world, std::size_t self, const Neighbor& follower,
                    const PolicyParams& params) {
  const World::Vehicle& v = world.vehicle(self);
  return LaneChangeCost(params.idm, follower.speed, follower.gap, v.pose.v_long, v.state.accel,
                        params.gap_coolness);
}

// Gap acceptance in `target` at the vehicle's s: no overlap, bumper gaps of at least
// min_lead_gap / min_lag_gap, and neither the vehicle behind its new leader nor the new follower
// behind it would brake harder than safe_braking.
bool GapAcceptable(const World& world, std::size_t self, int target, const IdmParams& idm,
                   const PolicyParams& params) {
  const World::Vehicle& v = world.vehicle(self);
  const double half_length = 0.5 * v.shape.length;
  const int exclude = static_cast<int>(self);
  const Neighbor leader = world.LeaderAt(target, v.pose.s, half_length, exclude);
  const Neighbor follower = world.FollowerAt(target, v.pose.s, half_length, exclude);
  if ((leader.exists() && leader.gap < 0.0) || (follower.exists() && follower.gap < 0.0)) {
    return false;
  }
  // Human gap acceptance: the driver's own minimum lead and lag gaps.
  if ((leader.exists() && leader.gap < params.min_lead_gap) ||
      (follower.exists() && follower.gap < params.min_lag_gap)) {
    return false;
  }
  if (leader.exists() &&
      LaneChangeCost(idm, v.state.speed, leader.gap, leader.speed,
                     world.vehicle(static_cast<std::size_t>(leader.index)).state.accel,
                     params.gap_coolness) < -params.safe_braking) {
    return false;
  }
  return !follower.exists() || FollowerCost(world, self, follower, params) >= -params.safe_braking;
}

// Abort while the centre is still in the origin lane: the target gap has closed (an overlap, or
// the new follower would have to brake harder than abort_braking) or the target lane has ended.
// Without the origin lane to return to (it ended, as an on-ramp does) the change goes on.
bool MustAbort(const World& world, std::size_t self, int origin, int target,
               const PolicyParams& params) {
  const World::Vehicle& v = world.vehicle(self);
  const Road& road = world.road();
  if (v.pose.lane_id == target || !road.lane(origin).ExistsAt(v.pose.s)) return false;
  if (!road.lane(target).ExistsAt(v.pose.s)) return true;
  const Neighbor leader = world.Leader(self, target);
  if (leader.exists() && leader.gap < 0.0) return true;
  const Neighbor follower = world.Follower(self, target);
  if (!follower.exists()) return false;
  return follower.gap < 0.0 || FollowerCost(world, self, follower, params) < -params.abort_braking;
}

}  // namespace

const char* ToString(LateralIntent intent) {
  switch (intent) {
    case LateralIntent::kKeep:
      return "keep";
    case LateralIntent::kLeft:
      return "left";
    case LateralIntent::kRight:
      return "right";
  }
  return "unknown";
}

const char* ToString(SpeedVariant variant) {
  switch (variant) {
    case SpeedVariant::kKeep:
      return "keep";
    case SpeedVariant::kAccelerate:
      return "accelerate";
    case SpeedVariant::kDecelerate:
      return "decelerate";
  }
  return "unknown";
}

void Validate(const PolicyParams& p) {
  ValidateNested(p.idm, "idm");
  ValidateNested(p.pure_pursuit, "pure_pursuit");
  ValidateNested(p.path, "path");
  // Reasons are formatted only on failure: policies are constructed per planning cycle.
  if (!(std::isfinite(p.speed_delta) && p.speed_delta >= 0.0)) {
    MPDM_CHECK_ARGUMENT(false, "speed_delta",
                        "must be non-negative and finite, got " + FormatNumber(p.speed_delta));
  }
  if (!(p.acc_coolness >= 0.0 && p.acc_coolness <= 1.0)) {
    MPDM_CHECK_ARGUMENT(false, "acc_coolness",
                        "must be in [0, 1], got " + FormatNumber(p.acc_coolness));
  }
  if (!(p.gap_coolness >= 0.0 && p.gap_coolness <= 1.0)) {
    MPDM_CHECK_ARGUMENT(false, "gap_coolness",
                        "must be in [0, 1], got " + FormatNumber(p.gap_coolness));
  }
  if (!(std::isfinite(p.safe_braking) && p.safe_braking > 0.0)) {
    MPDM_CHECK_ARGUMENT(false, "safe_braking",
                        "must be positive and finite, got " + FormatNumber(p.safe_braking));
  }
  // Below safe_braking a change would abort the moment it was accepted.
  if (!(std::isfinite(p.abort_braking) && p.abort_braking >= p.safe_braking)) {
    MPDM_CHECK_ARGUMENT(false, "abort_braking",
                        "must be finite and at least safe_braking (" +
                            FormatNumber(p.safe_braking) + " m/s^2), got " +
                            FormatNumber(p.abort_braking));
  }
}

double IdmAccelerationInLane(const World& world, std::size_t self, int lane, const IdmParams& p) {
  return LeaderAcceleration(world, self, lane, p, 0.0);
}

// ---------------------------------------------------------------------------------------------

LaneKeepPolicy::LaneKeepPolicy(const PolicyParams& params, SpeedVariant variant)
    : params_(params), variant_(variant) {
  Validate(params_);
}

Control LaneKeepPolicy::Act(const World& world, std::size_t self, double /*t*/) {
  if (lane_ == 0) lane_ = InitialLane(world.road(), world.vehicle(self).pose);
  return LaneKeepControl(world, self, lane_, VariantIdm(params_, variant_), params_.pure_pursuit,
                         params_.acc_coolness);
}

std::unique_ptr<Driver> LaneKeepPolicy::Clone() const {
  return std::make_unique<LaneKeepPolicy>(*this);
}

std::string LaneKeepPolicy::name() const { return std::string("LK-") + ToString(variant_); }

// ---------------------------------------------------------------------------------------------

LaneChangePolicy::LaneChangePolicy(const PolicyParams& params, LateralIntent direction,
                                   SpeedVariant variant)
    : params_(params), direction_(direction), variant_(variant) {
  Validate(params_);
  MPDM_CHECK_ARGUMENT(direction == LateralIntent::kLeft || direction == LateralIntent::kRight,
                      "direction", "a lane change goes left or right");
}

Control LaneChangePolicy::Act(const World& world, std::size_t self, double /*t*/) {
  const Road& road = world.road();
  const World::Vehicle& v = world.vehicle(self);
  const RoadPose& pose = v.pose;
  const IdmParams idm = VariantIdm(params_, variant_);
  if (origin_ == 0) origin_ = InitialLane(road, pose);

  if (phase_ == LaneChangePhase::kWaiting) {
    // Re-read every step: a target lane may begin further on (an auxiliary lane, an off-ramp).
    target_ = Adjacent(road, origin_, pose.s, direction_).value_or(0);
    if (target_ == 0 || !GapAcceptable(world, self, target_, idm, params_)) {
      return LaneKeepControl(world, self, origin_, idm, params_.pure_pursuit, params_.acc_coolness);
    }
    path_ = std::make_shared<const LaneChangePath>(
        PlanLaneChangePath(road, pose, v.state.speed, target_, params_.path));
    phase_ = LaneChangePhase::kChanging;
  }

  if (phase_ == LaneChangePhase::kChanging) {
    if (Arrived(pose, target_, *path_, params_.path)) {
      phase_ = LaneChangePhase::kDone;
    } else if (MustAbort(world, self, origin_, target_, params_)) {
      path_ = std::make_shared<const LaneChangePath>(
          PlanLaneChangePath(road, pose, v.state.speed, origin_, params_.path));
      phase_ = LaneChangePhase::kAborting;
    }
  } else if (phase_ == LaneChangePhase::kAborting && Arrived(pose, origin_, *path_, params_.path)) {
    // Back where it started: wait for the next acceptable gap, as a driver who aborted would.
    phase_ = LaneChangePhase::kWaiting;
    path_.reset();
    return LaneKeepControl(world, self, origin_, idm, params_.pure_pursuit, params_.acc_coolness);
  }

  if (phase_ == LaneChangePhase::kDone) {
    return LaneKeepControl(world, self, target_, idm, params_.pure_pursuit, params_.acc_coolness);
  }
  // kChanging or kAborting: follow the path. The leader in the lane being left binds until the
  // centre has left it; after that only lanes the footprint still touches do.
  const int destination = phase_ == LaneChangePhase::kChanging ? target_ : origin_;
  const int departure = phase_ == LaneChangePhase::kChanging ? origin_ : target_;
  Control control;
  control.accel =
      BoundAcceleration(world, self, destination, pose.lane_id == departure ? departure : 0, idm,
                        params_.acc_coolness);
  control.curvature = ManoeuvreCurvature(
      road, v,
      PurePursuitCurvature(v.state, path_->path,
                           LookaheadDistance(params_.pure_pursuit, v.state.speed)),
      params_.path.max_lateral_accel);
  return control;
}

std::unique_ptr<Driver> LaneChangePolicy::Clone() const {
  return std::make_unique<LaneChangePolicy>(*this);
}

std::string LaneChangePolicy::name() const {
  return std::string(direction_ == LateralIntent::kLeft ? "LCL-" : "LCR-") + ToString(variant_);
}

// ---------------------------------------------------------------------------------------------

double LaneChangeCost(const IdmParams& p, double v, double gap, double v_lead, double a_lead,
                      double coolness) {
  return coolness > 0.0 ? AccAcceleration(p, v, gap, v_lead, a_lead, coolness)
                        : IdmAcceleration(p, v, gap, v_lead);
}

std::unique_ptr<Driver> MakePolicy(LateralIntent intent, SpeedVariant variant,
                                   const PolicyParams& params) {
  if (intent == LateralIntent::kKeep) return std::make_unique<LaneKeepPolicy>(params, variant);
  return std::make_unique<LaneChangePolicy>(params, intent, variant);
}

}  // namespace mpdm
