#pragma once
// NGSIM records feet, ft/s and ms; everything inside the project is SI (m, m/s, s, rad).

namespace mpdm {

inline constexpr double kFeetToMeters = 0.3048;
inline constexpr double kMetersToFeet = 1.0 / kFeetToMeters;
inline constexpr double kNgsimFrameSeconds = 0.1;  // NGSIM's 10 Hz
inline constexpr double kMphToMetersPerSecond = 0.44704;

}  // namespace mpdm
