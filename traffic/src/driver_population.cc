#include "mpdm/traffic/driver_population.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

constexpr int kMaxResamples = 16;

const char* KindName(Distribution::Kind kind) {
  switch (kind) {
    case Distribution::Kind::kConstant:
      return "constant";
    case Distribution::Kind::kNormal:
      return "normal";
    case Distribution::Kind::kLogNormal:
      return "lognormal";
  }
  return "constant";
}

void CheckDistribution(const Distribution& d) {
  CheckArgument(std::isfinite(d.mean) && std::isfinite(d.stddev) && std::isfinite(d.min) &&
                    std::isfinite(d.max),
                "distribution", "mean, stddev, min and max must be finite");
  CheckArgument(d.stddev >= 0, "stddev", "must be non-negative");
  CheckArgument(d.min <= d.max, "min", "must not exceed max");
  if (d.kind == Distribution::Kind::kLogNormal) {
    CheckArgument(d.mean > 0, "mean", "must be positive for a log-normal distribution");
  }
}

nlohmann::json DistributionJson(const Distribution& d) {
  nlohmann::json j = {{"kind", KindName(d.kind)}, {"mean", d.mean}};
  if (d.kind != Distribution::Kind::kConstant) {
    j["stddev"] = d.stddev;
    j["min"] = d.min;
    j["max"] = d.max;
  }
  return j;
}

// Every accessor names the full key path so that a hand-edited file can be fixed from the message.
const nlohmann::json& Field(const nlohmann::json& j, const std::string& key,
                            const std::string& path) {
  if (!j.is_object()) throw InputError("population: " + path + ": not a JSON object");
  const auto it = j.find(key);
  if (it == j.end()) throw InputError("population: missing key '" + path + key + "'");
  return *it;
}

double Number(const nlohmann::json& j, const std::string& key, const std::string& path = "") {
  const nlohmann::json& v = Field(j, key, path);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    throw InputError("population: key '" + path + key + "' must be a finite number");
  }
  return v.get<double>();
}

Distribution DistributionFrom(const nlohmann::json& j, const std::string& key) {
  const nlohmann::json& d = Field(j, key, "");
  const std::string path = key + ".";
  const nlohmann::json& kind = Field(d, "kind", path);
  if (!kind.is_string()) throw InputError("population: key '" + path + "kind' must be a string");
  const std::string k = kind.get<std::string>();
  Distribution out;
  if (k == "constant") {
    out = Distribution::Constant(Number(d, "mean", path));
  } else if (k == "normal" || k == "lognormal") {
    const double mean = Number(d, "mean", path);
    const double stddev = Number(d, "stddev", path);
    const double min = Number(d, "min", path);
    const double max = Number(d, "max", path);
    try {
      out = k == "normal" ? Distribution::Normal(mean, stddev, min, max)
                          : Distribution::LogNormal(mean, stddev, min, max);
    } catch (const std::invalid_argument& e) {
      throw InputError("population: key '" + key + "': " + e.what());
    }
  } else {
    throw InputError("population: key '" + path + "kind': unknown distribution '" + k +
                     "' (constant, normal, lognormal)");
  }
  return out;
}

}  // namespace

Distribution Distribution::Constant(double v) {
  CheckArgument(std::isfinite(v), "value", "must be finite");
  Distribution d;
  d.kind = Kind::kConstant;
  d.mean = v;
  return d;
}

namespace {

Distribution Truncated(Distribution::Kind kind, double mean, double stddev, double min,
                       double max) {
  Distribution d;
  d.kind = kind;
  d.mean = mean;
  d.stddev = stddev;
  d.min = min;
  d.max = max;
  CheckDistribution(d);
  return d;
}

}  // namespace

Distribution Distribution::Normal(double mean, double stddev, double min, double max) {
  return Truncated(Kind::kNormal, mean, stddev, min, max);
}

Distribution Distribution::LogNormal(double mean, double stddev, double min, double max) {
  return Truncated(Kind::kLogNormal, mean, stddev, min, max);
}

double Distribution::Sample(std::mt19937_64& rng) const {
  if (kind == Kind::kConstant) return std::clamp(mean, min, max);
  double value = mean;
  if (kind == Kind::kNormal) {
    std::normal_distribution<double> normal(mean, stddev);
    for (int i = 0; i < kMaxResamples; ++i) {
      value = normal(rng);
      if (value >= min && value <= max) return value;
    }
  } else {
    // Moments of the variable -> parameters of its logarithm.
    const double s2 = std::log1p((stddev / mean) * (stddev / mean));
    std::lognormal_distribution<double> lognormal(std::log(mean) - 0.5 * s2, std::sqrt(s2));
    for (int i = 0; i < kMaxResamples; ++i) {
      value = lognormal(rng);
      if (value >= min && value <= max) return value;
    }
  }
  return std::clamp(value, min, max);
}

DriverPopulation DefaultPopulation() { return DriverPopulation{}; }

