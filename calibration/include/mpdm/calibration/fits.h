#pragma once
// The fits of the calibration (calibration.h runs them on the data): IDM per car-following
// episode (Kesting & Treiber 2008), the logistic lateral profile of a lane change, log-normal gap
// distributions, and the measurement noise of raw positions. Each is tested on synthetic data
// with known parameters (fits_test.cc).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mpdm/calibration/car_following_data.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/common/recording.h"
#include "mpdm/policies/idm.h"

namespace mpdm {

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
// Gap distributions and measurement noise.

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

// One-sample Kolmogorov-Smirnov distance of the positive finite samples to `fit`.
double LogNormalKsDistance(std::vector<double> samples, const LogNormalFit& fit);

struct NoiseEstimate {
  double longitudinal_m = 0, lateral_m = 0;  // RMS residual around the smoothing
  std::size_t vehicles = 0, samples = 0;
};
// Residual standard deviation of raw Local_Y / Local_X (converted to m) around their
// Savitzky-Golay smoothing with `half_window`, pooled over every contiguous track of at least
// 2 half_window + 1 frames.
NoiseEstimate EstimateMeasurementNoise(const NgsimTable& raw, int half_window = 7);

// ------------------------------------------------------------------------------------------------
// Critical gaps from accepted and rejected gaps.

// A lane changer's view of the target lane: bumper gaps to the vehicle that will lead it there
// and to the one that will follow it (m; +infinity where there is none, <= 0 where a vehicle is
// alongside).
struct GapPair {
  double lead_m = 0, lag_m = 0;
};

// One driver: the gap it took, and the gaps it let pass while looking for one.
struct GapObservation {
  GapPair accepted;
  std::vector<GapPair> rejected;
};

// Each driver has a critical lead gap c_l and a critical lag gap c_g, log-normal and independent
// across drivers, and takes a gap only when lead >= c_l and lag >= c_g: the generator's rule
// (traffic/human_driver.h). Troutbeck's method (1992) generalised to the two gaps: a driver who
// accepted (l_a, g_a) after rejecting (l_j, g_j), j = 1..m, has (c_l, c_g) in the rectangle
// [0, l_a] x [0, g_a] and outside every rejected rectangle [0, l_j] x [0, g_j]. The likelihood is
// that region's probability, exactly (a staircase of rectangles). With one gap and one rejection
// it is Troutbeck's F(a) - F(r).
struct CriticalGapParams {
  double lead_mu = 2.0, lead_sigma = 0.5;  // ln c_l ~ N(mu, sigma^2)
  double lag_mu = 2.0, lag_sigma = 0.5;
};

// The probability above for one driver (0 when a rejected pair is at least as large as the
// accepted one in both gaps: no critical pair explains it).
double CriticalGapLikelihood(const GapObservation& o, const CriticalGapParams& p);

struct CriticalGapFit {
  CriticalGapParams params;
  std::size_t drivers = 0;        // observations used
  std::size_t with_rejected = 0;  // ... that let at least one gap pass
  std::size_t inconsistent = 0;   // left out: likelihood 0 at every parameter
  std::size_t non_positive = 0;   // left out: an accepted gap <= 0 (a vehicle alongside)
  double log_likelihood = 0;      // at the optimum, over the drivers used
  bool converged = false;
  double lead_median() const;  // exp(mu)
  double lag_median() const;
};

// Maximum likelihood of the four parameters (Ceres L-BFGS on the mean negative log-likelihood,
// analytic derivatives; sigma kept positive through its logarithm), started from log-normal fits
// to the accepted gaps. Inconsistent observations, and those whose accepted gap is not positive
// (no critical gap explains them either), are counted and left out. Throws
// std::invalid_argument when fewer than 10 observations remain.
CriticalGapFit FitCriticalGaps(std::span<const GapObservation> observations);

// ------------------------------------------------------------------------------------------------
// In-lane lateral wander: a first-order autoregression.

// x_k = phi x_{k-1} + e_k, e_k ~ N(0, sigma_e^2), sampled every dt; the discrete
// Ornstein-Uhlenbeck process. Its stationary standard deviation is sigma_e / sqrt(1 - phi^2) and
// its correlation time -dt / ln(phi).
struct Ar1Fit {
  double phi = 0, sigma_e = 0, dt = 0.1;
  double mean_removed_m = 0;   // mean of the per-series means (the drivers' offsets in lane)
  double offset_sd_m = 0;      // sd of the per-series means
  double centred_sd_m = 0;     // sd of the samples about their series' means
  double mean_duration_s = 0;  // of the series
  std::size_t series = 0, samples = 0;  // pairs (x_{k-1}, x_k) used
  double StationarySd() const;
  double CorrelationTimeS() const;  // +infinity when phi >= 1
};

// Least squares (the conditional maximum likelihood) of phi over every series with at least 3
// samples, each series minus its own mean (a driver's steady offset in its lane is not wander).
// Preconditions: dt > 0; at least 10 pairs (std::invalid_argument).
Ar1Fit FitAr1(const std::vector<std::vector<double>>& series, double dt);

// ------------------------------------------------------------------------------------------------
// The error of a release file's velocities (highD's tracking).

// At every file frame of a highD-format recording with a file frame on either side (the 10 Hz
// frames on file frames hold the file's values exactly), per road axis the residual
// r = v - (p(+1) - p(-1)) / (2 h) of the velocity against the positions' central difference (h
// the file's frame interval). With positions rounded to q and velocities to q_v (uniform
// errors) and the velocity error an AR(1) of sd sigma and lag-1 correlation rho:
//   var r = sigma^2 + q^2 / (24 h^2) + q_v^2 / 12,   cov(r_k, r_k-1) = rho sigma^2
// (the positions' rounding enters r_k and r_k-1 through different frames). What the
// differences of smooth motion leave (h^2 / 6 times the jerk) is counted as error: the fit
// describes the files, and a recording made with its sigma and rho reproduces their residuals.
struct VelocityErrorFit {
  std::size_t residuals = 0;  // frames with both neighbours, pooled over the axes' recordings
  double residual_sd_longitudinal = 0, residual_sd_lateral = 0;      // m/s
  double residual_lag1_longitudinal = 0, residual_lag1_lateral = 0;  // correlation
  double sd_longitudinal = 0, sd_lateral = 0;                        // sigma, m/s
  double correlation_longitudinal = 0, correlation_lateral = 0;      // rho, clamped to [0, 0.99]
};

// Pooled over `recordings` (those of format kHighD whose file frames lie on the 10 Hz grid:
// 10 Hz divisible by source_frame_rate; others are skipped). Throws std::invalid_argument when
// fewer than 100 residuals remain, or for negative resolutions.
VelocityErrorFit FitVelocityError(std::span<const Recording> recordings,
                                  double position_resolution_m = 0.01,
                                  double velocity_resolution_mps = 0.01);

}  // namespace mpdm
