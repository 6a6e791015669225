#pragma once
// The recorded future as a behaviour predictor: every vehicle gets its next recorded maneuver with
// probability 1 (LCL / LCR when its centre next crosses into the left / right lane within the
// horizon, LK otherwise). Meaningful only in closed loops on recordings whose other vehicles
// change lanes when they did (log and reactive agents): the bound of what prediction can give
// the planner. A vehicle the recording does not hold at the current frame (the ego, a vehicle not
// yet or no longer recorded) and a change towards a lane that does not exist get LK.

#include <cstdint>
#include <memory>
#include <vector>

#include "mpdm/common/recording.h"
#include "mpdm/prediction/behavior_predictor.h"

namespace mpdm {

// `recording` must outlive the predictor; `crossings` as FindLaneCrossings gives them; `frame` is
// the recording's current frame, which the caller advances (the predictor reads it on every
// Predict). Throws std::invalid_argument for a null frame, a crossing of an unknown track or a
// non-positive horizon.
std::unique_ptr<BehaviorPredictor> MakeOraclePredictor(const Recording& recording,
                                                       std::vector<LaneCrossing> crossings,
                                                       std::shared_ptr<const std::int32_t> frame,
                                                       double horizon_s);

}  // namespace mpdm
