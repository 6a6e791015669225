#pragma once
// NGSIM records feet, ft/s and ms; everything inside the project is SI (m, m/s, s, rad).

namespace mpdm {

inline constexpr double kFeetToMeters = 0.3048;
inline constexpr double kMetersToFeet = 1.0 / kFeetToMeters;
// The one frame period: NGSIM's 10 Hz, highD resampled to it (highd.h), the simulation step, the
// planning cycle and the prediction's history spacing.
inline constexpr double kFrameSeconds = 0.1;
inline constexpr double kMphToMetersPerSecond = 0.44704;

}  // namespace mpdm
