#pragma once
// The closed-loop policies that act on any vehicle (ego or neighbour): the same objects drive the
// MPDM rollouts, the generated traffic and the closed-loop evaluation.
//
//   lane keep      IDM on the leader in the lane (and in a lane its footprint reaches into),
//                  pure pursuit on the lane centre.
//   lane change    waits, lane keeping, until the gap in the target lane is safe (the new
//                  follower would not brake harder than safe_braking, the vehicle itself would
//                  not either, both estimated with IDM or the ACC blend: gap_coolness); then
//                  follows a curvature-bounded path into the target lane while IDM watches the
//                  leaders of both lanes; aborts back to the origin lane when the target gap closes
//                  before the centre has crossed the dividing line; ends as lane keeping in the
//                  target lane.
// Each comes in three speed variants: keep v0, accelerate (v0 + speed_delta) and decelerate
// (v0 - speed_delta).

#include <memory>
#include <string>

#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/idm.h"
#include "mpdm/policies/lane_change_path.h"
#include "mpdm/policies/pure_pursuit.h"

namespace mpdm {

enum class LateralIntent { kKeep, kLeft, kRight };
enum class SpeedVariant { kKeep, kAccelerate, kDecelerate };
const char* ToString(LateralIntent intent);
const char* ToString(SpeedVariant variant);

struct PolicyParams {
  IdmParams idm;
  PurePursuitParams pure_pursuit;
  LaneChangePathParams path;
  double speed_delta = 3.0;    // m/s added to / taken from v0 by the speed variants
  double safe_braking = 4.0;   // m/s^2: gap acceptance (MOBIL's b_safe)
  double abort_braking = 6.0;  // m/s^2: abort when the new follower would need more than this
  // Human gap acceptance on top of the braking criterion: the bumper gaps to the target lane's
  // leader and follower must be at least these (m) for the change to start.
  double min_lead_gap = 0.0;
  double min_lag_gap = 0.0;
  // Following a leader: plain IDM (0) or the ACC model's IDM + CAH blend with this coolness
  // (idm.h AccAcceleration; 0.99 in Kesting et al.). Gap acceptance stays plain IDM (MOBIL's).
  double acc_coolness = 0.0;
  // The braking a lane change costs, as gap acceptance (safe_braking) and abort (abort_braking)
  // estimate it: plain IDM (0, MOBIL's) or the ACC blend with this coolness, given the
  // accelerations of the vehicles involved. The traffic generator's drivers judge with the model
  // they follow with (0.99); the planner's rollouts keep MOBIL's.
  double gap_coolness = 0.0;
};

void Validate(const PolicyParams& p);

enum class LaneChangePhase { kWaiting, kChanging, kAborting, kDone };

class LaneKeepPolicy : public Driver {
 public:
  LaneKeepPolicy(const PolicyParams& params, SpeedVariant variant);
  Control Act(const World& world, std::size_t self, double t) override;
  std::unique_ptr<Driver> Clone() const override;
  std::string name() const override;

 private:
  PolicyParams params_;
  SpeedVariant variant_;
  int lane_ = 0;  // lane being kept (the lane of the centre at the first Act)
};

class LaneChangePolicy : public Driver {
 public:
  // Precondition: direction is kLeft or kRight.
  LaneChangePolicy(const PolicyParams& params, LateralIntent direction, SpeedVariant variant);
  Control Act(const World& world, std::size_t self, double t) override;
  std::unique_ptr<Driver> Clone() const override;
  std::string name() const override;

  LaneChangePhase phase() const { return phase_; }
  int origin_lane() const { return origin_; }
  int target_lane() const { return target_; }

 private:
  PolicyParams params_;
  LateralIntent direction_;
  SpeedVariant variant_;
  LaneChangePhase phase_ = LaneChangePhase::kWaiting;
  int origin_ = 0, target_ = 0;
  std::shared_ptr<const LaneChangePath> path_;  // shared by clones: immutable once planned
};

std::unique_ptr<Driver> MakePolicy(LateralIntent intent, SpeedVariant variant,
                                   const PolicyParams& params);

// The acceleration of a vehicle at speed v behind a leader `gap` ahead (speed v_lead, accelerating
// at a_lead) as lane-change decisions estimate it: IDM for coolness 0, else the ACC blend with
// that coolness (PolicyParams::gap_coolness). Shared by the policy's gap acceptance and abort and
// by the traffic generator's drivers, which judge neighbours the policy does not see the same way.
double LaneChangeCost(const IdmParams& p, double v, double gap, double v_lead, double a_lead,
                      double coolness);

// The IDM acceleration of vehicle `self` behind the nearest leader in `lane` (virtual leader when
// none) with desired speed v0; shared by the policies and by MOBIL evaluations.
double IdmAccelerationInLane(const World& world, std::size_t self, int lane, const IdmParams& p);

}  // namespace mpdm
