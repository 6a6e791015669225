#include "mpdm/calibration/fits.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

// --- IDM ---------------------------------------------------------------------------------------

// A leader that cruises, brakes into a slow stretch, crawls and speeds up again, so that every
// IDM parameter shapes part of the follower's response.
double LeaderSpeed(double t) {
  if (t < 20) return 20.0;
  if (t < 35) return 20.0 - (t - 20);  // -1 m/s^2 to 5 m/s
  if (t < 60) return 5.0 + 0.5 * std::sin(0.4 * (t - 35));
  if (t < 80) return 5.0 + 0.75 * (t - 60);  // +0.75 m/s^2 to 20 m/s
  return 20.0;
}

// The episode that a driver with `truth` produces behind that leader: own ballistic integration
// of mpdm::IdmAcceleration (not SimulateIdmGaps), positions with white noise of `noise_m`.
CarFollowingEpisode SyntheticEpisode(const IdmParams& truth, double noise_m, double seconds = 120) {
  const double dt = 0.1;
  const int n = static_cast<int>(seconds / dt) + 1;
  CarFollowingEpisode e;
  e.dt = dt;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, noise_m);
  double xl = 100.0;
  double vf = 20.0;
  double xf = xl - IdmEquilibriumGap(truth, vf);
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    const double vl = LeaderSpeed(t);
    e.leader_x.push_back(xl);
    e.leader_v.push_back(vl);
    e.follower_x.push_back(xf + (noise_m > 0 ? noise(rng) : 0.0));
    e.follower_v.push_back(vf);
    const double acc = IdmAcceleration(truth, vf, xl - xf, vl);
    const double v_next = std::max(0.0, vf + acc * dt);
    xf += 0.5 * (vf + v_next) * dt;  // exact for constant acceleration until the stop
    vf = v_next;
    xl += 0.5 * (vl + LeaderSpeed(t + dt)) * dt;
  }
  e.follower_x[0] = e.leader_x[0] - IdmEquilibriumGap(truth, 20.0);  // exact start
  return e;
}

const IdmParams kTruth{.v0 = 25.0, .T = 1.2, .s0 = 2.5, .a = 1.3, .b = 2.0, .delta = 4.0};

TEST(SimulateIdmGapsTest, ReproducesTheDriverThatMadeTheEpisode) {
  const CarFollowingEpisode e = SyntheticEpisode(kTruth, 0.0);
  const std::vector<double> gaps = SimulateIdmGaps(e, kTruth);
  ASSERT_EQ(gaps.size(), e.size());
  EXPECT_DOUBLE_EQ(gaps[0], e.Gap(0));
  for (std::size_t i = 0; i < e.size(); ++i) ASSERT_NEAR(gaps[i], e.Gap(i), 1e-6) << i;
}

TEST(SimulateIdmGapsTest, NeverReverses) {
  // A stopped leader 3 m ahead of a follower at 2 m/s: the follower stops and stays stopped.
  CarFollowingEpisode e;
  for (int i = 0; i < 300; ++i) {
    e.leader_x.push_back(3.0);
    e.leader_v.push_back(0.0);
    e.follower_x.push_back(0.0);
    e.follower_v.push_back(2.0);
  }
  const std::vector<double> gaps = SimulateIdmGaps(e, kTruth);
  for (std::size_t i = 1; i < gaps.size(); ++i) ASSERT_LE(gaps[i], gaps[i - 1] + 1e-12);
  EXPECT_GT(gaps.back(), 0.0);
  EXPECT_NEAR(gaps.back(), gaps[gaps.size() - 50], 1e-9);  // at rest
}

TEST(FitIdmTest, RecoversKnownParametersFromANoisyEpisode) {
  const CarFollowingEpisode e = SyntheticEpisode(kTruth, 0.05);
  const IdmParams start{.v0 = 32.0, .T = 1.6, .s0 = 1.5, .a = 0.8, .b = 1.2, .delta = 4.0};
  const IdmFit fit = FitIdm(e, start);
  EXPECT_TRUE(fit.converged);
  EXPECT_NEAR(fit.params.v0, kTruth.v0, 0.05 * kTruth.v0);
  EXPECT_NEAR(fit.params.T, kTruth.T, 0.05 * kTruth.T);
  EXPECT_NEAR(fit.params.s0, kTruth.s0, 0.10 * kTruth.s0);
  EXPECT_NEAR(fit.params.a, kTruth.a, 0.10 * kTruth.a);
  EXPECT_NEAR(fit.params.b, kTruth.b, 0.15 * kTruth.b);
  EXPECT_EQ(fit.params.delta, 4.0);
  // The residual is the position noise itself.
  EXPECT_LT(fit.rmse_gap_m, 0.07);
  EXPECT_GT(fit.initial_rmse_gap_m, 5 * fit.rmse_gap_m);
  EXPECT_LT(fit.relative_error, 0.01);
  EXPECT_EQ(fit.samples, e.size());
}