nlohmann::json ToJson(const DriverPopulation& p) {
  return {{"desired_speed_factor", DistributionJson(p.desired_speed_factor)},
          {"time_gap_s", DistributionJson(p.time_gap_s)},
          {"jam_distance_m", DistributionJson(p.jam_distance_m)},
          {"max_accel", DistributionJson(p.max_accel)},
          {"comfortable_decel", DistributionJson(p.comfortable_decel)},
          {"idm_delta", p.idm_delta},
          {"politeness", DistributionJson(p.politeness)},
          {"change_threshold", DistributionJson(p.change_threshold)},
          {"bias_right", p.bias_right},
          {"safe_braking", p.safe_braking},
          {"change_choice_scale", p.change_choice_scale},
          {"truck_threshold_extra", p.truck_threshold_extra},
          {"min_lead_gap_m", DistributionJson(p.min_lead_gap_m)},
          {"min_lag_gap_m", DistributionJson(p.min_lag_gap_m)},
          {"truck_speed_factor", p.truck_speed_factor},
          {"lane_change_duration_s", DistributionJson(p.lane_change_duration_s)},
          {"lane_offset_mean_m", p.lane_offset_mean_m},
          {"lane_offset_sd_m", p.lane_offset_sd_m},
          {"wander_amplitude_m", p.wander_amplitude_m},
          {"wander_period_s", p.wander_period_s},
          {"noise_longitudinal_m", p.noise_longitudinal_m},
          {"noise_lateral_m", p.noise_lateral_m},
          {"velocity_error_longitudinal_mps", p.velocity_error_longitudinal_mps},
          {"velocity_error_lateral_mps", p.velocity_error_lateral_mps},
          {"velocity_error_longitudinal_correlation", p.velocity_error_longitudinal_correlation},
          {"velocity_error_lateral_correlation", p.velocity_error_lateral_correlation},
          {"provenance", p.provenance}};
}

DriverPopulation PopulationFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw InputError("population: the document is not a JSON object");
  DriverPopulation p;
  p.desired_speed_factor = DistributionFrom(j, "desired_speed_factor");
  p.time_gap_s = DistributionFrom(j, "time_gap_s");
  p.jam_distance_m = DistributionFrom(j, "jam_distance_m");
  p.max_accel = DistributionFrom(j, "max_accel");
  p.comfortable_decel = DistributionFrom(j, "comfortable_decel");
  p.idm_delta = Number(j, "idm_delta");
  p.politeness = DistributionFrom(j, "politeness");
  p.change_threshold = DistributionFrom(j, "change_threshold");
  p.bias_right = Number(j, "bias_right");
  p.safe_braking = Number(j, "safe_braking");
  if (j.contains("change_choice_scale")) p.change_choice_scale = Number(j, "change_choice_scale");
  if (!(p.change_choice_scale >= 0 && p.change_choice_scale <= 5)) {
    throw InputError("population: key 'change_choice_scale' must be in [0, 5] m/s^2");
  }
  if (j.contains("truck_threshold_extra")) {
    p.truck_threshold_extra = Number(j, "truck_threshold_extra");
  }
  if (!(std::fabs(p.truck_threshold_extra) <= 5)) {
    throw InputError("population: key 'truck_threshold_extra' must be within 5 m/s^2 of 0");
  }
  p.min_lead_gap_m = DistributionFrom(j, "min_lead_gap_m");
  p.min_lag_gap_m = DistributionFrom(j, "min_lag_gap_m");
  if (j.contains("truck_speed_factor")) p.truck_speed_factor = Number(j, "truck_speed_factor");
  if (!(p.truck_speed_factor > 0 && p.truck_speed_factor <= 1.5)) {
    throw InputError("population: key 'truck_speed_factor' must be in (0, 1.5]");
  }
  p.lane_change_duration_s = DistributionFrom(j, "lane_change_duration_s");
  if (j.contains("lane_offset_mean_m")) p.lane_offset_mean_m = Number(j, "lane_offset_mean_m");
  if (j.contains("lane_offset_sd_m")) p.lane_offset_sd_m = Number(j, "lane_offset_sd_m");
  if (!(std::fabs(p.lane_offset_mean_m) <= 0.5)) {
    throw InputError("population: key 'lane_offset_mean_m' must be within 0.5 m of 0");
  }
  if (!(p.lane_offset_sd_m >= 0 && p.lane_offset_sd_m <= 1.0)) {
    throw InputError("population: key 'lane_offset_sd_m' must be in [0, 1]");
  }
  p.wander_amplitude_m = Number(j, "wander_amplitude_m");
  p.wander_period_s = Number(j, "wander_period_s");
  p.noise_longitudinal_m = Number(j, "noise_longitudinal_m");
  p.noise_lateral_m = Number(j, "noise_lateral_m");
  const auto optional_in = [&j](const char* key, double& value, double hi, const char* range) {
    if (j.contains(key)) value = Number(j, key);
    if (!(value >= 0 && value <= hi)) {
      throw InputError(std::string("population: key '") + key + "' must be in " + range);
    }
  };
  optional_in("velocity_error_longitudinal_mps", p.velocity_error_longitudinal_mps, 1,
              "[0, 1] m/s");
  optional_in("velocity_error_lateral_mps", p.velocity_error_lateral_mps, 1, "[0, 1] m/s");
  optional_in("velocity_error_longitudinal_correlation", p.velocity_error_longitudinal_correlation,
              0.99, "[0, 0.99]");
  optional_in("velocity_error_lateral_correlation", p.velocity_error_lateral_correlation, 0.99,
              "[0, 0.99]");
  const nlohmann::json& provenance = Field(j, "provenance", "");
  if (!provenance.is_string()) throw InputError("population: key 'provenance' must be a string");
  p.provenance = provenance.get<std::string>();
  return p;
}

DriverPopulation LoadPopulation(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FileError(path, 0, "cannot open population file");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw FileError(path, 0, std::string("not valid JSON: ") + e.what());
  }
  try {
    return PopulationFromJson(j);
  } catch (const FileError&) {
    throw;
  } catch (const InputError& e) {
    throw FileError(path, 0, e.what());
  }
}

void SavePopulation(const DriverPopulation& p, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw FileError(path, 0, "cannot open for writing");
  out << ToJson(p).dump(2) << "\n";
  out.close();
  if (!out) throw FileError(path, 0, "write failed");
}

}  // namespace mpdm
