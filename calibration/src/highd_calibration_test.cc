#include "mpdm/calibration/highd_calibration.h"

#include <cmath>
#include <exception>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/highd_recording.h"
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
    g.minutes = 20;
    g.seed = 3;
    g.population = DefaultPopulation();
    g.population.truck_speed_factor = 0.75;
    g.population.desired_speed_factor = Distribution::Normal(1.0, 0.08, 0.8, 1.2);
    g.population.noise_longitudinal_m = 0;
    g.population.noise_lateral_m = 0;
    g.population.velocity_error_longitudinal_mps = 0.06;
    g.population.velocity_error_longitudinal_correlation = 0.4;
    g.population.velocity_error_lateral_mps = 0.02;
    g.population.velocity_error_lateral_correlation = 0.7;
    population_ = new DriverPopulation(g.population);
    free_flow_speed_ = scenario.free_flow_speed;
    recordings_ = new std::vector<Recording>(BuildHighDRecordings(
        RecordAsHighD(GenerateTraffic(scenario, g), scenario, g.population, g.seed)));
    HighDCalibrationOptions options;
    options.idm.max_episodes = 150;
    // An exception here would only skip the tests (ctest counts a skip as no failure): each test
    // fails on it instead.
    try {
      result_ = new HighDCalibrationResult(
          CalibrateOnRecordings(*recordings_, *recordings_, {}, options));
    } catch (const std::exception& e) {
      error_ = new std::string(e.what());
    }
  }
  void SetUp() override {
    if (error_ != nullptr) FAIL() << "the calibration threw: " << *error_;
    ASSERT_NE(result_, nullptr);
  }
  static void TearDownTestSuite() {
    delete result_;
    delete error_;
    delete recordings_;
    delete population_;
  }
  static DriverPopulation* population_;
  static std::vector<Recording>* recordings_;
  static HighDCalibrationResult* result_;
  static std::string* error_;
  static double free_flow_speed_;
};
DriverPopulation* CalibrateOnGeneratedTraffic::population_ = nullptr;
std::vector<Recording>* CalibrateOnGeneratedTraffic::recordings_ = nullptr;
HighDCalibrationResult* CalibrateOnGeneratedTraffic::result_ = nullptr;
std::string* CalibrateOnGeneratedTraffic::error_ = nullptr;
double CalibrateOnGeneratedTraffic::free_flow_speed_ = 0;