TEST(FitIdmTest, StaysInsideTheBounds) {
  const CarFollowingEpisode e = SyntheticEpisode(kTruth, 0.0, 60);
  IdmFitOptions options;
  options.upper.T = 0.8;  // the truth (1.2 s) is outside
  options.max_iterations = 20;
  const IdmFit fit = FitIdm(e, kTruth, options);
  EXPECT_LE(fit.params.T, 0.8);
  EXPECT_GE(fit.params.s0, options.lower.s0);
  EXPECT_LE(fit.iterations, 21);
}

TEST(FitIdmTest, RejectsMalformedEpisodes) {
  CarFollowingEpisode e;
  e.follower_x = {0, 1};
  e.follower_v = {10, 10};
  e.leader_x = {20};
  e.leader_v = {10, 10};
  EXPECT_THROW(FitIdm(e, kTruth), std::invalid_argument);
}

// --- Lane-change profile -----------------------------------------------------------------------

TEST(SigmoidTest, DerivedQuantitiesHaveTheirClosedForms) {
  const SigmoidFit s{.y0 = 0, .dy = 3.6, .tc = 0, .tau = 0.9};
  EXPECT_NEAR(s.At(0), 1.8, 1e-12);
  // 5 % and 95 % of the shift are reached at tc -+ tau ln 19.
  EXPECT_NEAR(s.At(-0.9 * std::log(19.0)), 0.05 * 3.6, 1e-12);
  EXPECT_NEAR(s.DurationS(), 2 * 0.9 * std::log(19.0), 1e-12);
  EXPECT_NEAR(s.PeakLateralSpeed(), 1.0, 1e-12);
  // Peak acceleration against a numerical second derivative.
  double peak = 0;
  const double h = 1e-3;
  for (double t = -5; t <= 5; t += 1e-3) {
    peak = std::max(peak, std::fabs(s.At(t + h) - 2 * s.At(t) + s.At(t - h)) / (h * h));
  }
  EXPECT_NEAR(s.PeakLateralAccel(), peak, 1e-4);
}

TEST(SigmoidTest, FitRecoversAKnownDuration) {
  const SigmoidFit truth{.y0 = -5.5, .dy = 3.7, .tc = 0.4, .tau = 0.8};
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::vector<double> t, y;
  for (int i = -60; i <= 60; ++i) {
    t.push_back(0.1 * i);
    y.push_back(truth.At(0.1 * i) + noise(rng));
  }
  const SigmoidFit fit = FitSigmoid(t, y, 0.0);
  EXPECT_TRUE(fit.converged);
  EXPECT_NEAR(fit.DurationS(), truth.DurationS(), 0.15);  // 4.71 s
  EXPECT_NEAR(fit.tc, 0.4, 0.05);
  EXPECT_NEAR(fit.dy, 3.7, 0.05);
  EXPECT_NEAR(fit.y0, -5.5, 0.05);
  EXPECT_NEAR(fit.rmse_m, 0.03, 0.01);
  EXPECT_EQ(fit.samples, 121u);
}

// A single track whose centre moves left by one lane along a logistic around frame 200.
Recording LaneChangeRecording(double tau) {
  Recording rec;
  rec.source = "synthetic";
  Track track;
  track.vehicle_id = 42;
  track.length = 4.5;
  for (int f = 100; f < 300; ++f) {
    TrackPoint p;
    p.frame = f;
    const double t = (f - 200) * 0.1;
    const double s = 1.0 / (1.0 + std::exp(-t / tau));
    p.x = 10.0 * t;
    p.y = -5.5 + 3.6 * s;
    p.vx = 10.0;
    p.vy = 3.6 * s * (1 - s) / tau;
    p.lane_id = p.y > -3.7 ? 1 : 2;
    track.points.push_back(p);
  }
  rec.tracks.push_back(track);
  return rec;
}

