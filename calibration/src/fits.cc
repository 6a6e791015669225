#include "mpdm/calibration/fits.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include <ceres/ceres.h>

#include "mpdm/common/error.h"
#include "mpdm/common/smoothing.h"
#include "mpdm/common/statistics.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

constexpr int kIdmParams = 5;  // v0, T, s0, a, b
const double kLn19 = std::log(19.0);

// ---------------------------------------------------------------------------------------------
// IDM simulation.

// Drives the follower by IDM and hands the simulated gap at each sample to `sink(i, gap)`.
// Returns false when the simulation produced a non-finite value.
template <typename Sink>
bool Simulate(const CarFollowingEpisode& e, const IdmParams& p, Sink&& sink) {
  const std::size_t n = e.size();
  const double dt = e.dt;
  double x = e.follower_x[0];
  double v = std::max(0.0, e.follower_v[0]);
  sink(std::size_t{0}, e.leader_x[0] - x);
  for (std::size_t i = 1; i < n; ++i) {
    const double acc = IdmAcceleration(p, v, e.leader_x[i - 1] - x, e.leader_v[i - 1]);
    if (v + acc * dt < 0.0) {
      // Ballistic stop: the vehicle halts within the step instead of reversing.
      x += -v * v / (2.0 * acc);
      v = 0.0;
    } else {
      x += v * dt + 0.5 * acc * dt * dt;
      v += acc * dt;
    }
    const double gap = e.leader_x[i] - x;
    if (!std::isfinite(gap)) return false;
    sink(i, gap);
  }
  return true;
}

IdmParams FromArray(const double* q, double delta) {
  return {.v0 = q[0], .T = q[1], .s0 = q[2], .a = q[3], .b = q[4], .delta = delta};
}

std::array<double, kIdmParams> ToArray(const IdmParams& p) { return {p.v0, p.T, p.s0, p.a, p.b}; }

// Residuals scaled so that the cost 1/2 sum r^2 is half the mean squared gap error: the solver's
// tolerances then mean the same for short and long episodes.
struct GapCost {
  const CarFollowingEpisode* episode;
  double delta;
  double scale;
  bool operator()(const double* q, double* residual) const {
    const CarFollowingEpisode& e = *episode;
    return Simulate(e, FromArray(q, delta),
                    [&](std::size_t i, double gap) { residual[i] = (gap - e.Gap(i)) * scale; });
  }
};

struct GapErrors {
  double rmse = 0, relative = 0;
};