TEST_F(CalibrateOnGeneratedTraffic, FreeSpeedsAreTheDesiredSpeedsOfCarsAndTrucks) {
  const HighDCalibrationReport& r = result_->report;
  // IDM cruises below v0 even free ((v/v0)^4 and a leader 100 m ahead), so the free speeds are a
  // few per cent low; the simulated correction brings the desired speeds back to the truth.
  EXPECT_LT(result_->reference_speed_mps, free_flow_speed_);
  EXPECT_GT(result_->reference_speed_mps, 0.85 * free_flow_speed_);
  EXPECT_GT(r.free_speed.correction, 1.0);
  // Within 5 %: both medians (the measured one and the simulated correction's) come from a few
  // hundred free cars, the simulation's path differs between builds (the sanitizer build 2.1 %
  // off on 2026-12-17, Release within 2 %), and the check drives the IDM fitted to these 20
  // minutes, which they hardly constrain (s0 10-11 m against the true 2.5 m): its free cars
  // cruise further below v0 than the truth's. Recorded as highD, 3.2 % high (2026-12-24,
  // Release; 12 minutes gave 4.0 %, 5.6 % in the sanitizer build).
  EXPECT_NEAR(result_->reference_speed_mps * result_->population.desired_speed_factor.mean,
              free_flow_speed_, 0.05 * free_flow_speed_);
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
  // The correction by simulation scales the measured durations (5-95 % of the motion) until
  // generated ones measure alike; the population's planned mean must come back. (For these
  // drivers the measured median, 4.66 s from 71 changes, is already close to the planned 4.5 s,
  // and the corrected mean is 4.36 s; on highD the correction is 0.83. Over 12 minutes, 39
  // changes left the corrected mean 11 % short.)
  ASSERT_FALSE(r.duration_correction.simulated_median_s.empty());
  EXPECT_NEAR(result_->population.lane_change_duration_s.mean, mean, 0.1 * mean);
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

TEST_F(CalibrateOnGeneratedTraffic, LaneChoiceFollowsMobilAndItsRateIsMatchedBySimulation) {
  // These drivers change lanes by MOBIL's rule: its terms must explain their choices better than
  // a constant rate, on vehicles the fit did not see.
  const LaneChoiceReport& lc = result_->report.lane_choice;
  ASSERT_EQ(lc.models.size(), 4u);
  EXPECT_EQ(lc.models[0].model, LaneChoiceModel::kRate);
  EXPECT_GT(lc.models[2].held_out_log_likelihood, lc.models[0].held_out_log_likelihood);
  EXPECT_GT(lc.fit_change_share, 0.0);
  const DriverPopulation& p = result_->population;
  ASSERT_GT(p.change_choice_scale, 0.0);
  EXPECT_EQ(p.politeness.kind, Distribution::Kind::kConstant);
  // The correction stops once a round comes within 5 % of the measured share; each round it
  // takes brings the share closer.
  const std::vector<double>& shares = lc.simulated_change_share;
  ASSERT_FALSE(shares.empty());
  const auto off = [&](double share) { return std::fabs(std::log(share / lc.fit_change_share)); };
  if (shares.size() == 1) {
    EXPECT_LT(off(shares[0]), std::log(1.05));
  } else {
    EXPECT_LT(off(shares.back()), off(shares.front()));
  }
}

TEST_F(CalibrateOnGeneratedTraffic, WanderIsTheGeneratorsSmoothSinusoid) {
  // Each driver weaves on a sinusoid (amplitude about 0.25 m, periods of 8-20 s): deterministic
  // and smooth, so at the file's 0.2 s an AR(1) finds phi at about 1 and an innovation of about
  // the sinusoid's step (0.25 m x 2 pi / 12 s x 0.2 s = 0.026 m at most), and the population
  // still gets a finite wander from the samples' spread.
  const Ar1Fit& w = result_->report.wander;
  EXPECT_NEAR(w.dt, 0.2, 1e-12);
  EXPECT_GT(w.phi, 0.95);
  EXPECT_LT(w.phi, 1.01);
  EXPECT_LT(w.sigma_e, 0.025);
  EXPECT_GT(w.centred_sd_m, 0.02);
  EXPECT_LT(w.centred_sd_m, 0.3);
  EXPECT_TRUE(std::isfinite(result_->population.wander_amplitude_m));
  EXPECT_TRUE(std::isfinite(result_->population.wander_period_s));
}

TEST_F(CalibrateOnGeneratedTraffic, TheRecordingsVelocityErrorComesBackAndIntoThePopulation) {
  // Recorded with a known AR(1) error per axis, to the release's 0.01: the fit removes the
  // rounding and finds the error, and the population takes it.
  const VelocityErrorFit& v = result_->report.velocity_error;
  EXPECT_GT(v.residuals, 10000u);
  EXPECT_NEAR(v.sd_longitudinal, 0.06, 0.006);
  EXPECT_NEAR(v.correlation_longitudinal, 0.4, 0.06);
  EXPECT_NEAR(v.sd_lateral, 0.02, 0.002);
  EXPECT_NEAR(v.correlation_lateral, 0.7, 0.06);
  EXPECT_EQ(result_->population.velocity_error_lateral_mps, v.sd_lateral);
  EXPECT_EQ(result_->population.velocity_error_longitudinal_correlation,
            v.correlation_longitudinal);
}

TEST(LaneChoiceOnGeneratedTraffic, FindsTheKnownChoiceWithinTheReadingsAttenuation) {
  // Drivers who choose their lane by a known logit, read back as real traffic is. The reading
  // judges every driver with one IDM and one desired speed per class while each has its own, so
  // the fit is noisier than the truth (attenuation: a larger scale, 0.69-0.73 here) and leans on
  // the others' terms; the keep-right bias and the base rate come back.
  ScenarioSpec scenario = MakeScenario("highd-free");
  GeneratorOptions g;
  g.minutes = 60;
  g.seed = 5;
  g.population = DefaultPopulation();
  g.population.politeness = Distribution::Constant(0.3);
  g.population.change_threshold = Distribution::Constant(1.5);
  g.population.bias_right = 0.2;
  g.population.change_choice_scale = 0.5;
  g.population.noise_longitudinal_m = 0;
  g.population.noise_lateral_m = 0;
  const DriverPopulation& p = g.population;
  LaneChoiceOptions o;
  o.idm = {.v0 = scenario.free_flow_speed,
           .T = p.time_gap_s.mean,
           .s0 = p.jam_distance_m.mean,
           .a = p.max_accel.mean,
           .b = p.comfortable_decel.mean,
           .delta = p.idm_delta};
  o.car_desired_speed_mps = scenario.free_flow_speed;
  o.truck_desired_speed_mps = scenario.free_flow_speed * p.truck_speed_factor;
  std::vector<LaneChoiceObservation> obs;
  int group = 0;
  for (const Recording& r : BuildRecordings(GenerateTraffic(scenario, g).table)) {
    const std::vector<LaneChoiceObservation> x =
        LaneChoiceObservations(TrafficIndex(r), FindLaneCrossings(r), o, group++);
    obs.insert(obs.end(), x.begin(), x.end());
  }
  for (std::size_t i = 0; i < obs.size(); ++i) obs[i].group = static_cast<int>(4 * i / obs.size());
  const LaneChoiceComparison rate = CrossValidateLaneChoice(obs, LaneChoiceModel::kRate);
  const LaneChoiceComparison mobil = CrossValidateLaneChoice(obs, LaneChoiceModel::kMobil);
  ASSERT_GT(mobil.fit.changes, 150u);
  EXPECT_GT(mobil.held_out_log_likelihood, rate.held_out_log_likelihood + 50.0);
  ASSERT_TRUE(mobil.fit.has_mobil);
  const MobilChoiceParams& m = mobil.fit.mobil;
  EXPECT_GT(m.scale, 0.5);
  EXPECT_LT(m.scale, 0.5 * 1.7);
  EXPECT_NEAR(m.bias_right, 0.2, 0.15);
  EXPECT_GT(m.politeness, 0.2);
  EXPECT_LT(m.politeness, 1.0);
  // The log-odds of a change at no gain, threshold / scale: 3 in truth.
  EXPECT_NEAR(m.threshold / m.scale, 3.0, 1.0);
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
