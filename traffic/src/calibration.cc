#include "mpdm/traffic/calibration.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <random>
#include <set>
#include <sstream>

#include <ceres/ceres.h>

#include "mpdm/common/error.h"
#include "mpdm/common/smoothing.h"
#include "mpdm/common/units.h"
#include "mpdm/traffic/validation.h"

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

// ---------------------------------------------------------------------------------------------
// Small helpers.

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

// One-sample KS distance of positive samples to a fitted log-normal.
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

std::string ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, 0, "cannot open");
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string_view TrimView(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\r' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r' || s.back() == '\t')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = line.find(',', begin);
    out.push_back(
        TrimView(line.substr(begin, comma == std::string_view::npos ? comma : comma - begin)));
    if (comma == std::string_view::npos) return out;
    begin = comma + 1;
  }
}

double QuantileOf(std::vector<double> v, double p) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  std::sort(v.begin(), v.end());
  return SortedQuantile(v, p);
}

IdmParameterFit FitParameter(const std::vector<double>& values, double lo, double hi) {
  IdmParameterFit f;
  f.kept = Summarise(values);
  // Ceres stops exactly on an active bound; the margin only absorbs rounding.
  const double margin = 1e-3 * (hi - lo);
  std::vector<double> inside;
  for (double v : values) {
    if (v <= lo + margin) {
      ++f.at_lower;
    } else if (v >= hi - margin) {
      ++f.at_upper;
    } else {
      inside.push_back(v);
    }
  }
  f.identified = Summarise(inside);
  if (inside.size() >= 4) {
    f.median = f.identified.median;
    f.log_sigma = (std::log(f.identified.p75) - std::log(f.identified.p25)) / 1.349;
    f.lower = f.identified.p05;
    f.upper = f.identified.p95;
  }
  return f;
}

// The population distribution of a parameter: its robust log-normal, truncated to the central
// 90 % of the identified values (the extremes of short-episode fits are not drivers to copy).
Distribution LogNormalOf(const IdmParameterFit& f) {
  const double s2 = f.log_sigma * f.log_sigma;
  const double mean = f.median * std::exp(0.5 * s2);
  return Distribution::LogNormal(mean, mean * std::sqrt(std::expm1(s2)), f.lower, f.upper);
}

Distribution NormalOf(const std::vector<double>& v) {
  const Summary s = Summarise(v);
  return Distribution::Normal(s.mean, s.stddev, QuantileOf(v, 0.025), QuantileOf(v, 0.975));
}

std::string Fmt(double v, int decimals = 2) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

std::string DistributionText(const Distribution& d, int decimals = 2) {
  switch (d.kind) {
    case Distribution::Kind::kConstant:
      return "constant " + Fmt(d.mean, decimals);
    case Distribution::Kind::kNormal:
      return "normal, mean " + Fmt(d.mean, decimals) + ", sd " + Fmt(d.stddev, decimals) +
             ", in [" + Fmt(d.min, decimals) + ", " + Fmt(d.max, decimals) + "]";
    case Distribution::Kind::kLogNormal:
      return "log-normal, mean " + Fmt(d.mean, decimals) + ", sd " + Fmt(d.stddev, decimals) +
             ", in [" + Fmt(d.min, decimals) + ", " + Fmt(d.max, decimals) + "]";
  }
  return "";
}

std::string SummaryCells(const Summary& s, int decimals = 2) {
  return Fmt(s.mean, decimals) + " | " + Fmt(s.stddev, decimals) + " | " + Fmt(s.p10, decimals) +
         " | " + Fmt(s.median, decimals) + " | " + Fmt(s.p90, decimals);
}

}  // namespace

// ------------------------------------------------------------------------------------------------