TEST(AnalyseLaneChangesTest, MeasuresDurationAndLateralSpeedAtTheCrossing) {
  const Recording rec = LaneChangeRecording(0.7);
  const std::vector<LaneCrossing> crossings = {{0, 200, 2, 1}};
  const auto obs = AnalyseLaneChanges(rec, crossings);
  ASSERT_EQ(obs.size(), 1u);
  EXPECT_TRUE(obs[0].accepted) << obs[0].rejected_because;
  EXPECT_EQ(obs[0].vehicle_id, 42);
  EXPECT_NEAR(obs[0].fit.DurationS(), 2 * 0.7 * std::log(19.0), 0.01);
  EXPECT_NEAR(obs[0].lateral_speed_at_crossing_mps, 3.6 / (4 * 0.7), 1e-9);
  // A right change recorded as such disagrees with the leftward motion: rejected.
  const auto wrong = AnalyseLaneChanges(rec, {{0, 200, 1, 2}});
  EXPECT_FALSE(wrong[0].accepted);
  // Too close to the end of the track.
  const auto edge = AnalyseLaneChanges(rec, {{0, 290, 2, 1}});
  EXPECT_FALSE(edge[0].accepted);
  EXPECT_EQ(edge[0].rejected_because, "too little track around the crossing");
}

// --- Gap acceptance, statistics, noise ----------------------------------------------------------

TEST(FitLogNormalTest, ClosedFormOnAHandMadeSample) {
  const double e = std::exp(1.0);
  const std::vector<double> x = {1.0, e, e * e, 0.0, -2.0};
  const LogNormalFit f = FitLogNormal(x);
  EXPECT_EQ(f.n, 3u);
  EXPECT_EQ(f.excluded, 2u);
  EXPECT_NEAR(f.mu, 1.0, 1e-12);
  EXPECT_NEAR(f.sigma, std::sqrt(2.0 / 3.0), 1e-12);  // MLE: 1/n
  EXPECT_NEAR(f.Median(), e, 1e-12);
  EXPECT_NEAR(f.Mean(), std::exp(1.0 + 1.0 / 3.0), 1e-12);
  // ln L = -sum ln x - n ln sigma - n/2 ln 2 pi - n/2.
  EXPECT_NEAR(
      f.log_likelihood,
      -3.0 - 3 * std::log(std::sqrt(2.0 / 3.0)) - 1.5 * std::log(2 * std::numbers::pi) - 1.5,
      1e-12);
}

TEST(FitLogNormalTest, RecoversKnownParameters) {
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> d(2.0, 0.5);
  std::vector<double> x;
  for (int i = 0; i < 20000; ++i) x.push_back(d(rng));
  const LogNormalFit f = FitLogNormal(x);
  EXPECT_NEAR(f.mu, 2.0, 0.01);
  EXPECT_NEAR(f.sigma, 0.5, 0.01);
  EXPECT_NEAR(f.StdDev(), std::exp(2.0 + 0.125) * std::sqrt(std::exp(0.25) - 1), 0.1);
  // The 84.13 % quantile of a log-normal is exp(mu + sigma).
  EXPECT_NEAR(f.Quantile(0.841344746), std::exp(f.mu + f.sigma), 1e-6);
  EXPECT_NEAR(f.Quantile(0.5), f.Median(), 1e-9);
  EXPECT_THROW(FitLogNormal(std::vector<double>{1.0}), std::invalid_argument);
}

TEST(MeasurementNoiseTest, WhiteNoiseShowsAsItsStandardDeviationTimesTheResidualFactor) {
  // Quadratic motion (reproduced exactly by the smoothing) plus white noise: the residual
  // variance is sigma^2 (1 - c0), c0 = 167/1105 the centre weight of the 15-sample quadratic
  // Savitzky-Golay filter, so the residual sd is 0.921 sigma.
  NgsimTable t;
  t.source = "noise";
  std::mt19937_64 rng(9);
  const double sigma_lon = 0.2, sigma_lat = 0.05;  // m
  std::normal_distribution<double> lon(0.0, sigma_lon), lat(0.0, sigma_lat);
  for (int v = 0; v < 40; ++v) {
    for (int f = 0; f < 400; ++f) {
      NgsimRow r;
      r.vehicle_id = v;
      r.frame_id = 10 + f;
      const double s = f * 0.1;
      r.local_y = (5.0 + 12.0 * s + 0.3 * s * s + lon(rng)) / kFeetToMeters;
      r.local_x = (6.0 + 0.01 * s + lat(rng)) / kFeetToMeters;
      t.rows.push_back(r);
    }
  }
  const NoiseEstimate n = EstimateMeasurementNoise(t, 7);
  EXPECT_EQ(n.vehicles, 40u);
  EXPECT_EQ(n.samples, 16000u);
  const double factor = std::sqrt(1.0 - 167.0 / 1105.0);
  EXPECT_NEAR(n.longitudinal_m, factor * sigma_lon, 0.03 * factor * sigma_lon);
  EXPECT_NEAR(n.lateral_m, factor * sigma_lat, 0.03 * factor * sigma_lat);
}

}  // namespace
}  // namespace mpdm
