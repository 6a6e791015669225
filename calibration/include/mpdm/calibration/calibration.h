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
// docs/calibration.md (report.h). The fits are in fits.h, the data it reads in data_sources.h.

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/calibration/data_sources.h"
#include "mpdm/calibration/fits.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"
#include "mpdm/common/statistics.h"
#include "mpdm/policies/idm.h"
#include "mpdm/traffic/driver_population.h"

namespace mpdm {

// The real-world samples that generated traffic is compared with (validation.h).
struct TrafficSamples {
  std::string description;
  std::vector<double> speed_mps;
  std::vector<double> time_headway_s;
  std::vector<double> lane_change_duration_s;
  std::vector<double> lateral_speed_at_crossing_mps;
  std::vector<double> accepted_lead_gap_m;  // bumper gaps at the start of the lateral action
  std::vector<double> accepted_lag_gap_m;
  std::vector<double> lane;  // main-lane id of every track point (full traffic only)
  // Lane keepers (main lane, 5 s from any crossing of the track), every 5th frame (full traffic
  // only): offset from the lane centre (m, left +) and lateral speed (m/s).
  std::vector<double> keeper_offset_m, keeper_lateral_speed_mps;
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

// The building blocks both calibrations (NGSIM here, highD in highd_calibration.h) share.
struct IdmPopulationOptions {
  IdmFitOptions idm;
  std::size_t max_episodes = 2000;  // a seeded random subset when more exist
  std::uint64_t seed = 20080601;
  double max_relative_error = 0.5;  // fits worse than this are outliers
};

// FitIdm on each chosen episode (best of two starts), outliers and unconverged fits dropped, and
// each parameter summarised as IdmParameterFit says. Throws InputError when fewer than 10 fits
// are kept or a parameter of T, s0, a, b is identified in fewer than 10.
IdmPopulationFit FitIdmPopulation(const std::vector<CarFollowingEpisode>& episodes,
                                  const IdmPopulationOptions& options,
                                  const CalibrationProgress& progress = {});

// The population distribution of a parameter: its robust log-normal, truncated to the central
// 90 % of the identified values (the extremes of short-episode fits are not drivers to copy).
Distribution LogNormalOf(const IdmParameterFit& f);

// A normal through the finite values' mean and sd, truncated to their central 95 %.
Distribution NormalOf(const std::vector<double>& v);

// Counts, rejection reasons and summaries of the accepted fits' duration and lateral profile.
LaneChangePopulationFit SummariseLaneChanges(std::span<const LaneChangeObservation> observations);

// Runs every fit on the `sources` under data_dir (data_sources.h). Throws FileError naming a
// missing or malformed file. Deterministic for given options.
CalibrationResult Calibrate(const std::string& data_dir, const CalibrationSources& sources,
                            const CalibrationProgress& progress = {},
                            const CalibrationOptions& options = {});

}  // namespace mpdm
