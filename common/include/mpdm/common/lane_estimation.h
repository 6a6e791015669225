#pragma once
// Lane geometry estimated from recorded trajectories (NGSIM lanes are neither exactly 12 ft wide
// nor straight in Local_X; they drift along the section).
//
// Method (docs/recordings.md):
//  1. Only steady samples count (lateral speed below max_lateral_speed): a vehicle in the middle
//     of a lane change says nothing about where a lane centre is, and the NGSIM pieces here are
//     heavily biased toward lane changers.
//  2. With Lane_ID in the file, samples are grouped by it. Without it, a kernel density
//     (Gaussian, kernel_m) of the lateral position is taken; at a known site the main lanes are the
//     regular lattice c1 + k w (k < main lanes, w in 3.2..4.2 m) that collects the most density,
//     and a further lattice slot holding samples is the site's next lane (US-101: auxiliary);
//     at an unknown site the lanes are the density peaks, left to right.
//  3. Along the road in bins of bin_m, a lane's centre is the median of the samples within 0.35 w
//     of its nominal centre; bins with fewer than min_samples_per_bin samples are interpolated
//     between resolved bins (held at the ends); a 3-bin running median smooths the result.
//     Main lanes of a known site without enough samples keep their lattice position.
//  4. Widths are the spacing to the neighbouring centres; a ramp's extent in s is where it has
//     samples. Lane kinds follow the site's profile (US-101: 1-5 main, 6 auxiliary, 7 on-ramp,
//     8 off-ramp; I-80: 1-6 main, 7 on-ramp); unknown sites: all main.

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "mpdm/common/road.h"

namespace mpdm {

struct LocationProfile {
  std::string name;    // as in NGSIM's Location column, lower case
  int main_lanes = 0;  // lanes 1..main_lanes are main lanes
  std::vector<std::pair<int, LaneKind>> other_lanes;
};

// Known NGSIM freeway sites ("us-101", "i-80"), also under the "-sim" suffix the traffic
// generator gives its imitations of them, and the generator's "highd-sim"; nullptr for others.
const LocationProfile* FindLocationProfile(const std::string& location);

// One observed vehicle centre in the road frame (x along, y left), with the file's Lane_ID
// (0 when the file has none).
struct LaneSample {
  double x = 0, y = 0;
  double v_lat = 0;  // m/s, to leave out samples in the middle of a lane change
  int lane_id = 0;
};

struct LaneEstimationOptions {
  double bin_m = 30.0;
  double kernel_m = 0.3;
  int min_samples_per_bin = 60;     // 6 s of samples: two or three vehicles
  double max_lateral_speed = 0.25;  // m/s
};

// Throws InputError ("LOCATION: ...") when no lane can be found (e.g. no samples).
Road EstimateRoad(const std::string& location, std::span<const LaneSample> samples,
                  const LaneEstimationOptions& options = {});

}  // namespace mpdm
