#pragma once
// Calibration of the driver population (driver_population.h) against the real NGSIM pieces in
// the data directory (../shared/data by default; see docs/calibration.md for the results):
//   - IDM per car-following episode, by least squares on the simulated gap (Kesting & Treiber
//     2008), then the distribution of the fitted parameters over episodes;
//   - lane-change duration and lateral profile, a logistic fitted to each real lane change;
//   - gap acceptance, log-normal fits of the accepted lead and lag gaps;
//   - measurement noise, the residual of raw positions around their smoothing;
//   - speeds and time headways, the real distributions the generated traffic is validated on.
// `mpdm calibrate` runs Calibrate and writes traffic/data/population.json and
// docs/calibration.md.

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"
#include "mpdm/policies/idm.h"
#include "mpdm/traffic/car_following_data.h"
#include "mpdm/traffic/driver_population.h"

namespace mpdm {

// ------------------------------------------------------------------------------------------------
// Sample statistics (shared with validation.h).

struct Summary {
  std::size_t n = 0;
  double mean = 0, stddev = 0;  // stddev with n - 1 (0 for n < 2)
  double min = 0, p05 = 0, p10 = 0, p25 = 0, median = 0, p75 = 0, p90 = 0, p95 = 0, max = 0;
};

// Quantiles interpolate linearly between order statistics (type 7 of Hyndman & Fan, R's
// default). Non-finite samples are ignored; an empty input gives n = 0 and zeros.
Summary Summarise(std::span<const double> samples);
// The p-quantile (0 <= p <= 1) of samples that are already sorted ascending; 0 when empty.
double SortedQuantile(std::span<const double> sorted, double p);

// ------------------------------------------------------------------------------------------------
// IDM per car-following episode.

struct IdmFitOptions {
  // Box of the search (delta is fixed at `lower.delta`). Bounds wide enough to hold the spread of
  // Kesting & Treiber's fits, tight enough to keep the simulation physical.
  IdmParams lower{.v0 = 5.0, .T = 0.1, .s0 = 0.1, .a = 0.1, .b = 0.1, .delta = 4.0};
  IdmParams upper{.v0 = 45.0, .T = 4.0, .s0 = 10.0, .a = 5.0, .b = 8.0, .delta = 4.0};
  int max_iterations = 100;  // Levenberg-Marquardt iterations per start
};

struct IdmFit {
  IdmParams params;
  double rmse_gap_m = 0;      // RMS of simulated minus recorded gap
  double relative_error = 0;  // sqrt(sum (s_sim - s)^2 / sum s^2), Kesting & Treiber's measure
  double initial_rmse_gap_m = 0;
  bool converged = false;  // the solver met its tolerances within max_iterations
  int iterations = 0;
  std::size_t samples = 0;
};

// The follower's gap (m) when it drives by IDM (mpdm::IdmAcceleration) from its recorded initial
// position and speed behind the recorded leader: dt = episode.dt, ballistic update, speed never
// negative (a vehicle that would reverse stops where it reaches v = 0). Element i is the gap at
// sample i; element 0 is the recorded gap.
std::vector<double> SimulateIdmGaps(const CarFollowingEpisode& episode, const IdmParams& params);

// Least-squares fit of v0, T, s0, a, b (delta fixed) minimising the RMS gap error, by Ceres
// Levenberg-Marquardt with central numeric derivatives through SimulateIdmGaps, within the
// options' bounds. `initial` is clamped into the bounds. Preconditions: episode has at least 2
// samples and consistent series lengths (std::invalid_argument otherwise).
IdmFit FitIdm(const CarFollowingEpisode& episode, const IdmParams& initial,
              const IdmFitOptions& options = {});

// ------------------------------------------------------------------------------------------------
// Lane-change lateral profile.

// y(t) = y0 + dy / (1 + exp(-(t - tc) / tau)).
struct SigmoidFit {
  double y0 = 0, dy = 0, tc = 0, tau = 1;
  double rmse_m = 0;
  bool converged = false;
  std::size_t samples = 0;

