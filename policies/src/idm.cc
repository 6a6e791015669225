#include "mpdm/policies/idm.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

// The overlap response treats the gap as this many metres (see idm.h).
constexpr double kOverlapGap = 0.1;
constexpr double kOverlapBrakingBound = 9.0;  // in units of b

// (v/v0)^delta runs for every vehicle in every rollout step; std::pow costs several times a
// couple of multiplications, and delta = 4 is what practically everyone uses.
double RatioPower(double ratio, double delta) {
  if (delta == 4.0) {
    const double r2 = ratio * ratio;
    return r2 * r2;
  }
  if (delta == 2.0) return ratio * ratio;
  if (delta == 1.0) return ratio;
  return std::pow(ratio, delta);
}

}  // namespace

void Validate(const IdmParams& p) {
  CheckPositive(p.v0, "v0");
  CheckPositive(p.T, "T");
  CheckPositive(p.s0, "s0");
  CheckPositive(p.a, "a");
  CheckPositive(p.b, "b");
  CheckPositive(p.delta, "delta");
}

double IdmAcceleration(const IdmParams& p, double v, double gap, double v_lead) {
  const double free_term = 1.0 - RatioPower(v / p.v0, p.delta);
  if (gap == std::numeric_limits<double>::infinity()) return p.a * free_term;
  const double dv = v - v_lead;
  const double s_star = p.s0 + std::max(0.0, v * p.T + v * dv / (2.0 * std::sqrt(p.a * p.b)));
  if (gap <= 0.0) {
    const double ratio = s_star / kOverlapGap;
    return std::max(-kOverlapBrakingBound * p.b, -p.b * ratio * ratio);
  }
  const double ratio = s_star / gap;
  return p.a * (free_term - ratio * ratio);
}

double AccAcceleration(const IdmParams& p, double v, double gap, double v_lead, double a_lead,
                       double coolness) {
  const double a_idm = IdmAcceleration(p, v, gap, v_lead);
  if (coolness <= 0.0 || !std::isfinite(gap) || gap <= 0.0) return a_idm;
  const double a_l = std::min(a_lead, p.a);
  const double dv = v - v_lead;
  double a_cah;
  const double denominator = v_lead * v_lead - 2.0 * gap * a_l;
  if (v_lead * dv <= -2.0 * gap * a_l && denominator > 1e-9) {
    a_cah = v * v * a_l / denominator;
  } else {
    a_cah = a_l - (dv > 0.0 ? dv * dv / (2.0 * gap) : 0.0);
  }
  if (a_idm >= a_cah) return a_idm;
  return (1.0 - coolness) * a_idm + coolness * (a_cah + p.b * std::tanh((a_idm - a_cah) / p.b));
}

double IdmEquilibriumGap(const IdmParams& p, double v) {
  if (!(std::isfinite(v) && v >= 0.0 && v < p.v0)) {
    MPDM_CHECK_ARGUMENT(
        false, "v", "must lie in [0, v0 = " + FormatNumber(p.v0) + ") m/s, got " + FormatNumber(v));
  }
  return (p.s0 + v * p.T) / std::sqrt(1.0 - RatioPower(v / p.v0, p.delta));
}

}  // namespace mpdm
