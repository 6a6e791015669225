#include "mpdm/calibration/highd_calibration.h"

#include <cmath>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {
namespace {

// Generated traffic of a known population, calibrated as highD would be: what the drivers were
// given must come back where the calibration can see it.
class CalibrateOnGeneratedTraffic : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ScenarioSpec scenario = MakeScenario("highd-free");
    scenario.truck_share = 0.25;
    GeneratorOptions g;
    g.minutes = 12;
    g.seed = 3;
    g.population = DefaultPopulation();
    g.population.truck_speed_factor = 0.75;
    g.population.desired_speed_factor = Distribution::Normal(1.0, 0.08, 0.8, 1.2);
    g.population.noise_longitudinal_m = 0;
    g.population.noise_lateral_m = 0;
    population_ = new DriverPopulation(g.population);
    free_flow_speed_ = scenario.free_flow_speed;
    recordings_ = new std::vector<Recording>(BuildRecordings(GenerateTraffic(scenario, g).table));
    HighDCalibrationOptions options;
    options.idm.max_episodes = 150;
    result_ =
        new HighDCalibrationResult(CalibrateOnRecordings(*recordings_, *recordings_, {}, options));
  }
  static void TearDownTestSuite() {
    delete result_;
    delete recordings_;
    delete population_;
  }
  static DriverPopulation* population_;
  static std::vector<Recording>* recordings_;
  static HighDCalibrationResult* result_;
  static double free_flow_speed_;
};
DriverPopulation* CalibrateOnGeneratedTraffic::population_ = nullptr;
std::vector<Recording>* CalibrateOnGeneratedTraffic::recordings_ = nullptr;
HighDCalibrationResult* CalibrateOnGeneratedTraffic::result_ = nullptr;
double CalibrateOnGeneratedTraffic::free_flow_speed_ = 0;

TEST_F(CalibrateOnGeneratedTraffic, FreeSpeedsAreTheDesiredSpeedsOfCarsAndTrucks) {
  const HighDCalibrationReport& r = result_->report;
  // IDM cruises below v0 even free ((v/v0)^4 and a leader 100 m ahead), so the free speeds are a
  // few per cent low; the simulated correction brings the desired speeds back to the truth.
  EXPECT_LT(result_->reference_speed_mps, free_flow_speed_);
  EXPECT_GT(result_->reference_speed_mps, 0.85 * free_flow_speed_);
  EXPECT_GT(r.free_speed.correction, 1.0);
  // Within 4 %: both medians (the measured one and the simulated correction's) come from a few
  // hundred free cars, and the simulation's path differs between builds (the
  // sanitizer build 2.1 % off on 2026-12-17, Release within 2 %).
  EXPECT_NEAR(result_->reference_speed_mps * result_->population.desired_speed_factor.mean,
              free_flow_speed_, 0.04 * free_flow_speed_);
  EXPECT_NEAR(result_->population.truck_speed_factor, 0.75, 0.05);
  EXPECT_NEAR(result_->population.desired_speed_factor.stddev /
                  result_->population.desired_speed_factor.mean,
              0.08, 0.03);
  EXPECT_NEAR(r.free_speed.truck_share, 0.25, 0.05);
  // The generator keeps trucks out of lane 1.
  ASSERT_EQ(r.free_speed.lanes.front(), 1);
  EXPECT_LT(r.free_speed.truck_lane_share.front(), 0.05);
  EXPECT_GT(r.free_speed.car_lane_share.front(), 0.05);
}

TEST_F(CalibrateOnGeneratedTraffic, LaneChangesAndGapsAreFoundAndFitted) {
  const HighDCalibrationReport& r = result_->report;
  EXPECT_GT(r.lane_changes.accepted, 20u);
  // Generated lane changes keep to the population's duration range (5-95 % of the path is
  // shorter than the whole path, tracking stretches it; within a factor of 1.5 either way).
  const double mean = population_->lane_change_duration_s.mean;
  EXPECT_GT(r.lane_changes.duration_s.median, mean / 1.5);
  EXPECT_LT(r.lane_changes.duration_s.median, mean * 1.5);
  // Critical gaps below the accepted ones, as every driver's own minimum is.
  ASSERT_GT(r.critical_gaps.drivers, 10u);
  EXPECT_LT(r.critical_gaps.lag_median(), r.accepted_lag.Median());
  EXPECT_TRUE(std::isfinite(r.critical_gaps.log_likelihood));
  // The rates add up to the lane changes and vehicle-km of the samples.
  double km = 0;
  std::size_t changes = 0;
  for (const LaneChangeRateCell& c : r.rates.per_lane) {
    km += c.vehicle_km;
    changes += c.lane_changes;
  }
  EXPECT_EQ(changes, result_->fit_samples.lane_changes);
  EXPECT_NEAR(km, result_->fit_samples.vehicle_km, 0.02 * km);
}

TEST_F(CalibrateOnGeneratedTraffic, WanderIsTheGeneratorsSmoothSinusoid) {
  // Each driver weaves on a sinusoid (amplitude about 0.25 m, periods of 8-20 s): deterministic
  // and smooth, so at 0.1 s an AR(1) finds phi at about 1 and next to no innovation, and the
  // population still gets a finite wander from the samples' spread.
  const Ar1Fit& w = result_->report.wander;
  EXPECT_GT(w.phi, 0.95);
  EXPECT_LT(w.phi, 1.01);
  EXPECT_LT(w.sigma_e, 0.01);
  EXPECT_GT(w.centred_sd_m, 0.02);
  EXPECT_LT(w.centred_sd_m, 0.3);
  EXPECT_TRUE(std::isfinite(result_->population.wander_amplitude_m));
  EXPECT_TRUE(std::isfinite(result_->population.wander_period_s));
}

TEST(CalibrateHighDTest, WithoutHighDSourcesItSaysSo) {
  CalibrationSources none;
  EXPECT_THROW(CalibrateHighD("/nonexistent", none), InputError);
  none.highd.fit = {"highd/99_tracks.csv.gz"};
  EXPECT_THROW(CalibrateHighD("/nonexistent", none), FileError);
  EXPECT_THROW(CalibrateOnRecordings({}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
