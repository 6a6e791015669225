#pragma once
// Smoothing of NGSIM's noisy video-extracted positions (method documented in docs/recordings.md).
//
// Savitzky-Golay: at every sample a quadratic is fitted by least squares to the 2h+1 samples
// centred on it, and its value, first and second derivative there are returned. Near the ends the
// window slides inwards (it stays 2h+1 samples long, no longer centred), so a quadratic signal is
// reproduced exactly everywhere, derivatives included. Tracks shorter than 2h+1 samples use all
// their samples (a quadratic fit needs at least 3; shorter tracks get linear or constant fits).

#include <span>
#include <vector>

namespace mpdm {

struct SmoothedSignal {
  std::vector<double> value;  // smoothed samples
  std::vector<double> rate;   // first derivative (units per second)
  std::vector<double> rate2;  // second derivative
};

// Preconditions: dt > 0, half_window >= 1, samples finite.
SmoothedSignal SmoothSavitzkyGolay(std::span<const double> samples, double dt, int half_window);

}  // namespace mpdm
