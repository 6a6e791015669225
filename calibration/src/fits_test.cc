#include "mpdm/calibration/fits.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"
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

// --- Critical gaps ---------------------------------------------------------------------------

double LogNormalCdfRef(double x, double mu, double sigma) {
  return 0.5 * std::erfc(-(std::log(x) - mu) / (sigma * std::numbers::sqrt2));
}

TEST(CriticalGapTest, OneGapAndOneRejectionIsTroutbecksDifference) {
  // No lead vehicle (lead gap +infinity) leaves only the lag gap: F(a) - F(r).
  const CriticalGapParams p{.lead_mu = 2.0, .lead_sigma = 0.5, .lag_mu = 2.5, .lag_sigma = 0.4};
  const double inf = std::numeric_limits<double>::infinity();
  const GapObservation o{{inf, 20.0}, {{inf, 9.0}}};
  EXPECT_NEAR(CriticalGapLikelihood(o, p),
              LogNormalCdfRef(20.0, 2.5, 0.4) - LogNormalCdfRef(9.0, 2.5, 0.4), 1e-12);
  // Without rejections it is the probability that both critical gaps fit the accepted ones.
  const GapObservation only{{12.0, 20.0}, {}};
  EXPECT_NEAR(CriticalGapLikelihood(only, p),
              LogNormalCdfRef(12.0, 2.0, 0.5) * LogNormalCdfRef(20.0, 2.5, 0.4), 1e-12);
  // A rejected gap at least as large in both is explained by no driver.
  EXPECT_EQ(CriticalGapLikelihood({{12.0, 20.0}, {{13.0, 25.0}}}, p), 0.0);
}

TEST(CriticalGapTest, StaircaseProbabilityMatchesMonteCarlo) {
  const CriticalGapParams p{.lead_mu = 2.2, .lead_sigma = 0.6, .lag_mu = 2.4, .lag_sigma = 0.5};
  // Rejections that overlap, dominate one another and exceed the accepted gap in one coordinate.
  const GapObservation o{{18.0, 22.0},
                         {{25.0, 6.0}, {10.0, 15.0}, {8.0, 12.0}, {4.0, 30.0}, {-2.0, 40.0}}};
  std::mt19937_64 rng(7);
  std::normal_distribution<double> z;
  const int n = 400000;
  int inside = 0;
  for (int i = 0; i < n; ++i) {
    const double cl = std::exp(p.lead_mu + p.lead_sigma * z(rng));
    const double cg = std::exp(p.lag_mu + p.lag_sigma * z(rng));
    bool ok = cl <= o.accepted.lead_m && cg <= o.accepted.lag_m;
    for (const GapPair& r : o.rejected) ok = ok && !(cl <= r.lead_m && cg <= r.lag_m);
    inside += ok ? 1 : 0;
  }
  const double mc = static_cast<double>(inside) / n;
  EXPECT_NEAR(CriticalGapLikelihood(o, p), mc, 4 * std::sqrt(mc * (1 - mc) / n));
}

// Drivers with known critical gaps meet random gaps until one fits both of theirs.
std::vector<GapObservation> SimulateGapChoices(const CriticalGapParams& truth, int drivers,
                                               std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z;
  std::lognormal_distribution<double> offered(std::log(15.0), 0.7);
  std::vector<GapObservation> out;
  for (int d = 0; d < drivers; ++d) {
    const double cl = std::exp(truth.lead_mu + truth.lead_sigma * z(rng));
    const double cg = std::exp(truth.lag_mu + truth.lag_sigma * z(rng));
    GapObservation o;
    for (int k = 0; k < 200; ++k) {
      const GapPair g{offered(rng), offered(rng)};
      if (g.lead_m >= cl && g.lag_m >= cg) {
        o.accepted = g;
        out.push_back(o);
        break;
      }
      o.rejected.push_back(g);
    }
  }
  return out;
}

