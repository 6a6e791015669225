#pragma once
// The population of simulated drivers: distributions from which every generated driver draws its
// own IDM, MOBIL, gap-acceptance and lane-change parameters. Calibrated against the real NGSIM
// pieces by `mpdm calibrate` (traffic/calibration.h) and stored as JSON in
// traffic/data/population.json; DefaultPopulation() holds literature values for when no
// calibration is available.

#include <random>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace mpdm {

// A scalar distribution truncated to [min, max] (by resampling, then clamping after 16 tries).
struct Distribution {
  enum class Kind { kConstant, kNormal, kLogNormal };
  Kind kind = Kind::kConstant;
  double mean = 0;    // of the variable itself (log-normal: of the variable, not of its log)
  double stddev = 0;  // likewise
  double min = -1e300, max = 1e300;

  static Distribution Constant(double v);
  static Distribution Normal(double mean, double stddev, double min, double max);
  static Distribution LogNormal(double mean, double stddev, double min, double max);
  double Sample(std::mt19937_64& rng) const;
};

struct DriverPopulation {
  // IDM. Desired speed is the scenario's free-flow speed times a per-driver factor.
  Distribution desired_speed_factor = Distribution::Normal(1.0, 0.1, 0.7, 1.3);
  Distribution time_gap_s = Distribution::LogNormal(1.4, 0.4, 0.6, 3.0);
  Distribution jam_distance_m = Distribution::Normal(2.5, 0.8, 1.0, 5.0);
  Distribution max_accel = Distribution::LogNormal(1.2, 0.4, 0.5, 3.0);
  Distribution comfortable_decel = Distribution::LogNormal(1.8, 0.5, 0.8, 4.0);
  double idm_delta = 4.0;
  // MOBIL.
  Distribution politeness = Distribution::Normal(0.3, 0.15, 0.0, 1.0);
  Distribution change_threshold = Distribution::Normal(0.2, 0.08, 0.05, 0.6);  // m/s^2
  double bias_right = 0.0;  // US freeways: no keep-right rule
  double safe_braking = 4.0;
  // MOBIL as a discrete choice (calibration/lane_choice.h): at each decision a lane with
  // incentive I (m/s^2, threshold and bias included) is chosen with probability
  // exp(I / s) / (1 + sum exp(I_k / s)). s = 0 is MOBIL's deterministic rule (change when I > 0).
  // Trucks' threshold is higher by truck_threshold_extra. Both optional in the JSON file
  // (default 0).
  double change_choice_scale = 0.0;    // s, m/s^2
  double truck_threshold_extra = 0.0;  // m/s^2
  // Gap acceptance (bumper gaps at the start of the lateral action, m): a driver accepts a gap
  // only when both are at least its own minimum.
  Distribution min_lead_gap_m = Distribution::LogNormal(6.0, 4.0, 1.0, 40.0);
  Distribution min_lag_gap_m = Distribution::LogNormal(8.0, 5.0, 1.0, 50.0);
  // Trucks' desired speed relative to a car's with the same factor (highD: the ratio of the
  // median free speeds of trucks and cars). Optional in the JSON file (default 0.92).
  double truck_speed_factor = 0.92;
  // Lane-change execution.
  Distribution lane_change_duration_s = Distribution::Normal(4.5, 1.2, 2.5, 8.0);
  // A driver's steady offset from the lane centre (m, positive left): normal with this mean and
  // sd, truncated at 2 sd. Optional in the JSON file (default 0, 0: every driver centred).
  double lane_offset_mean_m = 0.0;
  double lane_offset_sd_m = 0.0;
  // In-lane lateral wander (sinusoid-like, m and s) and NGSIM-like measurement noise (m).
  double wander_amplitude_m = 0.25;
  double wander_period_s = 12.0;
  double noise_longitudinal_m = 0.15;
  double noise_lateral_m = 0.06;
  // The error of the velocities a highD-like recording holds (highd_recording.h): per axis a
  // first-order autoregression at the file's 5 Hz with this sd (m/s) and lag-1 correlation, the
  // tracking error of highD's own processing. Optional in the JSON file (default 0: velocities
  // exact); not used in NGSIM-format tables, whose velocities are differentiated positions.
  double velocity_error_longitudinal_mps = 0.0;
  double velocity_error_lateral_mps = 0.0;
  double velocity_error_longitudinal_correlation = 0.0;
  double velocity_error_lateral_correlation = 0.0;
  // Which data and fit produced these numbers ("literature defaults" for DefaultPopulation).
  std::string provenance = "literature defaults";
};

DriverPopulation DefaultPopulation();

nlohmann::json ToJson(const DriverPopulation& p);
// Throws InputError naming the key on a missing or malformed field.
DriverPopulation PopulationFromJson(const nlohmann::json& j);
// Reads/writes the JSON file; FileError on I/O or parse problems.
DriverPopulation LoadPopulation(const std::string& path);
void SavePopulation(const DriverPopulation& p, const std::string& path);

}  // namespace mpdm
