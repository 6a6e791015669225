#pragma once
// Validation of generated traffic against the real NGSIM statistics: the same quantities are
// extracted from both (speed, time headway, lane-change duration, lateral speed at the crossing,
// accepted lead/lag gaps at the start of the lateral action, lane changes per vehicle-km) and
// compared side by side with the two-sample Kolmogorov-Smirnov distance.

#include <span>
#include <string>
#include <vector>

#include "mpdm/calibration/calibration.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"

namespace mpdm {

struct KsResult {
  double d = 0;        // sup |F_a - F_b|
  double p_value = 1;  // asymptotic (Kolmogorov distribution), for independent samples only
  std::size_t n_a = 0, n_b = 0;
};

// Two-sample Kolmogorov-Smirnov statistic of the finite values of a and b. The p-value uses the
// asymptotic distribution with Stephens' small-sample correction (Numerical Recipes' probks).
// An empty sample gives d = 0, p = 1.
KsResult KolmogorovSmirnov(std::span<const double> a, std::span<const double> b);
// Q_KS(lambda) = 2 sum_{k>=1} (-1)^(k-1) exp(-2 k^2 lambda^2), the tail of the Kolmogorov
// distribution (1 at lambda = 0).
double KolmogorovTail(double lambda);

// Two samples binned on common equal-width edges spanning [lo, hi] (default: their pooled 1 % and
// 99 % quantiles; outside values fall into the end bins). Fractions sum to 1 per non-empty side.
struct Histogram {
  std::vector<double> edges;  // bins + 1
  std::vector<double> fraction_a, fraction_b;
};
Histogram CompareHistogram(std::span<const double> a, std::span<const double> b, int bins = 10);

struct GeneratedSampleOptions {
  RecordingOptions recording;
  LaneChangeOptions lane_change;
  // The start of the lateral action: going back from the crossing, the first frame of the run of
  // frames moving towards the target lane faster than this (the real file's 0.1 m/s threshold).
  double action_lateral_speed_mps = 0.1;
  double max_action_lookback_s = 10.0;
};

// The statistics of an NGSIM table (generated traffic, or any complete NGSIM table) with the
// definitions used on the real data:
//   - speed: v_Vel when present, else the recordings' smoothed speed;
//   - time headway: Time_Headway when present (values <= 0 or >= 9999, NGSIM's "none", are left
//     out), else Space_Headway / speed, else computed from Preceding and the positions;
//   - lane changes: FindLaneCrossings on BuildRecordings(table), each fitted with
//     AnalyseLaneChanges (accepted fits only) for the duration and lateral speed at the crossing;
//   - accepted gaps: for each crossing, the target-lane leader and follower are the vehicle's
//     Preceding and Following in its first frame in the new lane (Lane_ID); without those columns,
//     the nearest vehicles ahead and behind in the target lane at the action start. Bumper gaps are
//     taken at the action start on the smoothed tracks; crossings lacking either are left out;
//   - vehicle-km: the distance covered by every track.
TrafficSamples TrafficSamplesFromTable(const NgsimTable& table,
                                       const GeneratedSampleOptions& options = {});

// The statistics of recordings of full traffic (highD, or a generated table built into
// recordings), with one definition for both sides of a comparison:
//   - speed: the tracks' vx; time headway: bumper gap to the nearest vehicle ahead in the lane
//     over the speed (highD's thw), where there is one and the speed exceeds 1 m/s;
//   - lane changes: FindLaneCrossings, each fitted by AnalyseLaneChanges (accepted fits: duration
//     and lateral speed at the crossing);
//   - accepted gaps: GapObservations' accepted lead and lag gaps where both are finite;
//   - lane: the main lane of every track point; vehicle-km: the distance covered by every track;
//   - lane keepers: offset from the lane centre and lateral speed, every 5th frame on a main lane
//     5 s or more from any crossing of the track.
TrafficSamples TrafficSamplesFromRecordings(std::span<const Recording> recordings,
                                            const GeneratedSampleOptions& options = {});

struct ComparedStatistic {
  std::string name;  // "speed"
  std::string unit;  // "m/s"
  Summary real, generated;
  KsResult ks;
  Histogram histogram;
};

struct ValidationResult {
  std::string real_description, generated_description;
  std::vector<ComparedStatistic> statistics;
  std::size_t real_lane_changes = 0, generated_lane_changes = 0;
  double real_vehicle_km = 0, generated_vehicle_km = 0;
  double real_lane_changes_per_vehicle_km = 0, generated_lane_changes_per_vehicle_km = 0;
};

// One statistic of TrafficSamples as the validation compares it. Validate and the validation
// figures take the same list, in report order; the `full_traffic` ones (lane, lane keepers) are
// compared only when both sides are recordings of full traffic (both have lane samples).
struct SampleStatistic {
  const char* name;        // "lane keepers' offset from the lane centre"
  const char* short_name;  // "keepers' offset", for figure panels
  const char* unit;        // "m/s" ("" for the lane)
  std::vector<double> TrafficSamples::*values;
  bool full_traffic;
};
std::span<const SampleStatistic> SampleStatistics();
// Whether `stat` is compared between samples a and b.
bool Compared(const SampleStatistic& stat, const TrafficSamples& a, const TrafficSamples& b);

ValidationResult Validate(const TrafficSamples& real, const TrafficSamples& generated);

}  // namespace mpdm