  double At(double t) const;
  // Time to cover 5 % .. 95 % of the shift: 2 tau ln 19.
  double DurationS() const;
  double PeakLateralSpeed() const;  // |dy| / (4 tau), at t = tc
  double PeakLateralAccel() const;  // |dy| sqrt(3) / (18 tau^2)
};

// Least-squares logistic through (t[i], y[i]) (Ceres, automatic derivatives), started from the
// end values and `tc_guess`; tau is bounded to [0.05, 10] s and tc to the sampled interval.
// Preconditions: equal lengths, at least 5 samples.
SigmoidFit FitSigmoid(std::span<const double> t, std::span<const double> y, double tc_guess);

struct LaneChangeOptions {
  double window_s = 6.0;    // samples this far either side of the crossing enter the fit
  double min_side_s = 3.0;  // ... and at least this much must exist on each side
  // A fit is kept as a lane change only when it looks like one: a shift of about a lane width,
  // centred near the crossing, closely fitted.
  double min_shift_m = 2.0, max_shift_m = 6.0;
  double max_rmse_m = 0.3;
  double max_centre_offset_s = 2.0;  // |tc - crossing time|
  double min_duration_s = 1.0, max_duration_s = 15.0;
};

struct LaneChangeObservation {
  std::string source;
  std::int64_t vehicle_id = 0;
  std::int32_t frame = 0;  // crossing frame
  int from_lane = 0, to_lane = 0;
  SigmoidFit fit;                            // t in s relative to the crossing frame
  double lateral_speed_at_crossing_mps = 0;  // |vy| of the smoothed track at the crossing
  bool accepted = false;
  std::string rejected_because;  // empty when accepted
};

// One observation per crossing: the track's smoothed lateral position y(t) around it (bounded by
// the neighbouring crossings of the same track) fitted by FitSigmoid.
std::vector<LaneChangeObservation> AnalyseLaneChanges(const Recording& recording,
                                                      const std::vector<LaneCrossing>& crossings,
                                                      const LaneChangeOptions& options = {});

// ------------------------------------------------------------------------------------------------
// Gap acceptance and measurement noise.

// ln X ~ N(mu, sigma^2).
struct LogNormalFit {
  double mu = 0, sigma = 0;
  std::size_t n = 0;         // positive samples used
  std::size_t excluded = 0;  // non-positive or non-finite samples left out
  double log_likelihood = 0;