TEST(CriticalGapTest, RecoversKnownCriticalGapsWhereAcceptedGapsAloneOverstateThem) {
  const CriticalGapParams truth{
      .lead_mu = std::log(8.0), .lead_sigma = 0.45, .lag_mu = std::log(12.0), .lag_sigma = 0.35};
  const std::vector<GapObservation> obs = SimulateGapChoices(truth, 1500, 11);
  const CriticalGapFit fit = FitCriticalGaps(obs);
  EXPECT_TRUE(fit.converged);
  EXPECT_EQ(fit.inconsistent, 0u);
  EXPECT_EQ(fit.drivers, obs.size());
  EXPECT_GT(fit.with_rejected, obs.size() / 2);
  EXPECT_NEAR(fit.lead_median(), 8.0, 0.6);
  EXPECT_NEAR(fit.lag_median(), 12.0, 0.8);
  EXPECT_NEAR(fit.params.lead_sigma, 0.45, 0.08);
  EXPECT_NEAR(fit.params.lag_sigma, 0.35, 0.08);
  // The accepted gaps alone put the medians well above the critical ones.
  std::vector<double> lead;
  for (const GapObservation& o : obs) lead.push_back(o.accepted.lead_m);
  EXPECT_GT(FitLogNormal(lead).Median(), 1.3 * 8.0);
  // The optimum beats the truth only by sampling noise, and beats a shifted guess clearly.
  const auto mean_log_l = [&](const CriticalGapParams& q) {
    double s = 0;
    for (const GapObservation& o : obs) s += std::log(CriticalGapLikelihood(o, q));
    return s;
  };
  EXPECT_NEAR(fit.log_likelihood, mean_log_l(fit.params), 1e-6 * std::fabs(fit.log_likelihood));
  EXPECT_GE(fit.log_likelihood, mean_log_l(truth) - 1e-6);
  CriticalGapParams off = truth;
  off.lead_mu += 0.3;
  EXPECT_GT(fit.log_likelihood, mean_log_l(off) + 10);
}

TEST(CriticalGapTest, InconsistentDriversAreCountedAndTooFewAreRefused) {
  std::vector<GapObservation> obs = SimulateGapChoices(
      {.lead_mu = 2.0, .lead_sigma = 0.4, .lag_mu = 2.3, .lag_sigma = 0.4}, 40, 3);
  obs.push_back({{10.0, 10.0}, {{11.0, 12.0}}});
  obs.push_back({{-1.0, 10.0}, {}});
  const CriticalGapFit fit = FitCriticalGaps(obs);
  EXPECT_EQ(fit.inconsistent, 1u);
  EXPECT_EQ(fit.non_positive, 1u);
  EXPECT_EQ(fit.drivers, obs.size() - 2);
  EXPECT_THROW(FitCriticalGaps(std::span(obs).first(5)), std::invalid_argument);
}

// --- AR(1) wander -------------------------------------------------------------------------------

TEST(Ar1Test, RecoversAKnownProcessAndIgnoresEachSeriesOwnOffset) {
  const double phi = 0.92, sigma_e = 0.05, dt = 0.2;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> z;
  std::vector<std::vector<double>> series;
  for (int s = 0; s < 60; ++s) {
    const double offset = 0.3 * z(rng);  // a driver's steady place in its lane
    double x = sigma_e / std::sqrt(1 - phi * phi) * z(rng);
    std::vector<double> v;
    for (int k = 0; k < 500; ++k) {
      v.push_back(offset + x);
      x = phi * x + sigma_e * z(rng);
    }
    series.push_back(v);
  }
  const Ar1Fit fit = FitAr1(series, dt);
  EXPECT_EQ(fit.series, 60u);
  EXPECT_EQ(fit.samples, 60u * 499u);
  // Removing each series' mean biases phi down by about (1 + 3 phi) / n (Kendall 1954).
  EXPECT_NEAR(fit.phi, phi - (1 + 3 * phi) / 500.0, 0.01);
  EXPECT_NEAR(fit.sigma_e, sigma_e, 0.003);
  EXPECT_NEAR(fit.offset_sd_m, 0.3, 0.08);
  EXPECT_NEAR(fit.centred_sd_m, sigma_e / std::sqrt(1 - phi * phi), 0.02);
  EXPECT_NEAR(fit.mean_duration_s, 499 * dt, 1e-9);
  EXPECT_NEAR(fit.CorrelationTimeS(), -dt / std::log(fit.phi), 1e-12);
  EXPECT_NEAR(fit.StationarySd(), fit.sigma_e / std::sqrt(1 - fit.phi * fit.phi), 1e-12);
  EXPECT_THROW(FitAr1(series, 0.0), std::invalid_argument);
  EXPECT_THROW(FitAr1({{1.0, 2.0}}, dt), std::invalid_argument);
}

