#include "mpdm/policies/pure_pursuit.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <string_view>

#include "mpdm/common/error.h"

namespace mpdm {

void Validate(const PurePursuitParams& p) {
  CheckPositive(p.lookahead_time, "lookahead_time");
  CheckPositive(p.min_lookahead, "min_lookahead");
  CheckPositive(p.max_lookahead, "max_lookahead");
  if (!(p.max_lookahead >= p.min_lookahead)) {
    MPDM_CHECK_ARGUMENT(false, "max_lookahead",
                        "must be at least min_lookahead (" + FormatNumber(p.min_lookahead) +
                            " m), got " + FormatNumber(p.max_lookahead));
  }
}

double LookaheadDistance(const PurePursuitParams& p, double speed) {
  // std::clamp of NaN is NaN; a bad speed still gets a usable look-ahead.
  const double raw = std::isfinite(speed) ? std::max(speed, 0.0) * p.lookahead_time : 0.0;
  return std::clamp(raw, p.min_lookahead, p.max_lookahead);
}

double PurePursuitCurvatureTo(const VehicleState& state, const Eigen::Vector2d& target) {
  const double dx = target.x() - state.x;
  const double dy = target.y() - state.y;
  const double distance2 = dx * dx + dy * dy;
  if (!(distance2 > 1e-12)) return 0.0;
  // 2 sin(alpha) / L = 2 y_vehicle / L^2, y_vehicle the target's lateral offset in the vehicle
  // frame; no trigonometry of alpha needed.
  const double lateral = -std::sin(state.heading) * dx + std::cos(state.heading) * dy;
  return 2.0 * lateral / distance2;
}

double PurePursuitCurvature(const VehicleState& state, const Polyline& path, double lookahead) {
  const FrenetPoint f = path.Project(Eigen::Vector2d(state.x, state.y));
  return PurePursuitCurvatureTo(state, path.PointAt(f.s + lookahead));
}

}  // namespace mpdm
