#include "mpdm/traffic/driver_population.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

struct Moments {
  double mean = 0, stddev = 0, min = 1e300, max = -1e300;
};

Moments Sample(const Distribution& d, int n, std::uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  double s = 0, ss = 0;
  Moments m;
  for (int i = 0; i < n; ++i) {
    const double x = d.Sample(rng);
    s += x;
    ss += x * x;
    m.min = std::min(m.min, x);
    m.max = std::max(m.max, x);
  }
  m.mean = s / n;
  m.stddev = std::sqrt(ss / n - m.mean * m.mean);
  return m;
}

TEST(DistributionTest, ConstantAlwaysGivesItsValue) {
  const Moments m = Sample(Distribution::Constant(2.5), 100);
  EXPECT_EQ(m.min, 2.5);
  EXPECT_EQ(m.max, 2.5);
}

TEST(DistributionTest, NormalHasItsMeanAndSpreadWhenBoundsAreWide) {
  const Moments m = Sample(Distribution::Normal(2.0, 0.5, -100, 100), 40000);
  // Standard error of the mean 0.5 / 200 = 0.0025.
  EXPECT_NEAR(m.mean, 2.0, 0.01);
  EXPECT_NEAR(m.stddev, 0.5, 0.01);
}

TEST(DistributionTest, LogNormalMomentsAreThoseOfTheVariable) {
  const Moments m = Sample(Distribution::LogNormal(1.4, 0.4, 0.0, 1e9), 40000);
  EXPECT_NEAR(m.mean, 1.4, 0.01);
  EXPECT_NEAR(m.stddev, 0.4, 0.015);
  EXPECT_GT(m.min, 0.0);
}

TEST(DistributionTest, TruncatedSamplesStayInBoundsAndKeepASymmetricMean) {
  // Symmetric truncation of a normal keeps its mean.
  const Distribution d = Distribution::Normal(4.5, 1.2, 2.5, 6.5);
  const Moments m = Sample(d, 40000);
  EXPECT_GE(m.min, 2.5);
  EXPECT_LE(m.max, 6.5);
  EXPECT_NEAR(m.mean, 4.5, 0.02);
  // A distribution almost entirely outside its bounds still honours them (clamped).
  const Moments far = Sample(Distribution::Normal(100, 1, 0, 1), 200);
  EXPECT_GE(far.min, 0.0);
  EXPECT_LE(far.max, 1.0);
  const Moments ln = Sample(Distribution::LogNormal(1.4, 0.4, 0.6, 3.0), 20000);
  EXPECT_GE(ln.min, 0.6);
  EXPECT_LE(ln.max, 3.0);
}

TEST(DistributionTest, RejectsInconsistentParameters) {
  EXPECT_THROW(Distribution::Normal(1, 1, 2, 1), std::invalid_argument);
  EXPECT_THROW(Distribution::Normal(1, -1, 0, 2), std::invalid_argument);
  EXPECT_THROW(Distribution::LogNormal(0, 1, 0, 2), std::invalid_argument);
  EXPECT_THROW(Distribution::Constant(std::nan("")), std::invalid_argument);
}

DriverPopulation NonDefaultPopulation() {
  DriverPopulation p;
  p.desired_speed_factor = Distribution::Normal(1.05, 0.12, 0.6, 1.4);
  p.time_gap_s = Distribution::LogNormal(1.1, 0.3, 0.5, 2.5);
  p.jam_distance_m = Distribution::Constant(2.0);
  p.max_accel = Distribution::LogNormal(1.3, 0.45, 0.4, 3.2);
  p.comfortable_decel = Distribution::LogNormal(1.9, 0.6, 0.7, 4.5);
  p.idm_delta = 4.0;
  p.politeness = Distribution::Normal(0.25, 0.1, 0.0, 1.0);
  p.change_threshold = Distribution::Normal(0.15, 0.05, 0.05, 0.5);
  p.bias_right = 0.1;
  p.safe_braking = 3.5;
  p.change_choice_scale = 0.12;
  p.truck_threshold_extra = 0.3;
  p.min_lead_gap_m = Distribution::LogNormal(2.1, 1.4, 0.5, 8.6);
  p.min_lag_gap_m = Distribution::LogNormal(4.1, 2.1, 1.4, 12.5);
  p.truck_speed_factor = 0.71;
  p.lane_change_duration_s = Distribution::Normal(4.8, 2.5, 2.0, 10.6);
  p.lane_offset_mean_m = -0.1;
  p.lane_offset_sd_m = 0.27;
  p.wander_amplitude_m = 0.2;
  p.wander_period_s = 10.0;
  p.noise_longitudinal_m = 0.035;
  p.noise_lateral_m = 0.015;
  p.provenance = "test";
  return p;
}

void ExpectSame(const Distribution& a, const Distribution& b) {
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_DOUBLE_EQ(a.mean, b.mean);
  EXPECT_DOUBLE_EQ(a.stddev, b.stddev);
  EXPECT_DOUBLE_EQ(a.min, b.min);
  EXPECT_DOUBLE_EQ(a.max, b.max);
}

