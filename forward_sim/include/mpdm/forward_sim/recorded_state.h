#pragma once
// A recorded track point (common/recording.h: road-frame heading, smoothed derivatives) as the
// simulation's world-frame state: the one conversion the replay node, the recorded closed loop,
// the planning scenes of recordings and the demos share.

#include "mpdm/common/recording.h"
#include "mpdm/common/road.h"
#include "mpdm/forward_sim/vehicle.h"

namespace mpdm {

// Below this speed (m/s) the direction of motion is noise: the acceleration is the recorded
// one along the road and the path curvature 0.
inline constexpr double kRecordedCrawlSpeed = 0.5;

// Position as recorded; heading = the road's direction at the point's projection + the point's
// heading; speed = |v|; above kRecordedCrawlSpeed, acceleration along v and path curvature
// (v x a) / |v|^3.
VehicleState StateOf(const Road& road, const TrackPoint& p);

}  // namespace mpdm
