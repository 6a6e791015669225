#include "mpdm/calibration/calibration.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <sstream>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

// The q-quantile of the finite values.
double QuantileOf(std::vector<double> v, double q) {
  std::erase_if(v, [](double x) { return !std::isfinite(x); });
  return Percentile(std::move(v), q);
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

std::string Join(const std::string& dir, const std::string& relative) {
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

Distribution LogNormalOf(const IdmParameterFit& f) {
  const double s2 = f.log_sigma * f.log_sigma;
  const double mean = f.median * std::exp(0.5 * s2);
  return Distribution::LogNormal(mean, mean * std::sqrt(std::expm1(s2)), f.lower, f.upper);
}

Distribution NormalOf(const std::vector<double>& v) {
  const Summary s = Summarise(v);
  return Distribution::Normal(s.mean, s.stddev, QuantileOf(v, 0.025), QuantileOf(v, 0.975));
}

LaneChangePopulationFit SummariseLaneChanges(std::span<const LaneChangeObservation> observations) {
  LaneChangePopulationFit lc;
  std::map<std::string, std::size_t> rejections;
  std::vector<double> duration, crossing_speed, peak_speed, peak_accel, shift, rmse;
  for (const LaneChangeObservation& o : observations) {
    ++lc.crossings;
    if (!o.accepted) {
      ++rejections[o.rejected_because];
      continue;
    }
    ++lc.accepted;
    (o.to_lane < o.from_lane ? lc.left : lc.right)++;
    duration.push_back(o.fit.DurationS());
    crossing_speed.push_back(o.lateral_speed_at_crossing_mps);
    peak_speed.push_back(o.fit.PeakLateralSpeed());
    peak_accel.push_back(o.fit.PeakLateralAccel());
    shift.push_back(std::fabs(o.fit.dy));
    rmse.push_back(o.fit.rmse_m);
  }
  lc.duration_s = Summarise(duration);
  lc.lateral_speed_at_crossing_mps = Summarise(crossing_speed);
  lc.peak_lateral_speed_mps = Summarise(peak_speed);
  lc.peak_lateral_accel_mps2 = Summarise(peak_accel);
  lc.shift_m = Summarise(shift);
  lc.rmse_m = Summarise(rmse);
  lc.rejections.assign(rejections.begin(), rejections.end());
  return lc;
}

IdmPopulationFit FitIdmPopulation(const std::vector<CarFollowingEpisode>& episodes,
                                  const IdmPopulationOptions& options,
                                  const CalibrationProgress& progress) {
  IdmPopulationFit idm;
  idm.episodes_available = episodes.size();
  std::vector<std::size_t> chosen(episodes.size());
  std::iota(chosen.begin(), chosen.end(), 0);
  if (chosen.size() > options.max_episodes) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(chosen.begin(), chosen.end(), rng);
    chosen.resize(options.max_episodes);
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
  return idm;
}

CalibrationResult Calibrate(const std::string& data_dir, const CalibrationSources& sources,
                            const CalibrationProgress& progress,
                            const CalibrationOptions& options) {
  CalibrationResult result;
  CalibrationReport& report = result.report;
  report.data_dir = data_dir;
  report.options = options;
  TrafficSamples& real = result.real;
  real.description = sources.description;

  // --- Car-following episodes.
  std::vector<CarFollowingEpisode> episodes;
  const CarFollowingOptions cf_options;
  std::size_t file_index = 0;
  const std::size_t file_total = sources.car_following_dtw.size() + sources.us101_tracks.size();
  for (const std::string& rel : sources.car_following_dtw) {
    Report(progress, "reading car-following data", file_index++, file_total);
    const DtwTable table = ReadDtwFile(Join(data_dir, rel));
    std::vector<CarFollowingEpisode> e = DtwEpisodes(table, cf_options);
    report.sources.push_back(
        {rel, "car following (IDM fit)", table.rows.size(), table.vehicles, e.size()});
    std::move(e.begin(), e.end(), std::back_inserter(episodes));
  }
  std::vector<NgsimTable> us101;
  for (const std::string& rel : sources.us101_tracks) {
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
  idm = FitIdmPopulation(episodes,
                         {.idm = options.idm,
                          .max_episodes = options.max_idm_episodes,
                          .seed = options.seed,
                          .max_relative_error = options.max_relative_error},
                         progress);

  // --- Lane changes, speeds, headways of the US-101 tracks.
  std::vector<LaneChangeObservation> observations;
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
      for (LaneChangeObservation& o : AnalyseLaneChanges(rec, crossings, options.lane_change)) {
        if (o.accepted) {
          real.lane_change_duration_s.push_back(o.fit.DurationS());
          real.lateral_speed_at_crossing_mps.push_back(o.lateral_speed_at_crossing_mps);
        }
        observations.push_back(std::move(o));
      }
    }
    report.sources.push_back({sources.us101_tracks[f],
                              "lane changes (crossings), speeds, time headways", table.rows.size(),
                              DistinctVehicles(table), crossings_here});
  }
  Report(progress, "fitting lane changes", us101.size(), us101.size());
  LaneChangePopulationFit& lc = report.lane_changes;
  lc = SummariseLaneChanges(observations);
  if (lc.accepted < 10) {
    throw InputError("calibration: only " + std::to_string(lc.accepted) +
                     " lane changes could be fitted");
  }
  report.speed_mps = Summarise(real.speed_mps);
  report.time_headway_s = Summarise(real.time_headway_s);

  // --- Gap acceptance.
  Report(progress, "fitting gap acceptance", 0, 1);
  const GapFeatures gaps = ReadGapFeatures(Join(data_dir, sources.gap_features));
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
  report.sources.push_back(
      {sources.gap_features, "gap acceptance (log-normal fits)", gap.rows, 0, gap.rows});
  Report(progress, "fitting gap acceptance", 1, 1);

  // --- Measurement noise.
  Report(progress, "estimating measurement noise", 0, 1);
  const NgsimTable raw = ReadNgsimFile(Join(data_dir, sources.raw_positions));
  report.noise = EstimateMeasurementNoise(raw, 7);
  report.sources.push_back({sources.raw_positions, "measurement noise (raw positions)",
                            raw.rows.size(), DistinctVehicles(raw), report.noise.samples});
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
      FormatFixed(report.speed_mps.median, 1) + " m/s; " + std::to_string(idm.v0.at_upper) +
      " of " + std::to_string(idm.kept) +
      " kept IDM fits put v0 at its upper bound), so free-flow desired speeds are not observed; "
      "the literature spread is kept";
  std::ostringstream prov;
  prov << "mpdm calibrate on " << data_dir << ": IDM (T, s0, a, b) from " << idm.kept << " of "
       << idm.episodes_fitted << " fitted car-following episodes (I-80 per-lane DTW files, US-101 "
       << "subset tracks); lane_change_duration_s from " << lc.accepted
       << " logistic fits to US-101 lane changes; min gaps from " << gap.rows << " lane changes of "
       << sources.gap_features << "; noise from " << sources.raw_positions
       << "; desired_speed_factor, MOBIL and wander: literature defaults";
  p.provenance = prov.str();
  return result;
}

}  // namespace mpdm