// A highD table of `vehicles` cars at 5 Hz in lane 1 of direction 2, weaving smoothly, whose
// velocities carry AR(1) errors of known sd and correlation per axis and whose numbers are
// rounded to the release's 0.01.
HighDTable WeavingTable(int vehicles, double sd_x, double rho_x, double sd_y, double rho_y) {
  const auto grid = [](double v) { return std::round(v * 100.0) / 100.0; };
  HighDTable t;
  t.source = "synthetic";
  t.meta.frame_rate = 5.0;
  t.meta.lower_lane_markings = {14.0, 18.0};
  std::mt19937_64 rng(17);
  std::normal_distribution<double> z(0.0, 1.0);
  for (int id = 1; id <= vehicles; ++id) {
    HighDTrackMeta m;
    m.id = id;
    m.width = 4.5;
    m.height = 1.9;
    m.initial_frame = 1;
    m.final_frame = 100;
    m.num_frames = 100;
    m.driving_direction = 2;
    t.tracks_meta.push_back(m);
    const double v0 = 25.0 + id % 7, phase = 0.1 * id;
    double ex = 0, ey = 0;
    for (int f = 1; f <= 100; ++f) {
      const double time = (f - 1) / 5.0;
      ex = f == 1 ? sd_x * z(rng) : rho_x * ex + std::sqrt(1 - rho_x * rho_x) * sd_x * z(rng);
      ey = f == 1 ? sd_y * z(rng) : rho_y * ey + std::sqrt(1 - rho_y * rho_y) * sd_y * z(rng);
      HighDTrackRow r;
      r.frame = f;
      r.id = id;
      r.width = m.width;
      r.height = m.height;
      r.x = grid(v0 * time - 2.25);
      r.y = grid(16.0 + 0.4 * std::sin(0.3 * time + phase) - 0.95);
      r.vx = grid(v0 + ex);
      r.vy = grid(0.12 * std::cos(0.3 * time + phase) + ey);
      t.rows.push_back(r);
    }
  }
  return t;
}

TEST(VelocityErrorTest, RecoversTheTrackingErrorUnderTheReleasesRounding) {
  const std::vector<Recording> recs =
      BuildHighDRecordings(WeavingTable(400, 0.08, 0.35, 0.012, 0.78));
  const VelocityErrorFit fit = FitVelocityError(recs);
  EXPECT_EQ(fit.residuals, 400u * 98u);
  EXPECT_NEAR(fit.sd_longitudinal, 0.08, 0.08 * 0.05);
  EXPECT_NEAR(fit.correlation_longitudinal, 0.35, 0.05);
  EXPECT_NEAR(fit.sd_lateral, 0.012, 0.012 * 0.05);
  EXPECT_NEAR(fit.correlation_lateral, 0.78, 0.05);
  // Uncorrected, the positions' rounding alone would read as 0.0102 m/s of lateral error.
  EXPECT_GT(fit.residual_sd_lateral, 0.015);
  // Without error, only the rounding is left, and it is all removed.
  const VelocityErrorFit exact =
      FitVelocityError(BuildHighDRecordings(WeavingTable(50, 0, 0, 0, 0)));
  EXPECT_LT(exact.sd_lateral, 0.002);
  EXPECT_NEAR(exact.residual_sd_lateral, std::sqrt(0.0001 / (24 * 0.04) + 0.0001 / 12), 0.001);
}

TEST(VelocityErrorTest, SkipsWhatHasNoFileFramesAndRefusesTooLittle) {
  std::vector<Recording> recs = BuildHighDRecordings(WeavingTable(1, 0.1, 0, 0.1, 0));
  EXPECT_THROW(FitVelocityError(recs), std::invalid_argument);  // 98 residuals
  recs[0].format = RecordingFormat::kNgsim;
  EXPECT_THROW(FitVelocityError(recs), std::invalid_argument);
  EXPECT_THROW(FitVelocityError(BuildHighDRecordings(WeavingTable(5, 0, 0, 0, 0)), -1.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
