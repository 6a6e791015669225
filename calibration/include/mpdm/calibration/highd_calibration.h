#pragma once
// Calibration of the driver population against highD (full traffic: every vehicle of a 420 m
// section, both directions; common/highd.h). Recordings named `fit` in the sources file are
// fitted; those named `validation` are read only for the comparison with generated traffic.
//   - IDM per car-following episode with the real leader and its real length
//     (recorded_traffic.h FollowingEpisodes), the population as in the NGSIM calibration;
//   - desired speeds from vehicles driving free (no vehicle within 5 s and 100 m ahead);
//   - critical lead and lag gaps from accepted AND rejected gaps (FitCriticalGaps);
//   - lane-change duration and lateral profile (AnalyseLaneChanges);
//   - in-lane lateral wander as an AR(1) process at the file's rate (FitAr1);
//   - the error of the files' velocities against their positions (FitVelocityError), with which
//     generated traffic is recorded (traffic/highd_recording.h);
//   - lane-change rates per lane, density and vehicle class; trucks' share, lanes and speeds;
//   - discretionary lane changes as a discrete choice: MOBIL's politeness, threshold and
//     keep-right bias with the spread of real drivers about its rule, the model chosen among
//     candidates by held-out likelihood (lane_choice.h).
// The result is a population for highD-like scenarios (traffic/data/population_highd.json).
// highD is licensed for non-commercial research only; so is a population fitted to it.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mpdm/calibration/calibration.h"
#include "mpdm/calibration/data_sources.h"
#include "mpdm/calibration/fits.h"
#include "mpdm/calibration/recorded_traffic.h"
#include "mpdm/common/recording.h"

namespace mpdm {

struct HighDCalibrationOptions {
  RecordedFollowingOptions following;
  IdmPopulationOptions idm{.idm = {}, .max_episodes = 1500};
  GapObservationOptions gaps;
  WanderOptions wander;
  LaneChangeOptions lane_change;
  // The lane-choice reading; its IDM and desired speeds are replaced by the fitted ones.
  LaneChoiceOptions lane_choice;
  // A vehicle drives free where nothing is ahead in its lane within this time gap (and at least
  // this distance), and the section ahead is long enough to have shown such a vehicle.
  double free_time_gap_s = 5.0;
  double free_distance_m = 100.0;
  // IDM drivers cruise below v0 even when free (a leader 100 m ahead still holds them back a
  // little, and they enter the section below it), so the free speeds underestimate the desired
  // ones. When set, this scenario is simulated with the fitted population and the cars' median
  // free speed measured the same way; desired_speed_factor is scaled by real over simulated.
  // Empty: no correction.
  std::string speed_scenario = "highd-free";
  double speed_scenario_minutes = 10.0;
  // The lane choice's rate is corrected on the same scenario (CorrectChoiceRate in the .cc):
  // minutes per round. Needs speed_scenario.
  double choice_scenario_minutes = 30.0;
  // Density bins (veh/km/lane) of the lane-change rates.
  std::vector<double> density_edges = {0, 10, 20, 30, 45, 1000};
};

// What was read: one line per recording and driving direction.
struct HighDRecordingCount {
  std::string file;  // relative to the data directory
  int direction = 0;
  std::string role;  // "fit" or "validation"
  std::size_t tracks = 0, trucks = 0, crossings = 0;
  double duration_s = 0, vehicle_km = 0;
  int main_lanes = 0;
};

struct FreeSpeedFit {
  Summary car_mps, truck_mps;  // one mean free speed per vehicle
  // The speed_scenario correction: the simulated cars' median free speed with v0 at the real
  // median, and the factor applied (1 without correction).
  double simulated_car_median_mps = 0;
  double correction = 1.0;
  double truck_share = 0;  // of the vehicles
  // Share of the vehicle-km of cars and of trucks in each main lane (lane 1 next to the median).
  std::vector<int> lanes;
  std::vector<double> car_lane_share, truck_lane_share;
};

// Lane changes as a discrete choice (lane_choice.h): each candidate model fitted to every
// decision instant of the fitted recordings, scored leaving one recording (and direction) out,
// and scored on the validation recordings without refitting.
struct LaneChoiceReport {
  std::vector<LaneChoiceComparison> models;
  std::vector<double> validation_log_likelihood;  // per model, the fit to all fitted recordings
  std::size_t validation_observations = 0, validation_changes = 0;
  LaneChoiceModel chosen = LaneChoiceModel::kMobil;  // what the population takes
  // The rate correction by simulation: the share of the fitted recordings' decision instants
  // that start a change, that share in each simulated round (before its shift), and the total
  // shift of the threshold (m/s^2, subtracted).
  double fit_change_share = 0;
  std::vector<double> simulated_change_share;
  double threshold_shift = 0;
};

// The lane-change duration's correction by simulation: the generated median 5-95 % duration in
// each round (before its scaling) and the factor applied to lane_change_duration_s in all.
struct DurationCorrection {
  std::vector<double> simulated_median_s;
  double factor = 1.0;
};

struct HighDCalibrationReport {
  std::string data_dir, description;
  std::string command_line;  // filled in by the CLI
  HighDCalibrationOptions options;
  std::vector<HighDRecordingCount> recordings;
  IdmPopulationFit idm;
  LaneChangePopulationFit lane_changes;
  std::size_t gap_observations = 0;
  CriticalGapFit critical_gaps;
  LogNormalFit accepted_lead, accepted_lag;  // the accepted gaps alone (what NGSIM allowed)
  Ar1Fit wander;
  // Of the fitted recordings' velocities; all zero when none is in highD's format.
  VelocityErrorFit velocity_error;
  LaneChangeRates rates;
  FreeSpeedFit free_speed;
  LaneChoiceReport lane_choice;
  DurationCorrection duration_correction;
};

struct HighDCalibrationResult {
  DriverPopulation population;
  // The median free speed of cars: the free_flow_speed a highD-like scenario pairs with the
  // population's desired_speed_factor.
  double reference_speed_mps = 0;
  HighDCalibrationReport report;
  TrafficSamples fit_samples;         // of the fitted recordings
  TrafficSamples validation_samples;  // of the held-out recordings (empty when none)
};

// Runs every fit on sources.highd under data_dir. Throws InputError when sources.highd.fit is
// empty or too little data is usable, FileError naming a missing or malformed file.
// Deterministic for given options.
HighDCalibrationResult CalibrateHighD(const std::string& data_dir,
                                      const CalibrationSources& sources,
                                      const CalibrationProgress& progress = {},
                                      const HighDCalibrationOptions& options = {});

// The parts of CalibrateHighD that work on recordings already read, for tests and for other
// recordings of full traffic: every fit and the population, without file counts.
HighDCalibrationResult CalibrateOnRecordings(std::span<const Recording> fit,
                                             std::span<const Recording> validation,
                                             const CalibrationProgress& progress = {},
                                             const HighDCalibrationOptions& options = {});

}  // namespace mpdm