void ExpectSame(const DriverPopulation& a, const DriverPopulation& b) {
  ExpectSame(a.desired_speed_factor, b.desired_speed_factor);
  ExpectSame(a.time_gap_s, b.time_gap_s);
  ExpectSame(a.jam_distance_m, b.jam_distance_m);
  ExpectSame(a.max_accel, b.max_accel);
  ExpectSame(a.comfortable_decel, b.comfortable_decel);
  EXPECT_EQ(a.idm_delta, b.idm_delta);
  ExpectSame(a.politeness, b.politeness);
  ExpectSame(a.change_threshold, b.change_threshold);
  EXPECT_EQ(a.bias_right, b.bias_right);
  EXPECT_EQ(a.safe_braking, b.safe_braking);
  EXPECT_EQ(a.change_choice_scale, b.change_choice_scale);
  EXPECT_EQ(a.truck_threshold_extra, b.truck_threshold_extra);
  ExpectSame(a.min_lead_gap_m, b.min_lead_gap_m);
  ExpectSame(a.min_lag_gap_m, b.min_lag_gap_m);
  EXPECT_EQ(a.truck_speed_factor, b.truck_speed_factor);
  ExpectSame(a.lane_change_duration_s, b.lane_change_duration_s);
  EXPECT_EQ(a.lane_offset_mean_m, b.lane_offset_mean_m);
  EXPECT_EQ(a.lane_offset_sd_m, b.lane_offset_sd_m);
  EXPECT_EQ(a.wander_amplitude_m, b.wander_amplitude_m);
  EXPECT_EQ(a.wander_period_s, b.wander_period_s);
  EXPECT_EQ(a.noise_longitudinal_m, b.noise_longitudinal_m);
  EXPECT_EQ(a.noise_lateral_m, b.noise_lateral_m);
  EXPECT_EQ(a.provenance, b.provenance);
}

TEST(PopulationJsonTest, RoundTripKeepsEveryField) {
  const DriverPopulation p = NonDefaultPopulation();
  ExpectSame(PopulationFromJson(ToJson(p)), p);
  // Through the text form too (doubles are written with round-trip precision).
  ExpectSame(PopulationFromJson(nlohmann::json::parse(ToJson(p).dump())), p);
  ExpectSame(PopulationFromJson(ToJson(DefaultPopulation())), DefaultPopulation());
}

TEST(PopulationJsonTest, MissingKeyIsNamed) {
  nlohmann::json j = ToJson(NonDefaultPopulation());
  j.erase("time_gap_s");
  try {
    PopulationFromJson(j);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("time_gap_s"), std::string::npos) << e.what();
  }
  j = ToJson(NonDefaultPopulation());
  j["max_accel"].erase("stddev");
  try {
    PopulationFromJson(j);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("max_accel.stddev"), std::string::npos) << e.what();
  }
  j = ToJson(NonDefaultPopulation());
  j.erase("noise_lateral_m");
  EXPECT_THROW(PopulationFromJson(j), InputError);
  // truck_speed_factor came later: files without it keep the former constant.
  j = ToJson(NonDefaultPopulation());
  j.erase("truck_speed_factor");
  EXPECT_EQ(PopulationFromJson(j).truck_speed_factor, 0.92);
  j["truck_speed_factor"] = 0.0;
  EXPECT_THROW(PopulationFromJson(j), InputError);
  j = ToJson(NonDefaultPopulation());
  j.erase("lane_offset_sd_m");
  EXPECT_EQ(PopulationFromJson(j).lane_offset_sd_m, 0.0);
  j["lane_offset_sd_m"] = -0.1;
  EXPECT_THROW(PopulationFromJson(j), InputError);
  // So did the discrete lane choice: without it, MOBIL's deterministic rule.
  j = ToJson(NonDefaultPopulation());
  j.erase("change_choice_scale");
  j.erase("truck_threshold_extra");
  EXPECT_EQ(PopulationFromJson(j).change_choice_scale, 0.0);
  EXPECT_EQ(PopulationFromJson(j).truck_threshold_extra, 0.0);
  j["change_choice_scale"] = -0.1;
  EXPECT_THROW(PopulationFromJson(j), InputError);
  j["change_choice_scale"] = 0.1;
  j["truck_threshold_extra"] = std::nan("");
  EXPECT_THROW(PopulationFromJson(j), InputError);
}

TEST(PopulationJsonTest, MalformedValuesAreNamed) {
  nlohmann::json j = ToJson(NonDefaultPopulation());
  j["politeness"]["kind"] = "uniform";
  try {
    PopulationFromJson(j);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("politeness.kind"), std::string::npos) << e.what();
  }
  j = ToJson(NonDefaultPopulation());
  j["safe_braking"] = "strong";
  EXPECT_THROW(PopulationFromJson(j), InputError);
  j = ToJson(NonDefaultPopulation());
  j["time_gap_s"]["min"] = 5.0;  // above max
  try {
    PopulationFromJson(j);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("time_gap_s"), std::string::npos) << e.what();
  }
}

TEST(PopulationFileTest, SaveAndLoad) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "mpdm_population_test.json").string();
  SavePopulation(NonDefaultPopulation(), path);
  ExpectSame(LoadPopulation(path), NonDefaultPopulation());
  std::filesystem::remove(path);
}

TEST(PopulationFileTest, ErrorsNameTheFile) {
  EXPECT_THROW(LoadPopulation("/nonexistent/population.json"), FileError);
  const std::string path =
      (std::filesystem::temp_directory_path() / "mpdm_population_bad.json").string();
  {
    std::ofstream out(path);
    out << "{\"time_gap_s\": ";
  }
  try {
    LoadPopulation(path);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
  }
  {
    std::ofstream out(path);
    out << "{}";
  }
  try {
    LoadPopulation(path);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_NE(e.reason().find("desired_speed_factor"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace mpdm
