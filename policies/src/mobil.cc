#include "mpdm/policies/mobil.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>

#include "mpdm/common/error.h"

namespace mpdm {

void Validate(const MobilParams& p) {
  CheckNonNegative(p.politeness, "politeness");
  CheckNonNegative(p.threshold, "threshold");
  CheckNonNegative(p.bias_right, "bias_right");
  if (!(std::isfinite(p.safe_braking) && p.safe_braking > 0.0)) {
    MPDM_CHECK_ARGUMENT(false, "safe_braking",
                        "must be positive and finite, got " + FormatNumber(p.safe_braking));
  }
}

MobilAccelerations MobilAccelerationsOf(const IdmParams& idm, const MobilScene& scene) {
  const double v = scene.speed;
  const auto follower_of = [&](const MobilNeighbor& f, const MobilNeighbor& leader_ahead) {
    return leader_ahead.exists
               ? IdmAcceleration(idm, f.speed, f.gap + scene.length + leader_ahead.gap,
                                 leader_ahead.speed)
               : IdmAcceleration(idm, f.speed, std::numeric_limits<double>::infinity(), f.speed);
  };
  const auto own = [&](const MobilNeighbor& leader) {
    return IdmAcceleration(
        idm, v, leader.exists ? leader.gap : std::numeric_limits<double>::infinity(), leader.speed);
  };
  MobilAccelerations acc;
  acc.self_now = own(scene.leader);
  acc.self_after = own(scene.target_leader);
  if (scene.target_follower.exists) {
    acc.new_follower_now = follower_of(scene.target_follower, scene.target_leader);
    acc.new_follower_after =
        IdmAcceleration(idm, scene.target_follower.speed, scene.target_follower.gap, v);
  }
  if (scene.follower.exists) {
    acc.old_follower_now = IdmAcceleration(idm, scene.follower.speed, scene.follower.gap, v);
    acc.old_follower_after = follower_of(scene.follower, scene.leader);
  }
  return acc;
}

MobilAccelerations WithBrakingFloor(MobilAccelerations acc, double safe_braking) {
  for (double* a : {&acc.self_now, &acc.self_after, &acc.new_follower_now, &acc.new_follower_after,
                    &acc.old_follower_now, &acc.old_follower_after}) {
    *a = std::max(*a, -safe_braking);
  }
  return acc;
}

MobilResult EvaluateMobil(const MobilParams& p, const MobilAccelerations& acc, bool to_left) {
  MobilResult result;
  result.safe = acc.new_follower_after >= -p.safe_braking && acc.self_after >= -p.safe_braking;
  const double advantage = acc.self_after - acc.self_now;
  const double others = (acc.new_follower_after - acc.new_follower_now) +
                        (acc.old_follower_after - acc.old_follower_now);
  // Keep-right: leaving the right lane must pay for the bias, returning to it is made easier.
  const double threshold = p.threshold + (to_left ? p.bias_right : -p.bias_right);
  result.incentive = advantage + p.politeness * others - threshold;
  return result;
}

}  // namespace mpdm
