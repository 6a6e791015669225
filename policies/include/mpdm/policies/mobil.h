#pragma once
// MOBIL (Kesting, Treiber, Helbing 2007): "minimising overall braking induced by lane changes",
// the lane-change decision of simulated drivers.

#include <limits>

#include "mpdm/policies/idm.h"

namespace mpdm {

struct MobilParams {
  double politeness = 0.3;    // p: weight of the others' advantage
  double threshold = 0.2;     // delta a_th, m/s^2
  double bias_right = 0.1;    // delta a_bias, m/s^2: keep-right (European) or 0
  double safe_braking = 4.0;  // b_safe, m/s^2: the new follower may not have to brake harder
};

void Validate(const MobilParams& p);

// IDM accelerations (m/s^2) of the three vehicles MOBIL weighs, before and after the change.
struct MobilAccelerations {
  double self_now = 0, self_after = 0;
  double new_follower_now = 0, new_follower_after = 0;  // 0, 0 when there is none
  double old_follower_now = 0, old_follower_after = 0;
};

// A neighbour of the deciding vehicle: the bumper gap between the two along the road (m) and its
// speed (m/s).
struct MobilNeighbor {
  bool exists = false;
  double gap = std::numeric_limits<double>::infinity();
  double speed = 0;
};

// What MOBIL looks at: the deciding vehicle and its nearest neighbours ahead and behind in its
// lane and in the lane it weighs.
struct MobilScene {
  double speed = 0, length = 0;
  MobilNeighbor leader, follower;
  MobilNeighbor target_leader, target_follower;
};

// The accelerations of MobilAccelerations by IDM, the others judged with the decider's own
// parameters (it cannot know theirs). A follower's leader is the decider where it is its leader,
// else the decider's leader in that lane (gap across the decider's length), else none. The
// traffic generator decides with this, and the calibration reads real traffic with it.
MobilAccelerations MobilAccelerationsOf(const IdmParams& idm, const MobilScene& scene);

// The accelerations with every braking harder than safe_braking counted as safe_braking. The
// discrete lane choice (DriverPopulation::change_choice_scale) weighs how much a lane is wanted
// by these: how hard its gap is to take at this moment is gap acceptance's business (it waits for
// the gap), and a vehicle alongside would otherwise weigh as -9 b.
MobilAccelerations WithBrakingFloor(MobilAccelerations acc, double safe_braking);

struct MobilResult {
  bool safe = false;     // new_follower_after >= -safe_braking and self_after >= -safe_braking
  double incentive = 0;  // left side of the incentive criterion minus the threshold (and bias)
  bool change() const { return safe && incentive > 0; }
};

// Incentive: self_after - self_now + p [(new_after - new_now) + (old_after - old_now)]
//            > threshold (+ bias_right for a change to the left, - bias_right to the right).
MobilResult EvaluateMobil(const MobilParams& p, const MobilAccelerations& acc, bool to_left);

}  // namespace mpdm
