#include "mpdm/policies/mobil.h"

#include <cmath>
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