GapErrors Errors(const CarFollowingEpisode& e, const IdmParams& p) {
  double se = 0, ss = 0;
  const bool finite = Simulate(e, p, [&](std::size_t i, double gap) {
    const double d = gap - e.Gap(i);
    se += d * d;
    ss += e.Gap(i) * e.Gap(i);
  });
  if (!finite) {
    return {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  }
  return {std::sqrt(se / static_cast<double>(e.size())), ss > 0 ? std::sqrt(se / ss) : 0.0};
}

// ---------------------------------------------------------------------------------------------
// Logistic lane-change profile.

struct SigmoidResidual {
  double t, y;
  template <typename T>
  bool operator()(const T* const q, T* r) const {
    using std::exp;
    r[0] = q[0] + q[1] / (1.0 + exp(-(t - q[2]) / q[3])) - y;
    return true;
  }
};

double Phi(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

double InversePhi(double p) {
  // Bisection on Phi: exact to 1e-12, and called a handful of times only.
  double lo = -40, hi = 40;
  for (int i = 0; i < 200 && hi - lo > 1e-12; ++i) {
    const double mid = 0.5 * (lo + hi);
    (Phi(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

std::vector<double> SimulateIdmGaps(const CarFollowingEpisode& episode, const IdmParams& params) {
  const std::size_t n = episode.size();
  CheckArgument(n >= 1 && episode.follower_v.size() == n && episode.leader_x.size() == n &&
                    episode.leader_v.size() == n,
                "episode", "needs equally long, non-empty series");
  CheckArgument(episode.dt > 0, "episode.dt", "must be positive");
  std::vector<double> gaps(n, std::numeric_limits<double>::quiet_NaN());
  Simulate(episode, params, [&](std::size_t i, double gap) { gaps[i] = gap; });
  return gaps;
}

IdmFit FitIdm(const CarFollowingEpisode& episode, const IdmParams& initial,
              const IdmFitOptions& options) {
  const std::size_t n = episode.size();
  CheckArgument(n >= 2 && episode.follower_v.size() == n && episode.leader_x.size() == n &&
                    episode.leader_v.size() == n,
                "episode", "needs at least 2 samples in equally long series");
  CheckArgument(episode.dt > 0, "episode.dt", "must be positive");
  Validate(options.lower);
  Validate(options.upper);
  const auto lo = ToArray(options.lower);
  const auto hi = ToArray(options.upper);
  std::array<double, kIdmParams> q = ToArray(initial);
  for (int i = 0; i < kIdmParams; ++i) q[i] = std::clamp(q[i], lo[i], hi[i]);
  const double delta = options.lower.delta;

  IdmFit fit;
  fit.samples = n;
  fit.initial_rmse_gap_m = Errors(episode, FromArray(q.data(), delta)).rmse;

  ceres::Problem problem;
  auto* cost =
      new ceres::NumericDiffCostFunction<GapCost, ceres::CENTRAL, ceres::DYNAMIC, kIdmParams>(
          new GapCost{&episode, delta, 1.0 / std::sqrt(static_cast<double>(n))},
          ceres::TAKE_OWNERSHIP, static_cast<int>(n));
  problem.AddResidualBlock(cost, nullptr, q.data());
  for (int i = 0; i < kIdmParams; ++i) {
    problem.SetParameterLowerBound(q.data(), i, lo[i]);
    problem.SetParameterUpperBound(q.data(), i, hi[i]);
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);

  fit.params = FromArray(q.data(), delta);
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.iterations = static_cast<int>(summary.iterations.size());
  const GapErrors err = Errors(episode, fit.params);
  fit.rmse_gap_m = err.rmse;
  fit.relative_error = err.relative;
  return fit;
}

// ------------------------------------------------------------------------------------------------

double SigmoidFit::At(double t) const { return y0 + dy / (1.0 + std::exp(-(t - tc) / tau)); }
double SigmoidFit::DurationS() const { return 2.0 * tau * kLn19; }
double SigmoidFit::PeakLateralSpeed() const { return std::fabs(dy) / (4.0 * tau); }
double SigmoidFit::PeakLateralAccel() const {
  // max of s(1-s)(1-2s) over s in [0, 1] is sqrt(3)/18, at s = (3 - sqrt 3) / 6.
  return std::fabs(dy) * std::sqrt(3.0) / (18.0 * tau * tau);
}

SigmoidFit FitSigmoid(std::span<const double> t, std::span<const double> y, double tc_guess) {
  CheckArgument(t.size() == y.size(), "y", "must be as long as t");
  CheckArgument(t.size() >= 5, "t", "needs at least 5 samples");
  const std::size_t n = t.size();
  const std::size_t edge = std::max<std::size_t>(1, n / 10);
  double start = 0, end = 0;
  for (std::size_t i = 0; i < edge; ++i) {
    start += y[i];
    end += y[n - 1 - i];
  }
  start /= static_cast<double>(edge);
  end /= static_cast<double>(edge);
  const double t_min = *std::min_element(t.begin(), t.end());
  const double t_max = *std::max_element(t.begin(), t.end());
  std::array<double, 4> q = {start, end - start, std::clamp(tc_guess, t_min, t_max), 1.0};

  ceres::Problem problem;
  for (std::size_t i = 0; i < n; ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SigmoidResidual, 1, 4>(new SigmoidResidual{t[i], y[i]}),
        nullptr, q.data());
  }
  problem.SetParameterLowerBound(q.data(), 2, t_min);
  problem.SetParameterUpperBound(q.data(), 2, t_max);
  problem.SetParameterLowerBound(q.data(), 3, 0.05);
  problem.SetParameterUpperBound(q.data(), 3, 10.0);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 100;
  solver.logging_type = ceres::SILENT;
  solver.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);

  SigmoidFit fit{.y0 = q[0], .dy = q[1], .tc = q[2], .tau = q[3]};
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.samples = n;
  double se = 0;
  for (std::size_t i = 0; i < n; ++i) se += (fit.At(t[i]) - y[i]) * (fit.At(t[i]) - y[i]);
  fit.rmse_m = std::sqrt(se / static_cast<double>(n));
  return fit;
}

std::vector<LaneChangeObservation> AnalyseLaneChanges(const Recording& recording,
                                                      const std::vector<LaneCrossing>& crossings,
                                                      const LaneChangeOptions& options) {
  // Crossing frames per track, to keep each window clear of the neighbouring lane changes.
  std::map<std::size_t, std::vector<std::int32_t>> frames_of;
  for (const LaneCrossing& c : crossings) frames_of[c.track].push_back(c.frame);
  for (auto& [track, frames] : frames_of) std::sort(frames.begin(), frames.end());

  const double dt = kFrameSeconds;
  const auto window = static_cast<std::int32_t>(std::lround(options.window_s / dt));
  std::vector<LaneChangeObservation> out;
  for (const LaneCrossing& c : crossings) {
    const Track& track = recording.tracks.at(c.track);
    LaneChangeObservation obs;
    obs.source = recording.source;
    obs.vehicle_id = track.vehicle_id;
    obs.frame = c.frame;
    obs.from_lane = c.from_lane;
    obs.to_lane = c.to_lane;
    const TrackPoint* at = track.At(c.frame);
    if (at == nullptr) {
      obs.rejected_because = "crossing outside its track";
      out.push_back(obs);
      continue;
    }
    obs.lateral_speed_at_crossing_mps = std::fabs(at->vy);
    std::int32_t lo = std::max(track.first_frame(), c.frame - window);
    std::int32_t hi = std::min(track.last_frame(), c.frame + window);
    for (std::int32_t f : frames_of[c.track]) {
      if (f < c.frame) lo = std::max(lo, (f + c.frame) / 2 + 1);
      if (f > c.frame) hi = std::min(hi, (f + c.frame) / 2);
    }
    const auto side = static_cast<std::int32_t>(std::lround(options.min_side_s / dt));
    if (c.frame - lo < side || hi - c.frame < side) {
      obs.rejected_because = "too little track around the crossing";
      out.push_back(obs);
      continue;
    }
    std::vector<double> t, y;
    for (std::int32_t f = lo; f <= hi; ++f) {
      t.push_back((f - c.frame) * dt);
      y.push_back(track.At(f)->y);
    }
    obs.fit = FitSigmoid(t, y, 0.0);
    const SigmoidFit& fit = obs.fit;
    // y points left and NGSIM numbers lanes from the left: a left change raises y.
    const bool direction_ok = (c.left() && fit.dy > 0) || (!c.left() && fit.dy < 0);
    if (!fit.converged) {
      obs.rejected_because = "fit did not converge";
    } else if (!direction_ok || std::fabs(fit.dy) < options.min_shift_m ||
               std::fabs(fit.dy) > options.max_shift_m) {
      obs.rejected_because = "shift not about one lane";
    } else if (fit.rmse_m > options.max_rmse_m) {
      obs.rejected_because = "profile not logistic (RMSE)";
    } else if (std::fabs(fit.tc) > options.max_centre_offset_s) {
      obs.rejected_because = "centre far from the crossing";
    } else if (fit.DurationS() < options.min_duration_s ||
               fit.DurationS() > options.max_duration_s) {
      obs.rejected_because = "duration out of range";
    } else {
      obs.accepted = true;
    }
    out.push_back(obs);
  }
  return out;
}

// ------------------------------------------------------------------------------------------------

double LogNormalFit::Median() const { return std::exp(mu); }
double LogNormalFit::Mean() const { return std::exp(mu + 0.5 * sigma * sigma); }
double LogNormalFit::StdDev() const { return Mean() * std::sqrt(std::expm1(sigma * sigma)); }
double LogNormalFit::Quantile(double p) const {
  CheckArgument(p > 0 && p < 1, "p", "must lie in (0, 1)");
  return std::exp(mu + sigma * InversePhi(p));
}

LogNormalFit FitLogNormal(std::span<const double> samples) {
  LogNormalFit fit;
  std::vector<double> logs;
  for (double x : samples) {
    if (x > 0 && std::isfinite(x)) {
      logs.push_back(std::log(x));
    } else {
      ++fit.excluded;
    }
  }
  CheckArgument(logs.size() >= 2, "samples", "need at least 2 positive values");
  fit.n = logs.size();
  const double n = static_cast<double>(fit.n);
  fit.mu = std::accumulate(logs.begin(), logs.end(), 0.0) / n;
  double ss = 0;
  for (double l : logs) ss += (l - fit.mu) * (l - fit.mu);
  fit.sigma = std::sqrt(ss / n);
  CheckArgument(fit.sigma > 0, "samples", "must not all be equal");
  // ln L = sum [-ln x - ln sigma - ln sqrt(2 pi) - (ln x - mu)^2 / (2 sigma^2)].
  const double sum_logs = std::accumulate(logs.begin(), logs.end(), 0.0);
  fit.log_likelihood =
      -sum_logs - n * std::log(fit.sigma) - 0.5 * n * std::log(2 * std::numbers::pi) - 0.5 * n;
  return fit;
}

double LogNormalKsDistance(std::vector<double> x, const LogNormalFit& fit) {
  std::erase_if(x, [](double v) { return !(v > 0) || !std::isfinite(v); });
  std::sort(x.begin(), x.end());
  double d = 0;
  const double n = static_cast<double>(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = Phi((std::log(x[i]) - fit.mu) / fit.sigma);
    d = std::max({d, std::fabs(f - static_cast<double>(i) / n),
                  std::fabs(static_cast<double>(i + 1) / n - f)});
  }
  return d;
}

NoiseEstimate EstimateMeasurementNoise(const NgsimTable& raw, int half_window) {
  CheckArgument(half_window >= 1, "half_window", "must be at least 1");
  std::vector<std::size_t> order(raw.rows.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const NgsimRow& ra = raw.rows[a];
    const NgsimRow& rb = raw.rows[b];
    if (ra.location != rb.location) return ra.location < rb.location;
    if (ra.vehicle_id != rb.vehicle_id) return ra.vehicle_id < rb.vehicle_id;
    return ra.frame_id < rb.frame_id;
  });
  NoiseEstimate out;
  double sx = 0, sy = 0;
  std::set<std::pair<std::int32_t, std::int64_t>> vehicles;
  const auto min_run = static_cast<std::size_t>(2 * half_window + 1);
  std::size_t begin = 0;
  for (std::size_t i = 1; i <= order.size(); ++i) {
    if (i < order.size()) {
      const NgsimRow& r = raw.rows[order[i]];
      const NgsimRow& q = raw.rows[order[i - 1]];
      if (r.location == q.location && r.vehicle_id == q.vehicle_id &&
          r.frame_id == q.frame_id + 1) {
        continue;
      }
    }
    if (i - begin >= min_run) {
      std::vector<double> lon, lat;
      for (std::size_t k = begin; k < i; ++k) {
        lon.push_back(raw.rows[order[k]].local_y * kFeetToMeters);
        lat.push_back(raw.rows[order[k]].local_x * kFeetToMeters);
      }
      const SmoothedSignal slon = SmoothSavitzkyGolay(lon, kFrameSeconds, half_window);
      const SmoothedSignal slat = SmoothSavitzkyGolay(lat, kFrameSeconds, half_window);
      for (std::size_t k = 0; k < lon.size(); ++k) {
        sx += (lon[k] - slon.value[k]) * (lon[k] - slon.value[k]);
        sy += (lat[k] - slat.value[k]) * (lat[k] - slat.value[k]);
      }
      out.samples += lon.size();
      const NgsimRow& r = raw.rows[order[begin]];
      vehicles.insert({r.location, r.vehicle_id});
    }
    begin = i;
  }
  out.vehicles = vehicles.size();
  if (out.samples > 0) {
    out.longitudinal_m = std::sqrt(sx / static_cast<double>(out.samples));
    out.lateral_m = std::sqrt(sy / static_cast<double>(out.samples));
  }
  return out;
}

// ------------------------------------------------------------------------------------------------
// Critical gaps.

namespace {

// An observation reduced to what its likelihood needs: the accepted corner and the staircase
// (Pareto front) of the rejected rectangles clipped to it, lead decreasing, lag increasing.
struct GapStaircase {
  GapPair accepted;
  std::vector<GapPair> front;
  bool inconsistent = false;
};

GapStaircase Staircase(const GapObservation& o) {
  GapStaircase s;
  s.accepted = o.accepted;
  std::vector<GapPair> clipped;
  for (const GapPair& r : o.rejected) {
    const GapPair c{std::min(r.lead_m, o.accepted.lead_m), std::min(r.lag_m, o.accepted.lag_m)};
    // A rectangle with a side <= 0 holds no critical pair (critical gaps are positive).
    if (!(c.lead_m > 0) || !(c.lag_m > 0)) continue;
    if (c.lead_m >= o.accepted.lead_m && c.lag_m >= o.accepted.lag_m) s.inconsistent = true;
    clipped.push_back(c);
  }
  std::sort(clipped.begin(), clipped.end(), [](const GapPair& a, const GapPair& b) {
    return a.lead_m != b.lead_m ? a.lead_m > b.lead_m : a.lag_m > b.lag_m;
  });
  double max_lag = 0;
  for (const GapPair& c : clipped) {
    if (c.lag_m > max_lag) {
      s.front.push_back(c);
      max_lag = c.lag_m;
    }
  }
  return s;
}

// A value and its gradient in the four parameters (lead mu, ln lead sigma, lag mu, ln lag sigma):
// forward-mode differentiation by hand, which the likelihood needs only for products and sums.
struct Graded {
  double v = 0;
  std::array<double, 4> d{};
  Graded operator-(const Graded& o) const {
    Graded r{v - o.v, {}};
    for (int i = 0; i < 4; ++i) r.d[i] = d[i] - o.d[i];
    return r;
  }
  Graded operator*(const Graded& o) const {
    Graded r{v * o.v, {}};
    for (int i = 0; i < 4; ++i) r.d[i] = d[i] * o.v + v * o.d[i];
    return r;
  }
};

// Log-normal CDF at a data value x (+infinity: 1, x <= 0: 0), with its derivatives in mu and
// ln sigma placed at parameter index `first` and `first + 1`: dF/dmu = -phi(z) / sigma and
// dF/dln(sigma) = -phi(z) z, z = (ln x - mu) / sigma.
Graded LogNormalCdf(double x, double mu, double sigma, int first) {
  Graded f;
  if (!(x > 0)) return f;
  if (std::isinf(x)) {
    f.v = 1.0;
    return f;
  }
  const double z = (std::log(x) - mu) / sigma;
  const double density = std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::numbers::pi);
  f.v = 0.5 * std::erfc(-z / std::numbers::sqrt2);
  f.d[first] = -density / sigma;
  f.d[first + 1] = -density * z;
  return f;
}

// P(c in [0, l_a] x [0, g_a] and outside every rejected rectangle): the accepted rectangle minus
// the union of the staircase's rectangles, summed strip by strip along the lag axis.
Graded StaircaseProbability(const GapStaircase& s, const CriticalGapParams& p) {
  const auto lead = [&](double x) { return LogNormalCdf(x, p.lead_mu, p.lead_sigma, 0); };
  const auto lag = [&](double x) { return LogNormalCdf(x, p.lag_mu, p.lag_sigma, 2); };
  Graded prob = lead(s.accepted.lead_m) * lag(s.accepted.lag_m);
  Graded below;  // F_G at the previous step (0 below the first)
  for (const GapPair& c : s.front) {
    const Graded fg = lag(c.lag_m);
    prob = prob - lead(c.lead_m) * (fg - below);
    below = fg;
  }
  return prob;
}

CriticalGapParams FromVector(const double* q) {
  return {q[0], std::exp(q[1]), q[2], std::exp(q[3])};
}

// The mean negative log-likelihood over the drivers and its gradient.
class CriticalGapCost final : public ceres::FirstOrderFunction {
 public:
  explicit CriticalGapCost(const std::vector<GapStaircase>* drivers) : drivers_(drivers) {}
  int NumParameters() const override { return 4; }
  bool Evaluate(const double* q, double* cost, double* gradient) const override {
    const CriticalGapParams p = FromVector(q);
    double sum = 0;
    std::array<double, 4> g{};
    for (const GapStaircase& s : *drivers_) {
      const Graded prob = StaircaseProbability(s, p);
      const double v = std::max(prob.v, 1e-300);
      sum -= std::log(v);
      for (int i = 0; i < 4; ++i) g[i] -= prob.d[i] / v;
    }
    const double n = static_cast<double>(drivers_->size());
    *cost = sum / n;
    if (gradient != nullptr) {
      for (int i = 0; i < 4; ++i) gradient[i] = g[i] / n;
    }
    return std::isfinite(*cost);
  }

 private:
  const std::vector<GapStaircase>* drivers_;
};

}  // namespace

double CriticalGapFit::lead_median() const { return std::exp(params.lead_mu); }
double CriticalGapFit::lag_median() const { return std::exp(params.lag_mu); }

double CriticalGapLikelihood(const GapObservation& o, const CriticalGapParams& p) {
  CheckArgument(p.lead_sigma > 0 && p.lag_sigma > 0, "params", "sigmas must be positive");
  const GapStaircase s = Staircase(o);
  if (s.inconsistent) return 0.0;
  return std::max(0.0, StaircaseProbability(s, p).v);
}

CriticalGapFit FitCriticalGaps(std::span<const GapObservation> observations) {
  CriticalGapFit fit;
  std::vector<GapStaircase> drivers;
  std::vector<double> lead, lag;
  for (const GapObservation& o : observations) {
    GapStaircase s = Staircase(o);
    if (!(o.accepted.lead_m > 0) || !(o.accepted.lag_m > 0)) {
      ++fit.non_positive;
      continue;
    }
    if (s.inconsistent) {
      ++fit.inconsistent;
      continue;
    }
    fit.with_rejected += s.front.empty() ? 0 : 1;
    lead.push_back(o.accepted.lead_m);
    lag.push_back(o.accepted.lag_m);
    drivers.push_back(std::move(s));
  }
  CheckArgument(drivers.size() >= 10, "observations", "need at least 10 consistent drivers");
  fit.drivers = drivers.size();
  // Start from the accepted gaps' own log-normals (an upper bound on the critical ones).
  const auto start = [](const std::vector<double>& v) {
    const LogNormalFit f = FitLogNormal(v);
    return std::array<double, 2>{f.mu, std::log(std::max(f.sigma, 0.05))};
  };
  const auto l0 = start(lead);
  const auto g0 = start(lag);
  std::array<double, 4> q = {l0[0], l0[1], g0[0], g0[1]};

  ceres::GradientProblem problem(new CriticalGapCost(&drivers));
  ceres::GradientProblemSolver::Options options;
  options.line_search_direction_type = ceres::LBFGS;
  options.max_num_iterations = 500;
  options.logging_type = ceres::SILENT;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(options, problem, q.data(), &summary);
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.params = FromVector(q.data());
  fit.log_likelihood = -summary.final_cost * static_cast<double>(drivers.size());
  return fit;
}

// ------------------------------------------------------------------------------------------------
// AR(1) wander.

double Ar1Fit::StationarySd() const {
  return phi * phi < 1 ? sigma_e / std::sqrt(1 - phi * phi)
                       : std::numeric_limits<double>::infinity();
}

double Ar1Fit::CorrelationTimeS() const {
  if (phi >= 1) return std::numeric_limits<double>::infinity();
  return phi > 0 ? -dt / std::log(phi) : 0.0;
}

Ar1Fit FitAr1(const std::vector<std::vector<double>>& series, double dt) {
  CheckArgument(dt > 0 && std::isfinite(dt), "dt", "must be positive");
  Ar1Fit fit;
  fit.dt = dt;
  double sxy = 0, sxx = 0;
  std::vector<std::vector<double>> centred;
  std::vector<double> means;
  for (const std::vector<double>& x : series) {
    if (x.size() < 3) continue;
    const double mean = std::accumulate(x.begin(), x.end(), 0.0) / static_cast<double>(x.size());
    std::vector<double> c(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) c[k] = x[k] - mean;
    for (std::size_t k = 1; k < c.size(); ++k) {
      sxy += c[k] * c[k - 1];
      sxx += c[k - 1] * c[k - 1];
    }
    fit.samples += c.size() - 1;
    means.push_back(mean);
    centred.push_back(std::move(c));
  }
  CheckArgument(fit.samples >= 10 && sxx > 0, "series", "need at least 10 varying pairs");
  fit.series = centred.size();
  fit.phi = sxy / sxx;
  double sse = 0, ss = 0, duration = 0;
  std::size_t n = 0;
  for (const std::vector<double>& c : centred) {
    for (std::size_t k = 1; k < c.size(); ++k) {
      const double e = c[k] - fit.phi * c[k - 1];
      sse += e * e;
    }
    for (double x : c) ss += x * x;
    n += c.size();
    duration += static_cast<double>(c.size() - 1) * dt;
  }
  fit.centred_sd_m = std::sqrt(ss / static_cast<double>(n));
  fit.mean_duration_s = duration / static_cast<double>(centred.size());
  fit.sigma_e = std::sqrt(sse / static_cast<double>(fit.samples));
  const Summary m = Summarise(means);
  fit.mean_removed_m = m.mean;
  fit.offset_sd_m = m.stddev;
  return fit;
}

VelocityErrorFit FitVelocityError(std::span<const Recording> recordings,
                                  double position_resolution_m, double velocity_resolution_mps) {
  if (!(position_resolution_m >= 0) || !(velocity_resolution_mps >= 0)) {
    throw std::invalid_argument("FitVelocityError: resolutions must be >= 0");
  }
  // Per axis: sums of r^2 and of r_k r_k-1, and the pairs' count.
  std::array<double, 2> sum2{}, sum_lag{};
  std::size_t n = 0, pairs = 0;
  double h = 0;
  for (const Recording& rec : recordings) {
    if (rec.format != RecordingFormat::kHighD || !(rec.source_frame_rate > 0)) continue;
    const double steps = 1.0 / (rec.source_frame_rate * kFrameSeconds);
    const auto step = static_cast<std::size_t>(std::lround(steps));
    if (step < 1 || std::fabs(steps - static_cast<double>(step)) > 1e-9) continue;
    if (h != 0 && std::fabs(h - 1.0 / rec.source_frame_rate) > 1e-12) {
      throw std::invalid_argument("FitVelocityError: recordings of different frame rates");
    }
    h = 1.0 / rec.source_frame_rate;
    for (const Track& t : rec.tracks) {
      const std::vector<TrackPoint>& p = t.points;
      std::array<double, 2> previous{};
      bool has_previous = false;
      for (std::size_t i = step; i + step < p.size(); ++i) {
        if ((p[i].frame - 1) % static_cast<std::int32_t>(step) != 0) continue;
        const std::array<double, 2> r = {p[i].vx - (p[i + step].x - p[i - step].x) / (2 * h),
                                         p[i].vy - (p[i + step].y - p[i - step].y) / (2 * h)};
        for (int a = 0; a < 2; ++a) {
          sum2[a] += r[a] * r[a];
          if (has_previous) sum_lag[a] += r[a] * previous[a];
        }
        ++n;
        pairs += has_previous;
        previous = r;
        has_previous = true;
      }
    }
  }
  if (n < 100 || pairs == 0) {
    throw std::invalid_argument("FitVelocityError: fewer than 100 file frames with neighbours");
  }
  const double rounding = position_resolution_m * position_resolution_m / (24 * h * h) +
                          velocity_resolution_mps * velocity_resolution_mps / 12;
  VelocityErrorFit fit;
  fit.residuals = n;
  std::array<double, 2> sd{}, lag{}, sigma{}, rho{};
  for (int a = 0; a < 2; ++a) {
    const double var = sum2[a] / static_cast<double>(n);
    const double cov = sum_lag[a] / static_cast<double>(pairs);
    sd[a] = std::sqrt(var);
    lag[a] = var > 0 ? cov / var : 0;
    const double error_var = std::max(var - rounding, 0.0);
    sigma[a] = std::sqrt(error_var);
    rho[a] = error_var > 0 ? std::clamp(cov / error_var, 0.0, 0.99) : 0;
  }
  fit.residual_sd_longitudinal = sd[0];
  fit.residual_sd_lateral = sd[1];
  fit.residual_lag1_longitudinal = lag[0];
  fit.residual_lag1_lateral = lag[1];
  fit.sd_longitudinal = sigma[0];
  fit.sd_lateral = sigma[1];
  fit.correlation_longitudinal = rho[0];
  fit.correlation_lateral = rho[1];
  return fit;
}

}  // namespace mpdm
