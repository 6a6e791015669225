#pragma once
// Reference paths for lane changes: curvature-bounded curves from the vehicle's pose into the
// centre of an adjacent lane, built with OMPL's Dubins state space in the road's Frenet frame
// (s, d) and mapped onto the road. The turning radius follows from speed and a lateral
// acceleration limit, R = v^2 / a_lat, so the path can be driven at that speed.

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/world.h"

namespace mpdm {

struct LaneChangePathParams {
  double max_lateral_accel = 1.0;  // m/s^2 over the manoeuvre (comfortable; NGSIM ~0.5-1.5)
  double min_duration = 3.0;       // s: the longitudinal length is at least v * min_duration
  double settle_length = 30.0;     // m of target-lane centre appended after the manoeuvre
  double sample_step = 1.0;        // m between polyline points
};

void Validate(const LaneChangePathParams& p);

struct LaneChangePath {
  Polyline path;             // Cartesian, from the vehicle's position to the target lane centre
  double s_end = 0;          // road s where the vehicle is centred in the target lane
  double max_curvature = 0;  // 1/m along the manoeuvre (bounded by 1/R)
};

// Precondition: target_lane exists at pose.s (std::invalid_argument otherwise). `speed` below
// 1 m/s is taken as 1 m/s.
LaneChangePath PlanLaneChangePath(const Road& road, const RoadPose& pose, double speed,
                                  int target_lane, const LaneChangePathParams& params = {});

}  // namespace mpdm