  double Median() const;
  double Mean() const;
  double StdDev() const;
  double Quantile(double p) const;  // 0 < p < 1
};

// Maximum likelihood (closed form: mean and 1/n standard deviation of the logs) over the
// positive samples. Throws std::invalid_argument when fewer than 2 remain.
LogNormalFit FitLogNormal(std::span<const double> samples);

// The lead and lag bumper gaps at the start of the lateral action
// (ngsim_lc_gap_features_demianwang/lc_gap_features_at_action_start.csv, columns
// ego_to_target_lane_preceding_s_distance_m and ego_to_target_lane_following_s_distance_m).
struct GapFeatures {
  std::vector<double> lead_m, lag_m;
};
// FileError (file:line) for a missing column or a malformed value.
GapFeatures ReadGapFeatures(const std::string& path);

struct NoiseEstimate {
  double longitudinal_m = 0, lateral_m = 0;  // RMS residual around the smoothing
  std::size_t vehicles = 0, samples = 0;
};
// Residual standard deviation of raw Local_Y / Local_X (converted to m) around their
// Savitzky-Golay smoothing with `half_window`, pooled over every contiguous track of at least
// 2 half_window + 1 frames.
NoiseEstimate EstimateMeasurementNoise(const NgsimTable& raw, int half_window = 7);

// ------------------------------------------------------------------------------------------------
// The whole calibration.

// The real-world samples that generated traffic is compared with (validation.h).
struct TrafficSamples {
  std::string description;
  std::vector<double> speed_mps;
  std::vector<double> time_headway_s;
  std::vector<double> lane_change_duration_s;
  std::vector<double> lateral_speed_at_crossing_mps;
  std::vector<double> accepted_lead_gap_m;  // bumper gaps at the start of the lateral action
  std::vector<double> accepted_lag_gap_m;
  std::size_t lane_changes = 0;  // crossings between main lanes
  double vehicle_km = 0;         // distance driven by all tracks
  double LaneChangesPerVehicleKm() const {
    return vehicle_km > 0 ? static_cast<double>(lane_changes) / vehicle_km : 0.0;
  }
};

struct CalibrationOptions {
  IdmFitOptions idm;
  // Episodes fitted (a seeded random subset when more exist) to keep `mpdm calibrate` fast.
  std::size_t max_idm_episodes = 2000;
  std::uint64_t seed = 20080601;
  double max_relative_error = 0.5;  // fits worse than this are outliers
  LaneChangeOptions lane_change;
  // Minimum gaps are drawn per driver from a log-normal with median at this quantile of the
  // accepted gaps (see docs/calibration.md for why a lower tail).
  double min_gap_quantile = 0.10;
};

struct SourceCount {
  std::string file;  // relative to the data directory
  std::string role;
  std::size_t rows = 0, vehicles = 0, items = 0;  // items: episodes, crossings, ... per role
};

// One IDM parameter over the kept fits. On short episodes a parameter often runs to a bound of
// the search box: the data do not determine it there (the gap error is flat along it), and the
// bound value says nothing about the driver. The population is therefore built from the
// identified values (strictly inside the box) by robust statistics.
struct IdmParameterFit {
  Summary kept;        // every kept fit, bound values included
  Summary identified;  // values strictly inside the box
  std::size_t at_lower = 0, at_upper = 0;
  // Log-normal through the identified values: median, and the log-spread from the interquartile
  // range (sigma = (ln p75 - ln p25) / 1.349), robust to the remaining outliers.
  double median = 0, log_sigma = 0;
  double lower = 0, upper = 0;  // p05 and p95 of the identified values: the truncation
};

struct IdmPopulationFit {
  std::size_t episodes_available = 0, episodes_fitted = 0;
  std::size_t not_converged = 0, rejected_error = 0, kept = 0;
  IdmParameterFit v0, T, s0, a, b;
  Summary rmse_gap_m, relative_error;  // over the kept fits
  Summary rmse_gap_all_m;              // over every fit, outliers included
  Summary episode_duration_s;          // of the fitted episodes
  double episode_seconds = 0;          // total duration of the fitted episodes
};

struct LaneChangePopulationFit {
  std::size_t crossings = 0, accepted = 0;
  std::size_t left = 0, right = 0;  // accepted
  Summary duration_s, lateral_speed_at_crossing_mps, peak_lateral_speed_mps,
      peak_lateral_accel_mps2, shift_m, rmse_m;
  std::vector<std::pair<std::string, std::size_t>> rejections;  // reason -> count
};

struct GapAcceptanceFit {
  std::size_t rows = 0;
  LogNormalFit lead, lag;
  Summary lead_m, lag_m;               // empirical, every row (non-positive included)
  double lead_ks_d = 0, lag_ks_d = 0;  // KS distance of the positive samples to the fit
};

struct CalibrationReport {
  std::string data_dir;
  CalibrationOptions options;  // as used
  // How the run was started, quoted in the documentation (the CLI fills it in; empty: a
  // generic `mpdm calibrate` line).
  std::string command_line;
  std::vector<SourceCount> sources;
  IdmPopulationFit idm;
  LaneChangePopulationFit lane_changes;
  GapAcceptanceFit gaps;
  NoiseEstimate noise;
  Summary speed_mps, time_headway_s;  // US-101 tracks
  std::string desired_speed_note;     // why desired_speed_factor is (not) calibrated
};

struct CalibrationResult {
  DriverPopulation population;
  CalibrationReport report;
  TrafficSamples real;
};

// Called at the start of each stage and as it progresses; total 0 when unknown.
using CalibrationProgress =
    std::function<void(std::string_view stage, std::size_t done, std::size_t total)>;

// Runs every fit on the files under data_dir (layout of ../shared/data: ngsim/,
// ngsim_lc_gap_features_demianwang/, ngsim_raw/). Throws FileError naming a missing or malformed
// file. Deterministic for given options.
CalibrationResult Calibrate(const std::string& data_dir, const CalibrationProgress& progress = {},
                            const CalibrationOptions& options = {});

struct ValidationResult;
// The text of docs/calibration.md: data sources, tables of fitted values with their errors and
// counts, the resulting population, and the validation section when `validation` is given.
std::string CalibrationMarkdown(const CalibrationResult& result,
                                const ValidationResult* validation);

}  // namespace mpdm
