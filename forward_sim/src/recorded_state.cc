#include "mpdm/forward_sim/recorded_state.h"

#include <cmath>

namespace mpdm {

VehicleState StateOf(const Road& road, const TrackPoint& p) {
  VehicleState s;
  s.x = p.x;
  s.y = p.y;
  const double speed = std::hypot(p.vx, p.vy);
  s.speed = speed;
  const double s_ref = road.reference().Project({p.x, p.y}).s;
  s.heading = WrapAngle(road.reference().HeadingAt(s_ref) + p.heading);
  if (speed > kRecordedCrawlSpeed) {
    s.accel = (p.ax * p.vx + p.ay * p.vy) / speed;
    s.curvature = (p.vx * p.ay - p.vy * p.ax) / (speed * speed * speed);
  } else {
    s.accel = p.ax;
  }
  return s;
}

}  // namespace mpdm
