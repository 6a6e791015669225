#pragma once
// Generated traffic recorded as highD records real traffic (common/highd.h): a release-format
// recording at the shared copy's 5 Hz, with positions, sizes, velocities and accelerations to the
// release's 0.01, velocities carrying the population's tracking error, read back through highD's
// own reader. Models trained on it then see generated and real traffic through one reading: the
// 10 Hz frames between the 5 Hz measurements are the reader's interpolation in both, and the
// velocities differ from the positions' differences as the real files' do.
//
// What is written, per vehicle and 10 Hz frame f of the generated table with f odd (file frame
// (f + 1) / 2, time (f - 1) * 0.1 s), both neighbouring frames recorded and the centre within
// the scenario's observed stretch (ScenarioSpec::observed_s_begin/end; the whole road without):
//   - position: the bounding box's upper-left corner in image axes, driving direction 2 (towards
//     +x, lanes below the median marking at image y = kMedianMarkingY); x is s from where the
//     observed stretch begins;
//   - velocity: the centre's central difference over frames f - 1 and f + 1 (the simulated
//     velocity but for the change of acceleration within those 0.2 s) plus the tracking error,
//     an AR(1) sequence per vehicle and axis with the population's velocity_error_* sd and
//     correlation;
//   - acceleration: the central difference of those velocities over the neighbouring file
//     frames (one-sided at a track's ends), as the release's accelerations are of its velocities;
//   - laneId: the generator's lane (1 next to the median), not the release's image numbering.
// tracksMeta: class Truck for NGSIM class 3, else Car; numLaneChanges counted over those frames.
// recordingMeta: frameRate 5, locationId kGeneratedHighDLocationId (read as "highd-sim"), no
// speed limit, the main lanes' markings as lowerLaneMarkings and no upper lanes.

#include <cstdint>

#include "mpdm/common/highd.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {

inline constexpr double kMedianMarkingY = 10.0;  // image y of the generated road's left edge, m

// Whether a release recording can hold `scenario`'s road: straight, main lanes only.
bool RecordableAsHighD(const ScenarioSpec& scenario);

// `traffic` as generated for `scenario` (RecordableAsHighD, InputError otherwise), recorded
// with `population`'s velocity error drawn from a stream of the scenario's name and `seed`.
// Deterministic. Vehicles seen on fewer than three file frames are left out.
// Throws std::invalid_argument for a negative or NaN velocity error or a correlation outside
// [0, 1).
HighDTable RecordAsHighD(const GeneratedTraffic& traffic, const ScenarioSpec& scenario,
                         const DriverPopulation& population, std::uint64_t seed);

}  // namespace mpdm