double SortedQuantile(std::span<const double> sorted, double p) {
  if (sorted.empty()) return 0.0;
  const double h = std::clamp(p, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

Summary Summarise(std::span<const double> samples) {
  std::vector<double> v;
  v.reserve(samples.size());
  for (double x : samples) {
    if (std::isfinite(x)) v.push_back(x);
  }
  Summary s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  if (v.size() > 1) {
    double ss = 0;
    for (double x : v) ss += (x - s.mean) * (x - s.mean);
    s.stddev = std::sqrt(ss / static_cast<double>(v.size() - 1));
  }
  s.min = v.front();
  s.max = v.back();
  s.p05 = SortedQuantile(v, 0.05);
  s.p10 = SortedQuantile(v, 0.10);
  s.p25 = SortedQuantile(v, 0.25);
  s.median = SortedQuantile(v, 0.50);
  s.p75 = SortedQuantile(v, 0.75);
  s.p90 = SortedQuantile(v, 0.90);
  s.p95 = SortedQuantile(v, 0.95);
  return s;
}

// ------------------------------------------------------------------------------------------------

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

GapFeatures ReadGapFeatures(const std::string& path) {
  const std::string text = ReadWholeFile(path);
  GapFeatures out;
  std::size_t pos = 0, line_no = 0;
  int lead_col = -1, lag_col = -1;
  std::size_t columns = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view line = TrimView(
        std::string_view(text).substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
    pos = nl == std::string::npos ? text.size() : nl + 1;
    ++line_no;
    if (line.empty()) continue;
    const std::vector<std::string_view> f = Split(line);
    if (lead_col < 0) {
      for (std::size_t i = 0; i < f.size(); ++i) {
        if (f[i] == "ego_to_target_lane_preceding_s_distance_m") lead_col = static_cast<int>(i);
        if (f[i] == "ego_to_target_lane_following_s_distance_m") lag_col = static_cast<int>(i);
      }
      if (lead_col < 0 || lag_col < 0) {
        throw FileError(path, line_no,
                        "header lacks ego_to_target_lane_preceding_s_distance_m or "
                        "ego_to_target_lane_following_s_distance_m");
      }
      columns = f.size();
      continue;
    }
    if (f.size() != columns) {
      throw FileError(
          path, line_no,
          "expected " + std::to_string(columns) + " fields, found " + std::to_string(f.size()));
    }
    for (int col : {lead_col, lag_col}) {
      const std::string_view s = f[static_cast<std::size_t>(col)];
      double v = 0;
      const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) {
        throw FileError(path, line_no, "'" + std::string(s) + "' is not a number");
      }
      (col == lead_col ? out.lead_m : out.lag_m).push_back(v);
    }
  }
  if (lead_col < 0) throw FileError(path, 0, "empty file");
  return out;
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

namespace {

const char* const kDtwFiles[] = {
    "ngsim/i80_per_lane_dtw/I-80_0400pm-0415pm_lane1.csv",
    "ngsim/i80_per_lane_dtw/I-80_0400pm-0415pm_lane7.csv",
    "ngsim/i80_per_lane_dtw/I-80_0500pm-0515pm_lane7.csv",
    "ngsim/i80_per_lane_dtw/I-80_0515pm-0530pm_lane7.csv",
};
const char* const kUs101Files[] = {
    "ngsim/us101_0750am-0805am_subset370veh.csv",
    "ngsim/us101_0805am-0820am_subset370veh.csv",
    "ngsim/us101_0820am-0835am_subset370veh.csv",
};
const char* const kGapFile = "ngsim_lc_gap_features_demianwang/lc_gap_features_at_action_start.csv";
const char* const kRawFile = "ngsim_raw/us101_0750am-0805am_raw_sample_200veh_first15s.csv";

std::string Join(const std::string& dir, const char* relative) {
  return (std::filesystem::path(dir) / relative).string();
}

std::size_t DistinctVehicles(const NgsimTable& t) {
  std::set<std::pair<std::int32_t, std::int64_t>> ids;
  for (const NgsimRow& r : t.rows) ids.insert({r.location, r.vehicle_id});
  return ids.size();
}

// Starts that cover the two regimes of the data: congested following (short gaps, brisk
// accelerations) and looser following. The better of the two fits is kept.
std::vector<IdmParams> Starts(const CarFollowingEpisode& e) {
  const double vmax = std::max(*std::max_element(e.follower_v.begin(), e.follower_v.end()),
                               *std::max_element(e.leader_v.begin(), e.leader_v.end()));
  const double v0 = std::max(15.0, 1.2 * vmax);
  return {{.v0 = v0, .T = 1.5, .s0 = 2.0, .a = 1.0, .b = 1.5, .delta = 4.0},
          {.v0 = v0, .T = 0.9, .s0 = 3.0, .a = 2.0, .b = 3.0, .delta = 4.0}};
}

void Report(const CalibrationProgress& progress, std::string_view stage, std::size_t done,
            std::size_t total) {
  if (progress) progress(stage, done, total);
}

}  // namespace

CalibrationResult Calibrate(const std::string& data_dir, const CalibrationProgress& progress,
                            const CalibrationOptions& options) {
  CalibrationResult result;
  CalibrationReport& report = result.report;
  report.data_dir = data_dir;
  report.options = options;
  TrafficSamples& real = result.real;
  real.description = "real NGSIM (US-101 subset tracks; gaps: DemianWang's 1,012 lane changes)";

  // --- Car-following episodes.
  std::vector<CarFollowingEpisode> episodes;
  const CarFollowingOptions cf_options;
  std::size_t file_index = 0;
  const std::size_t file_total = std::size(kDtwFiles) + std::size(kUs101Files);
  for (const char* rel : kDtwFiles) {
    Report(progress, "reading car-following data", file_index++, file_total);
    const DtwTable table = ReadDtwFile(Join(data_dir, rel));
    std::vector<CarFollowingEpisode> e = DtwEpisodes(table, cf_options);
    report.sources.push_back(
        {rel, "car following (IDM fit)", table.rows.size(), table.vehicles, e.size()});
    std::move(e.begin(), e.end(), std::back_inserter(episodes));
  }
  std::vector<NgsimTable> us101;
  for (const char* rel : kUs101Files) {
    Report(progress, "reading car-following data", file_index++, file_total);
    us101.push_back(ReadNgsimFile(Join(data_dir, rel)));
    std::vector<CarFollowingEpisode> e = HeadwayEpisodes(us101.back(), cf_options);
    report.sources.push_back({rel, "car following (IDM fit), leader from Space_Headway",
                              us101.back().rows.size(), DistinctVehicles(us101.back()), e.size()});
    std::move(e.begin(), e.end(), std::back_inserter(episodes));
  }
  Report(progress, "reading car-following data", file_total, file_total);

  // --- IDM fits on a seeded subset.
  IdmPopulationFit& idm = report.idm;
  idm.episodes_available = episodes.size();
  std::vector<std::size_t> chosen(episodes.size());
  std::iota(chosen.begin(), chosen.end(), 0);
  if (chosen.size() > options.max_idm_episodes) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(chosen.begin(), chosen.end(), rng);
    chosen.resize(options.max_idm_episodes);
    std::sort(chosen.begin(), chosen.end());
  }
  idm.episodes_fitted = chosen.size();
  std::vector<double> v0, T, s0, a, b, rmse, rel, rmse_all, durations;
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    Report(progress, "fitting IDM to car-following episodes", k, chosen.size());
    const CarFollowingEpisode& e = episodes[chosen[k]];
    idm.episode_seconds += e.duration_s();
    durations.push_back(e.duration_s());
    IdmFit best;
    bool have = false;
    for (const IdmParams& start : Starts(e)) {
      IdmFit fit = FitIdm(e, start, options.idm);
      if (!have || fit.rmse_gap_m < best.rmse_gap_m) best = fit;
      have = true;
    }
    rmse_all.push_back(best.rmse_gap_m);
    if (!best.converged) {
      ++idm.not_converged;
      continue;
    }
    if (!(best.relative_error <= options.max_relative_error)) {
      ++idm.rejected_error;
      continue;
    }
    ++idm.kept;
    v0.push_back(best.params.v0);
    T.push_back(best.params.T);
    s0.push_back(best.params.s0);
    a.push_back(best.params.a);
    b.push_back(best.params.b);
    rmse.push_back(best.rmse_gap_m);
    rel.push_back(best.relative_error);
  }
  Report(progress, "fitting IDM to car-following episodes", chosen.size(), chosen.size());
  if (idm.kept < 10) {
    throw InputError("calibration: only " + std::to_string(idm.kept) +
                     " car-following fits are usable, too few for a population");
  }
  const IdmParams& lo = options.idm.lower;
  const IdmParams& hi = options.idm.upper;
  idm.v0 = FitParameter(v0, lo.v0, hi.v0);
  idm.T = FitParameter(T, lo.T, hi.T);
  idm.s0 = FitParameter(s0, lo.s0, hi.s0);
  idm.a = FitParameter(a, lo.a, hi.a);
  idm.b = FitParameter(b, lo.b, hi.b);
  for (const IdmParameterFit* f : {&idm.T, &idm.s0, &idm.a, &idm.b}) {
    if (f->identified.n < 10) {
      throw InputError("calibration: an IDM parameter is identified in only " +
                       std::to_string(f->identified.n) + " episodes");
    }
  }
  idm.episode_duration_s = Summarise(durations);
  idm.rmse_gap_m = Summarise(rmse);
  idm.relative_error = Summarise(rel);
  idm.rmse_gap_all_m = Summarise(rmse_all);

  // --- Lane changes, speeds, headways of the US-101 tracks.
  LaneChangePopulationFit& lc = report.lane_changes;
  std::map<std::string, std::size_t> rejections;
  std::vector<double> peak_speed, peak_accel, shift, lc_rmse;
  for (std::size_t f = 0; f < us101.size(); ++f) {
    Report(progress, "fitting lane changes", f, us101.size());
    const NgsimTable& table = us101[f];
    for (const NgsimRow& r : table.rows) {
      real.speed_mps.push_back(r.velocity * kFeetToMeters);
      if (r.time_headway > 0 && r.time_headway < 9999)
        real.time_headway_s.push_back(r.time_headway);
    }
    std::size_t crossings_here = 0;
    for (const Recording& rec : BuildRecordings(table)) {
      const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
      crossings_here += crossings.size();
      real.lane_changes += crossings.size();
      for (const Track& t : rec.tracks) {
        real.vehicle_km += std::fabs(t.points.back().x - t.points.front().x) / 1000.0;
      }
      for (const LaneChangeObservation& o :
           AnalyseLaneChanges(rec, crossings, options.lane_change)) {
        ++lc.crossings;
        if (!o.accepted) {
          ++rejections[o.rejected_because];
          continue;
        }
        ++lc.accepted;
        (o.to_lane < o.from_lane ? lc.left : lc.right)++;
        real.lane_change_duration_s.push_back(o.fit.DurationS());
        real.lateral_speed_at_crossing_mps.push_back(o.lateral_speed_at_crossing_mps);
        peak_speed.push_back(o.fit.PeakLateralSpeed());
        peak_accel.push_back(o.fit.PeakLateralAccel());
        shift.push_back(std::fabs(o.fit.dy));
        lc_rmse.push_back(o.fit.rmse_m);
      }
    }
    report.sources.push_back({kUs101Files[f], "lane changes (crossings), speeds, time headways",
                              table.rows.size(), DistinctVehicles(table), crossings_here});
  }
  Report(progress, "fitting lane changes", us101.size(), us101.size());
  if (lc.accepted < 10) {
    throw InputError("calibration: only " + std::to_string(lc.accepted) +
                     " lane changes could be fitted");
  }
  lc.duration_s = Summarise(real.lane_change_duration_s);
  lc.lateral_speed_at_crossing_mps = Summarise(real.lateral_speed_at_crossing_mps);
  lc.peak_lateral_speed_mps = Summarise(peak_speed);
  lc.peak_lateral_accel_mps2 = Summarise(peak_accel);
  lc.shift_m = Summarise(shift);
  lc.rmse_m = Summarise(lc_rmse);
  lc.rejections.assign(rejections.begin(), rejections.end());
  report.speed_mps = Summarise(real.speed_mps);
  report.time_headway_s = Summarise(real.time_headway_s);

  // --- Gap acceptance.
  Report(progress, "fitting gap acceptance", 0, 1);
  const GapFeatures gaps = ReadGapFeatures(Join(data_dir, kGapFile));
  GapAcceptanceFit& gap = report.gaps;
  gap.rows = gaps.lead_m.size();
  gap.lead = FitLogNormal(gaps.lead_m);
  gap.lag = FitLogNormal(gaps.lag_m);
  gap.lead_m = Summarise(gaps.lead_m);
  gap.lag_m = Summarise(gaps.lag_m);
  gap.lead_ks_d = LogNormalKsDistance(gaps.lead_m, gap.lead);
  gap.lag_ks_d = LogNormalKsDistance(gaps.lag_m, gap.lag);
  real.accepted_lead_gap_m = gaps.lead_m;
  real.accepted_lag_gap_m = gaps.lag_m;
  report.sources.push_back({kGapFile, "gap acceptance (log-normal fits)", gap.rows, 0, gap.rows});
  Report(progress, "fitting gap acceptance", 1, 1);

  // --- Measurement noise.
  Report(progress, "estimating measurement noise", 0, 1);
  const NgsimTable raw = ReadNgsimFile(Join(data_dir, kRawFile));
  report.noise = EstimateMeasurementNoise(raw, 7);
  report.sources.push_back({kRawFile, "measurement noise (raw positions)", raw.rows.size(),
                            DistinctVehicles(raw), report.noise.samples});
  Report(progress, "estimating measurement noise", 1, 1);

  // --- The population.
  DriverPopulation& p = result.population;
  p = DefaultPopulation();
  p.time_gap_s = LogNormalOf(idm.T);
  p.jam_distance_m = LogNormalOf(idm.s0);
  p.max_accel = LogNormalOf(idm.a);
  p.comfortable_decel = LogNormalOf(idm.b);
  p.idm_delta = options.idm.lower.delta;
  p.lane_change_duration_s = NormalOf(real.lane_change_duration_s);
  // A driver's minimum is its own critical gap, which every gap it accepts exceeds: the
  // critical-gap distribution lies below the accepted one. Without the rejected gaps (which the
  // file lacks) it cannot be identified, so the minimum is placed in the accepted gaps' lower
  // tail: median at the q-quantile of the fitted accepted distribution, half its log-spread, and
  // no driver demanding more than the median accepted gap.
  const auto min_gap = [&](const LogNormalFit& f) {
    const double median = f.Quantile(options.min_gap_quantile);
    const double s = 0.5 * f.sigma;
    const double mean = median * std::exp(0.5 * s * s);
    const double sd = mean * std::sqrt(std::expm1(s * s));
    return Distribution::LogNormal(mean, sd, std::min(median, f.Quantile(0.01)), f.Median());
  };
  p.min_lead_gap_m = min_gap(gap.lead);
  p.min_lag_gap_m = min_gap(gap.lag);
  p.noise_longitudinal_m = report.noise.longitudinal_m;
  p.noise_lateral_m = report.noise.lateral_m;
  report.desired_speed_note =
      "not calibrated: every source is congested (US-101 median speed " +
      Fmt(report.speed_mps.median, 1) + " m/s; " + std::to_string(idm.v0.at_upper) + " of " +
      std::to_string(idm.kept) +
      " kept IDM fits put v0 at its upper bound), so free-flow desired speeds are not observed; "
      "the literature spread is kept";
  std::ostringstream prov;
  prov << "mpdm calibrate on " << data_dir << ": IDM (T, s0, a, b) from " << idm.kept << " of "
       << idm.episodes_fitted << " fitted car-following episodes (I-80 per-lane DTW files, US-101 "
       << "subset tracks); lane_change_duration_s from " << lc.accepted
       << " logistic fits to US-101 lane changes; min gaps from " << gap.rows << " lane changes of "
       << kGapFile << "; noise from " << kRawFile
       << "; desired_speed_factor, MOBIL and wander: literature defaults";
  p.provenance = prov.str();
  return result;
}

// ------------------------------------------------------------------------------------------------

std::string CalibrationMarkdown(const CalibrationResult& result,
                                const ValidationResult* validation) {
  const CalibrationReport& r = result.report;
  const IdmPopulationFit& idm = r.idm;
  const LaneChangePopulationFit& lc = r.lane_changes;
  const GapAcceptanceFit& g = r.gaps;
  const DriverPopulation& p = result.population;
  const IdmParams& lo = r.options.idm.lower;
  const IdmParams& hi = r.options.idm.upper;
  const LaneChangeOptions& lco = r.options.lane_change;
  std::ostringstream md;
  md << "# Calibration of the driver population\n\n"
     << "Generated by `mpdm calibrate` from the real NGSIM pieces in the data directory; do not "
        "edit by hand.\nRegenerate (from the repository root) with\n\n"
     << "```\n"
     << (r.command_line.empty() ? std::string("mpdm calibrate --data-dir ../shared/data "
                                              "--out-population traffic/data/population.json "
                                              "--out-doc docs/calibration.md")
                                : r.command_line)
     << "\n```\n\n(`mpdm` is `bin/mpdm` in the CMake build directory; the run takes well under a "
        "minute on one core.) "
     << "The resulting population is `traffic/data/population.json` "
        "(`mpdm::LoadPopulation`); `mpdm::DefaultPopulation()` keeps the literature values.\n\n";

  md << "## Data\n\n| file | used for | rows | vehicles | items |\n|---|---|---|---|---|\n";
  for (const SourceCount& s : r.sources) {
    md << "| `" << s.file << "` | " << s.role << " | " << s.rows << " | "
       << (s.vehicles > 0 ? std::to_string(s.vehicles) : std::string("-")) << " | " << s.items
       << " |\n";
  }
  md << "\nItems are car-following episodes, lane crossings, lane changes or residual samples, by "
        "role. Provenance and licences of the files are in their `SOURCE.md`.\n\n";

  md << "## Car following: IDM\n\n"
     << "Method (Kesting & Treiber 2008, \"Calibrating car-following models by using trajectory "
        "data\"): an episode is a follower behind one leader for at least 15 s (I-80: the "
        "leader named by `preceeding_vehicle_id`, its rear = front minus an assumed 4.5 m; "
        "US-101: the leader's front reconstructed as `Local_Y + Space_Headway`, a headway jump "
        "over 3 m in one frame = new leader, the follower's own lane changes cut out). Speeds "
        "are Savitzky-Golay derivatives of the positions (half window 7). The follower is "
        "simulated by `mpdm::IdmAcceleration` from its recorded initial position and speed "
        "behind the recorded leader (dt 0.1 s, ballistic update, no reversing), and "
        "v0, T, s0, a, b (delta = "
     << Fmt(lo.delta, 0)
     << ") minimise the RMS error of the simulated gap: Ceres Levenberg-Marquardt, central "
        "numeric derivatives through the simulation, bounds v0 in ["
     << Fmt(lo.v0, 1) << ", " << Fmt(hi.v0, 1) << "] m/s, T in [" << Fmt(lo.T, 1) << ", "
     << Fmt(hi.T, 1) << "] s, s0 in [" << Fmt(lo.s0, 1) << ", " << Fmt(hi.s0, 1) << "] m, a in ["
     << Fmt(lo.a, 1) << ", " << Fmt(hi.a, 1) << "] m/s^2, b in [" << Fmt(lo.b, 1) << ", "
     << Fmt(hi.b, 1) << "] m/s^2, at most " << r.options.idm.max_iterations
     << " iterations per start, best of two starts.\n\n"
     << "- episodes available: " << idm.episodes_available << "; fitted: " << idm.episodes_fitted
     << (idm.episodes_fitted < idm.episodes_available ? " (seeded random subset, for speed)" : "")
     << ", " << Fmt(idm.episode_seconds / 3600.0, 2) << " h of driving\n"
     << "- dropped: " << idm.not_converged << " fits that did not converge, " << idm.rejected_error
     << " with relative gap error > " << Fmt(r.options.max_relative_error) << "; kept: " << idm.kept
     << "\n"
     << "- fit error of the kept fits: RMSE gap median " << Fmt(idm.rmse_gap_m.median) << " m "
     << "(mean " << Fmt(idm.rmse_gap_m.mean) << ", p90 " << Fmt(idm.rmse_gap_m.p90)
     << "), relative error median " << Fmt(idm.relative_error.median, 3) << " (mean "
     << Fmt(idm.relative_error.mean, 3) << "); all fits: RMSE median "
     << Fmt(idm.rmse_gap_all_m.median) << " m\n\n"
     << "| parameter | kept fits: mean | sd | median | at lower / upper bound | identified: n | "
        "median | p10 | p90 | log-sd (IQR) |\n|---|---|---|---|---|---|---|---|---|---|\n";
  const std::pair<const char*, const IdmParameterFit*> rows[] = {{"v0 (m/s)", &idm.v0},
                                                                 {"T (s)", &idm.T},
                                                                 {"s0 (m)", &idm.s0},
                                                                 {"a (m/s^2)", &idm.a},
                                                                 {"b (m/s^2)", &idm.b}};
  for (const auto& [name, f] : rows) {
    md << "| " << name << " | " << Fmt(f->kept.mean) << " | " << Fmt(f->kept.stddev) << " | "
       << Fmt(f->kept.median) << " | " << f->at_lower << " / " << f->at_upper << " | "
       << f->identified.n << " | " << Fmt(f->median) << " | " << Fmt(f->identified.p10) << " | "
       << Fmt(f->identified.p90) << " | " << Fmt(f->log_sigma, 3) << " |\n";
  }
  md << "\nEpisodes are short (median " << Fmt(idm.episode_duration_s.median, 1)
     << " s: a leader is followed over a few hundred metres of the recorded section), and on a "
        "short episode the gap error is flat along some directions of the parameter space (T "
        "against s0 at nearly constant speed, a and b when the speed hardly changes): the fit "
        "then runs to a bound of the box, which says nothing about the driver. The population "
        "therefore uses, per parameter, the identified values only (strictly inside the box), "
        "and robust statistics of them: a log-normal with their median and the log-spread of "
        "their interquartile range, truncated to their central 90 % (p05..p95). The mean and sd of "
        "all "
        "kept fits are reported above as asked, but they mostly measure the box.\n\n"
     << "| population field | distribution |\n|---|---|\n"
     << "| time_gap_s | " << DistributionText(p.time_gap_s) << " |\n"
     << "| jam_distance_m | " << DistributionText(p.jam_distance_m) << " |\n"
     << "| max_accel (m/s^2) | " << DistributionText(p.max_accel) << " |\n"
     << "| comfortable_decel (m/s^2) | " << DistributionText(p.comfortable_decel) << " |\n"
     << "| idm_delta | " << Fmt(p.idm_delta, 0) << " (fixed) |\n"
     << "| desired_speed_factor | " << DistributionText(p.desired_speed_factor) << " |\n\n"
     << "Desired speed: " << r.desired_speed_note << ".\n\n";

  md << "## Lane changes\n\n"
     << "Crossings of a lane line by the smoothed centre (`mpdm::FindLaneCrossings`, new lane "
        "held 1 s) in the US-101 tracks. For each, the smoothed lateral position over +-"
     << Fmt(lco.window_s, 0) << " s (bounded by neighbouring crossings, at least "
     << Fmt(lco.min_side_s, 0)
     << " s on each side) is fitted with a logistic y(t) = y0 + dy / (1 + exp(-(t - tc) / tau)) "
        "(Ceres). Duration = time to cover 5 %..95 % of the shift = 2 tau ln 19. Kept: "
        "converged, shift "
     << Fmt(lco.min_shift_m, 1) << ".." << Fmt(lco.max_shift_m, 1)
     << " m in the crossing's direction, RMSE <= " << Fmt(lco.max_rmse_m)
     << " m, |tc| <= " << Fmt(lco.max_centre_offset_s, 1) << " s, duration "
     << Fmt(lco.min_duration_s, 1) << ".." << Fmt(lco.max_duration_s, 1) << " s.\n\n"
     << "- crossings: " << lc.crossings << "; fitted and kept: " << lc.accepted << " (" << lc.left
     << " left, " << lc.right << " right)\n";
  for (const auto& [reason, count] : lc.rejections) {
    md << "- dropped, " << reason << ": " << count << "\n";
  }
  md << "- fit RMSE median " << Fmt(lc.rmse_m.median, 3) << " m; lateral shift median "
     << Fmt(lc.shift_m.median) << " m\n\n"
     << "| quantity | mean | sd | p10 | median | p90 |\n|---|---|---|---|---|---|\n"
     << "| duration 5-95 % (s) | " << SummaryCells(lc.duration_s) << " |\n"
     << "| lateral speed at the crossing (m/s) | " << SummaryCells(lc.lateral_speed_at_crossing_mps)
     << " |\n"
     << "| peak lateral speed of the fit (m/s) | " << SummaryCells(lc.peak_lateral_speed_mps)
     << " |\n"
     << "| peak lateral acceleration of the fit (m/s^2) | "
     << SummaryCells(lc.peak_lateral_accel_mps2) << " |\n\n"
     << "Population: lane_change_duration_s: " << DistributionText(p.lane_change_duration_s)
     << " (mean and sd of the kept fits, truncated to their central 95 %).\n\n";

  md << "## Gap acceptance\n\n"
     << "Bumper gaps to the target-lane leader (lead) and follower (lag) at the start of the "
        "lateral action of "
     << g.rows
     << " real lane changes with both present. Log-normal "
        "maximum-likelihood fits (closed form) on the positive values.\n\n"
     << "| gap | rows | non-positive excluded | median (data) | mu | sigma | median (fit) | "
        "mean (fit) | KS distance to fit |\n|---|---|---|---|---|---|---|---|---|\n"
     << "| lead | " << g.rows << " | " << g.lead.excluded << " | " << Fmt(g.lead_m.median) << " | "
     << Fmt(g.lead.mu, 3) << " | " << Fmt(g.lead.sigma, 3) << " | " << Fmt(g.lead.Median()) << " | "
     << Fmt(g.lead.Mean()) << " | " << Fmt(g.lead_ks_d, 3) << " |\n"
     << "| lag | " << g.rows << " | " << g.lag.excluded << " | " << Fmt(g.lag_m.median) << " | "
     << Fmt(g.lag.mu, 3) << " | " << Fmt(g.lag.sigma, 3) << " | " << Fmt(g.lag.Median()) << " | "
     << Fmt(g.lag.Mean()) << " | " << Fmt(g.lag_ks_d, 3) << " |\n\n"
     << "SOURCE.md gives medians of 7.9 m (lead) and 13.4 m (lag).\n\n"
     << "A driver's minimum gap is its critical gap: every gap it accepts is larger, so the "
        "critical-gap distribution lies below the accepted one. The file holds accepted gaps "
        "only (no rejected ones), so the critical gaps cannot be identified (Troutbeck's "
        "maximum-likelihood method needs both); the minimum is placed in the accepted gaps' "
        "lower tail instead: per driver a log-normal draw with median at the fitted accepted "
        "distribution's "
     << Fmt(100 * r.options.min_gap_quantile, 0)
     << "th percentile, half its log-spread, at most the accepted median. Why a lower tail: "
        "the generator accepts a gap only when it exceeds the driver's minimum, so the "
        "minima must sit below most real accepted gaps for the accepted gaps of generated "
        "traffic to reach down as far as the real ones.\n\n"
     << "- min_lead_gap_m: " << DistributionText(p.min_lead_gap_m) << "\n"
     << "- min_lag_gap_m: " << DistributionText(p.min_lag_gap_m) << "\n\n";

  md << "## Measurement noise\n\n"
     << "Residual standard deviation of the raw positions around their Savitzky-Golay smoothing "
        "(quadratic, half window 7) over "
     << r.noise.vehicles << " vehicles, " << r.noise.samples << " samples: longitudinal (Local_Y) "
     << Fmt(r.noise.longitudinal_m, 3) << " m, lateral (Local_X) " << Fmt(r.noise.lateral_m, 3)
     << " m -> noise_longitudinal_m, noise_lateral_m. These are the residuals as measured: the "
        "fit absorbs about 15 % of the variance of white noise at this window, so white noise "
        "of standard deviation sigma shows here as 0.92 sigma.\n\n";

  md << "## Speeds and time headways (US-101 tracks)\n\n"
     << "| quantity | n | mean | sd | p10 | median | p90 |\n|---|---|---|---|---|---|---|\n"
     << "| speed v_Vel (m/s) | " << r.speed_mps.n << " | " << SummaryCells(r.speed_mps) << " |\n"
     << "| Time_Headway (s) | " << r.time_headway_s.n << " | " << SummaryCells(r.time_headway_s)
     << " |\n\n"
     << "These are the validation targets; they describe the congested 07:50-08:35 periods and "
        "a subset biased toward lane-changing vehicles, so their lane-change rate ("
     << Fmt(result.real.LaneChangesPerVehicleKm(), 2) << " per vehicle-km over "
     << Fmt(result.real.vehicle_km, 1) << " vehicle-km) is far above that of all traffic.\n\n";

  md << "## Not calibrated here\n\n"
     << "MOBIL politeness, change threshold, safe braking and the keep-right bias, and the "
        "in-lane wander, need neighbour interactions or complete traffic that none of the pieces "
        "holds; they keep the literature values of `DefaultPopulation()`.\n\n";

  if (validation != nullptr) md << ValidationMarkdown(*validation);
  return md.str();
}

}  // namespace mpdm
