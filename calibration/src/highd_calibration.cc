#include "mpdm/calibration/highd_calibration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <numbers>
#include <sstream>

#include "mpdm/calibration/validation.h"
#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/highd_recording.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {
namespace {

void Report(const CalibrationProgress& progress, std::string_view stage, std::size_t done,
            std::size_t total) {
  if (progress) progress(stage, done, total);
}

// Free driving: nothing ahead in the lane within the time gap, where the section ahead is long
// enough to have shown it. One mean speed per vehicle, so long tracks do not weigh more.
void AddFreeSpeeds(const TrafficIndex& index, double free_time_gap_s, double free_distance_m,
                   std::vector<double>& cars, std::vector<double>& trucks) {
  const Recording& rec = index.recording();
  const double end = rec.road.s_end();
  for (std::size_t ti = 0; ti < rec.tracks.size(); ++ti) {
    const Track& t = rec.tracks[ti];
    double sum = 0;
    std::size_t n = 0;
    for (const TrackPoint& p : t.points) {
      const double reach = std::max(free_time_gap_s * p.vx, free_distance_m);
      if (!rec.road.IsMain(p.lane_id) || p.x + 0.5 * t.length + reach > end) continue;
      const auto lead = index.Ahead(p.frame, p.lane_id, p.x, ti);
      if (lead && index.BumperGap({ti, &p}, *lead) <= reach) continue;
      sum += p.vx;
      ++n;
    }
    if (n >= 10) (t.vehicle_class == 3 ? trucks : cars).push_back(sum / static_cast<double>(n));
  }
}

// A fitted log-normal truncated to its central 90 %: a critical gap beyond its 95 % quantile is
// a driver who never changes lanes, which the lane-change rates, not the gaps, should produce.
Distribution LogNormalOfFit(double mu, double sigma) {
  const double mean = std::exp(mu + 0.5 * sigma * sigma);
  const double sd = mean * std::sqrt(std::expm1(sigma * sigma));
  const double z = 1.6448536269514722;  // the 5 % and 95 % quantiles: mu -+ z sigma
  return Distribution::LogNormal(mean, sd, std::exp(mu - z * sigma), std::exp(mu + z * sigma));
}

// Desired-speed factors: a normal about 1 (the median free speed) with the spread of the
// interquartile range, truncated to the central 95 %; robust to the few slow "free" vehicles
// that are held up by traffic beyond the section.
Distribution FactorOf(std::vector<double> factors) {
  const Summary s = Summarise(factors);
  const double sd = (s.p75 - s.p25) / 1.349;
  return Distribution::Normal(1.0, sd, Percentile(factors, 0.025), Percentile(factors, 0.975));
}

// Every decision instant of `recordings`, one group per recording (and direction).
// A single recording is held out by quarters of its vehicles instead.
std::vector<LaneChoiceObservation> ReadLaneChoices(std::span<const Recording> recordings,
                                                   const LaneChoiceOptions& options) {
  std::vector<LaneChoiceObservation> out;
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    const Recording& rec = recordings[r];
    std::vector<LaneChoiceObservation> o = LaneChoiceObservations(
        TrafficIndex(rec), FindLaneCrossings(rec), options, static_cast<int>(r));
    std::move(o.begin(), o.end(), std::back_inserter(out));
  }
  if (recordings.size() == 1) {
    for (std::size_t i = 0; i < out.size(); ++i)
      out[i].group = static_cast<int>(4 * i / out.size());
  }
  return out;
}

// The lane-choice reading with the fitted IDM medians and desired speeds.
LaneChoiceOptions FittedLaneChoiceOptions(LaneChoiceOptions options,
                                          const HighDCalibrationReport& report,
                                          const DriverPopulation& population,
                                          double reference_speed_mps) {
  options.idm.T = report.idm.T.median;
  options.idm.s0 = report.idm.s0.median;
  options.idm.a = report.idm.a.median;
  options.idm.b = report.idm.b.median;
  options.idm.delta = population.idm_delta;
  options.safe_braking = population.safe_braking;
  options.car_desired_speed_mps = reference_speed_mps * population.desired_speed_factor.mean;
  options.truck_desired_speed_mps = options.car_desired_speed_mps * population.truck_speed_factor;
  return options;
}

double ChangeShare(std::span<const LaneChoiceObservation> observations) {
  return observations.empty() ? 0.0
                              : static_cast<double>(CountChanges(observations)) /
                                    static_cast<double>(observations.size());
}

// `scenario` generated with `population`, its free-flow speed the real cars' median free speed.
std::vector<Recording> Simulate(const std::string& scenario_name, double reference_speed_mps,
                                double minutes, const DriverPopulation& population) {
  ScenarioSpec scenario = MakeScenario(scenario_name);
  scenario.free_flow_speed = reference_speed_mps;
  GeneratorOptions g;
  g.minutes = minutes;
  g.population = population;
  return BuildHighDRecordings(
      RecordAsHighD(GenerateTraffic(scenario, g), scenario, population, g.seed));
}

// The candidate models by held-out likelihood; the population takes the best of those the
// generator can drive (every one with MOBIL's terms).
LaneChoiceReport FitLaneChoices(std::span<const Recording> fit,
                                std::span<const Recording> validation,
                                const LaneChoiceOptions& options,
                                const CalibrationProgress& progress) {
  constexpr LaneChoiceModel kModels[] = {LaneChoiceModel::kRate, LaneChoiceModel::kSelfish,
                                         LaneChoiceModel::kMobil, LaneChoiceModel::kMobilTrucks};
  const std::size_t stages = std::size(kModels) + 1;
  Report(progress, "fitting lane choices", 0, stages);
  const std::vector<LaneChoiceObservation> observations = ReadLaneChoices(fit, options);
  const std::vector<LaneChoiceObservation> held_out = ReadLaneChoices(validation, options);
  LaneChoiceReport out;
  out.fit_change_share = ChangeShare(observations);
  out.validation_changes = CountChanges(held_out);
  out.validation_observations = held_out.size();
  double best = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < std::size(kModels); ++k) {
    Report(progress, "fitting lane choices", k + 1, stages);
    out.models.push_back(CrossValidateLaneChoice(observations, kModels[k]));
    const LaneChoiceComparison& m = out.models.back();
    out.validation_log_likelihood.push_back(
        held_out.empty() ? 0.0 : LaneChoiceLogLikelihood(held_out, m.fit));
    if (m.fit.has_mobil && m.held_out_log_likelihood > best) {
      best = m.held_out_log_likelihood;
      out.chosen = m.model;
    }
  }
  Report(progress, "fitting lane choices", stages, stages);
  return out;
}

// Not every chosen lane is reached: a driver waits for its critical gap and gives up after its
// patience, decides only outside its cool-down, and is judged by its own IDM where the reading
// used the medians. So the fitted choice changes lanes less often than real drivers. With changes
// rare, P(change) is about exp(-threshold / scale) times a factor of the traffic, so the
// threshold is shifted by scale ln(real / generated) share of decision instants with a change,
// both read the same way (LaneChoiceObservations), until the generated share is within 5 %.
void CorrectChoiceRate(const HighDCalibrationOptions& options,
                       const LaneChoiceOptions& choice_options, double reference_speed_mps,
                       const CalibrationProgress& progress, DriverPopulation& p,
                       LaneChoiceReport& report) {
  constexpr int kRounds = 4;
  const double target = report.fit_change_share;
  for (int round = 0; round < kRounds && target > 0; ++round) {
    Report(progress, "correcting the lane-change rate by simulation", round, kRounds);
    const std::vector<Recording> simulated =
        Simulate(options.speed_scenario, reference_speed_mps, options.choice_scenario_minutes, p);
    const double share = ChangeShare(ReadLaneChoices(simulated, choice_options));
    report.simulated_change_share.push_back(share);
    if (share > 0 && std::fabs(share / target - 1.0) < 0.05) break;
    // No change at all: as if half of one had been seen.
    const double seen = std::max(share, 0.5 / 1e4);
    const double shift = p.change_choice_scale * std::log(target / seen);
    const double threshold = std::max(0.0, p.change_threshold.mean - shift);
    report.threshold_shift += p.change_threshold.mean - threshold;
    p.change_threshold = Distribution::Constant(threshold);
  }
  Report(progress, "correcting the lane-change rate by simulation", kRounds, kRounds);
}

// The generator's path takes the drawn duration, but what the recordings show is the 5-95 % span
// of the lateral motion (the logistic fit), which the preparation drift, the tracking's lag and
// the path's own shape make longer or shorter than the planned path. The duration is scaled by
// real over generated median, both measured the same way, until they are within 3 %.
void CorrectLaneChangeDuration(const HighDCalibrationOptions& options, double reference_speed_mps,
                               const CalibrationProgress& progress, DriverPopulation& p,
                               HighDCalibrationReport& report) {
  constexpr int kRounds = 3;
  const double target = report.lane_changes.duration_s.median;
  DurationCorrection& c = report.duration_correction;
  for (int round = 0; round < kRounds && target > 0; ++round) {
    Report(progress, "correcting the lane-change duration by simulation", round, kRounds);
    std::vector<double> simulated;
    for (const Recording& rec : Simulate(options.speed_scenario, reference_speed_mps,
                                         options.choice_scenario_minutes, p)) {
      for (const LaneChangeObservation& o :
           AnalyseLaneChanges(rec, FindLaneCrossings(rec), options.lane_change)) {
        if (o.accepted) simulated.push_back(o.fit.DurationS());
      }
    }
    if (simulated.size() < 10) break;
    const double median = Summarise(simulated).median;
    c.simulated_median_s.push_back(median);
    if (std::fabs(median / target - 1.0) < 0.03) break;
    const double f = target / median;
    c.factor *= f;
    Distribution& d = p.lane_change_duration_s;
    d = Distribution::Normal(d.mean * f, d.stddev * f, d.min * f, d.max * f);
  }
  Report(progress, "correcting the lane-change duration by simulation", kRounds, kRounds);
}

}  // namespace

HighDCalibrationResult CalibrateOnRecordings(std::span<const Recording> fit,
                                             std::span<const Recording> validation,
                                             const CalibrationProgress& progress,
                                             const HighDCalibrationOptions& options) {
  CheckArgument(!fit.empty(), "fit", "needs at least one recording");
  HighDCalibrationResult result;
  HighDCalibrationReport& report = result.report;
  report.options = options;
  report.rates.density_edges = options.density_edges;

  std::vector<CarFollowingEpisode> episodes;
  std::vector<GapObservation> gaps;
  std::vector<std::vector<double>> wander;
  std::vector<LaneChangeObservation> lane_changes;
  std::vector<double> free_cars, free_trucks;
  double wander_dt = 0;
  std::size_t vehicles = 0, trucks = 0;
  for (std::size_t r = 0; r < fit.size(); ++r) {
    Report(progress, "measuring the highD recordings", r, fit.size());
    const Recording& rec = fit[r];
    const TrafficIndex index(rec);
    const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
    std::vector<CarFollowingEpisode> e = FollowingEpisodes(index, options.following);
    std::move(e.begin(), e.end(), std::back_inserter(episodes));
    std::vector<GapObservation> g = GapObservations(index, crossings, options.gaps);
    std::move(g.begin(), g.end(), std::back_inserter(gaps));
    const double dt = LaneKeepingOffsetStep(rec);
    if (wander_dt > 0 && std::fabs(dt - wander_dt) > 1e-9) {
      throw InputError("calibration: the highD recordings mix frame rates (" + rec.source + ")");
    }
    wander_dt = dt;
    std::vector<std::vector<double>> w = LaneKeepingOffsets(rec, crossings, options.wander);
    std::move(w.begin(), w.end(), std::back_inserter(wander));
    std::vector<LaneChangeObservation> lc = AnalyseLaneChanges(rec, crossings, options.lane_change);
    std::move(lc.begin(), lc.end(), std::back_inserter(lane_changes));
    AccumulateLaneChangeRates(index, crossings, report.rates);
    AddFreeSpeeds(index, options.free_time_gap_s, options.free_distance_m, free_cars, free_trucks);
    for (const Track& t : rec.tracks) {
      ++vehicles;
      trucks += t.vehicle_class == 3 ? 1 : 0;
    }
  }
  Report(progress, "measuring the highD recordings", fit.size(), fit.size());

  report.idm = FitIdmPopulation(episodes, options.idm, progress);
  Report(progress, "fitting critical gaps and wander", 0, 1);
  report.gap_observations = gaps.size();
  report.critical_gaps = FitCriticalGaps(gaps);
  std::vector<double> lead, lag;
  for (const GapObservation& o : gaps) {
    if (std::isfinite(o.accepted.lead_m)) lead.push_back(o.accepted.lead_m);
    if (std::isfinite(o.accepted.lag_m)) lag.push_back(o.accepted.lag_m);
  }
  report.accepted_lead = FitLogNormal(lead);
  report.accepted_lag = FitLogNormal(lag);
  report.wander = FitAr1(wander, wander_dt);
  // Only release-format files have velocities of their own to compare with their positions.
  if (std::any_of(fit.begin(), fit.end(),
                  [](const Recording& r) { return r.format == RecordingFormat::kHighD; })) {
    report.velocity_error = FitVelocityError(fit);
  }
  report.lane_changes = SummariseLaneChanges(lane_changes);
  Report(progress, "fitting critical gaps and wander", 1, 1);
  if (report.lane_changes.accepted < 10 || free_cars.size() < 10) {
    throw InputError("calibration: too few fitted lane changes (" +
                     std::to_string(report.lane_changes.accepted) + ") or free-driving cars (" +
                     std::to_string(free_cars.size()) + ") in the highD recordings");
  }

  FreeSpeedFit& fs = report.free_speed;
  fs.car_mps = Summarise(free_cars);
  fs.truck_mps = Summarise(free_trucks);
  fs.truck_share = vehicles > 0 ? static_cast<double>(trucks) / static_cast<double>(vehicles) : 0;
  const LaneChangeRates& rates = report.rates;
  std::vector<std::size_t> order(rates.lanes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return rates.lanes[a] < rates.lanes[b]; });
  double car_km = 0, truck_km = 0;
  for (const auto& k : rates.per_lane_class_km) {
    car_km += k[0];
    truck_km += k[1];
  }
  for (std::size_t i : order) {
    const std::array<double, 2>& km = rates.per_lane_class_km[i];
    fs.lanes.push_back(rates.lanes[i]);
    fs.car_lane_share.push_back(car_km > 0 ? km[0] / car_km : 0);
    fs.truck_lane_share.push_back(truck_km > 0 ? km[1] / truck_km : 0);
  }

  Report(progress, "measuring real traffic for the validation", 0, 1);
  result.fit_samples = TrafficSamplesFromRecordings(fit);
  if (!validation.empty()) result.validation_samples = TrafficSamplesFromRecordings(validation);
  Report(progress, "measuring real traffic for the validation", 1, 1);

  // --- The population.
  DriverPopulation& p = result.population;
  p = DefaultPopulation();
  p.time_gap_s = LogNormalOf(report.idm.T);
  p.jam_distance_m = LogNormalOf(report.idm.s0);
  p.max_accel = LogNormalOf(report.idm.a);
  p.comfortable_decel = LogNormalOf(report.idm.b);
  p.idm_delta = options.idm.idm.lower.delta;
  // IDM drives free at v0: the free speeds are the desired speeds, relative to the cars' median.
  result.reference_speed_mps = fs.car_mps.median;
  std::vector<double> factors;
  for (double v : free_cars) factors.push_back(v / fs.car_mps.median);
  p.desired_speed_factor = FactorOf(std::move(factors));
  if (fs.truck_mps.n >= 10) p.truck_speed_factor = fs.truck_mps.median / fs.car_mps.median;
  if (!options.speed_scenario.empty()) {
    Report(progress, "correcting desired speeds by simulation", 0, 1);
    const std::vector<Recording> simulated = Simulate(
        options.speed_scenario, result.reference_speed_mps, options.speed_scenario_minutes, p);
    std::vector<double> sim_cars, sim_trucks;
    for (const Recording& rec : simulated) {
      AddFreeSpeeds(TrafficIndex(rec), options.free_time_gap_s, options.free_distance_m, sim_cars,
                    sim_trucks);
    }
    if (sim_cars.size() >= 10) {
      fs.simulated_car_median_mps = Summarise(sim_cars).median;
      fs.correction = result.reference_speed_mps / fs.simulated_car_median_mps;
      Distribution& f = p.desired_speed_factor;
      f = Distribution::Normal(f.mean * fs.correction, f.stddev * fs.correction,
                               f.min * fs.correction, f.max * fs.correction);
    }
    Report(progress, "correcting desired speeds by simulation", 1, 1);
  }
  const LaneChoiceOptions choice_options =
      FittedLaneChoiceOptions(options.lane_choice, report, p, result.reference_speed_mps);
  report.lane_choice = FitLaneChoices(fit, validation, choice_options, progress);
  const LaneChoiceComparison* chosen = nullptr;
  for (const LaneChoiceComparison& m : report.lane_choice.models) {
    if (m.model == report.lane_choice.chosen) chosen = &m;
  }
  if (chosen != nullptr && chosen->fit.has_mobil) {
    const MobilChoiceParams& m = chosen->fit.mobil;
    p.politeness = Distribution::Constant(m.politeness);
    p.change_threshold = Distribution::Constant(m.threshold);
    // MOBIL's bias is a keep-right rule; a fitted preference for the left is no rule drivers
    // follow (generated traffic without the bias reads as -0.2): 0 then, the fit reported.
    p.bias_right = std::max(0.0, m.bias_right);
    p.change_choice_scale = m.scale;
    p.truck_threshold_extra = m.truck_threshold_extra;
  }
  const CriticalGapParams& c = report.critical_gaps.params;
  p.min_lead_gap_m = LogNormalOfFit(c.lead_mu, c.lead_sigma);
  p.min_lag_gap_m = LogNormalOfFit(c.lag_mu, c.lag_sigma);
  std::vector<double> durations;
  for (const LaneChangeObservation& o : lane_changes) {
    if (o.accepted) durations.push_back(o.fit.DurationS());
  }
  p.lane_change_duration_s = NormalOf(durations);
  // The generator's wander is a sinusoid per driver, which can match two moments of the fitted
  // process: the sd of the offset (amplitude sqrt 2 sd) and the sd of the lateral speed at the
  // file's rate, sd sqrt(2 (1 - phi)) / dt for an AR(1) (period 2 pi sd / that). A stretch that
  // only drifts (phi >= 1) gives the sd about the stretches' means and the speed of its steps.
  const Ar1Fit& w = report.wander;
  const double sd = w.phi < 1 ? w.StationarySd() : w.centred_sd_m;
  const double speed_sd = w.phi < 1 ? sd * std::sqrt(2 * (1 - w.phi)) / w.dt : w.sigma_e / w.dt;
  p.lane_offset_mean_m = w.mean_removed_m;
  p.lane_offset_sd_m = w.offset_sd_m;
  p.wander_amplitude_m = std::numbers::sqrt2 * sd;
  p.wander_period_s = speed_sd > 0 ? std::max(1.0, 2 * std::numbers::pi * sd / speed_sd) : 60.0;
  // highD's positions are smoothed by its own processing: no white noise on them to copy. What
  // its files do carry is velocities that differ from the positions' differences, and generated
  // traffic is recorded with that error (traffic/highd_recording.h).
  p.noise_longitudinal_m = 0.0;
  p.noise_lateral_m = 0.0;
  p.velocity_error_longitudinal_mps = report.velocity_error.sd_longitudinal;
  p.velocity_error_lateral_mps = report.velocity_error.sd_lateral;
  p.velocity_error_longitudinal_correlation = report.velocity_error.correlation_longitudinal;
  p.velocity_error_lateral_correlation = report.velocity_error.correlation_lateral;
  if (!options.speed_scenario.empty() && p.change_choice_scale > 0) {
    CorrectChoiceRate(options, choice_options, result.reference_speed_mps, progress, p,
                      report.lane_choice);
  }
  if (!options.speed_scenario.empty()) {
    CorrectLaneChangeDuration(options, result.reference_speed_mps, progress, p, report);
  }
  std::ostringstream prov;
  prov << "mpdm calibrate on highD recordings (non-commercial research use only, as highD): IDM "
       << "(T, s0, a, b) from " << report.idm.kept << " of " << report.idm.episodes_fitted
       << " car-following episodes with the real leader; desired speeds from " << free_cars.size()
       << " free-driving cars (reference " << FormatFixed(result.reference_speed_mps, 1)
       << " m/s) and " << free_trucks.size() << " trucks; critical gaps by maximum likelihood from "
       << report.critical_gaps.drivers << " lane changes with their rejected gaps; "
       << "lane_change_duration_s from " << durations.size() << " logistic fits; wander from an "
       << "AR(1) fit to " << report.wander.series << " lane-keeping stretches; MOBIL as a "
       << "discrete choice (" << Name(report.lane_choice.chosen) << ") from "
       << (chosen != nullptr ? chosen->fit.observations : 0) << " decision instants with "
       << (chosen != nullptr ? chosen->fit.changes : 0) << " lane changes";
  p.provenance = prov.str();
  return result;
}

HighDCalibrationResult CalibrateHighD(const std::string& data_dir,
                                      const CalibrationSources& sources,
                                      const CalibrationProgress& progress,
                                      const HighDCalibrationOptions& options) {
  if (sources.highd.fit.empty()) {
    throw InputError("calibration: the sources name no highD recordings to fit ('highd.fit')");
  }
  std::vector<Recording> fit, validation;
  std::vector<HighDRecordingCount> counts;
  const std::size_t files = sources.highd.fit.size() + sources.highd.validation.size();
  std::size_t done = 0;
  const auto read = [&](const std::string& rel, const char* role, std::vector<Recording>& into) {
    Report(progress, "reading the highD recordings", done++, files);
    const std::string path = (std::filesystem::path(data_dir) / rel).string();
    for (Recording& rec : LoadRecordings(path)) {
      if (rec.format != RecordingFormat::kHighD) {
        throw FileError(path, 0, "is not a highD tracks file");
      }
      HighDRecordingCount n;
      n.file = rel;
      n.direction = rec.driving_direction;
      n.role = role;
      n.tracks = rec.tracks.size();
      for (const Track& t : rec.tracks) {
        n.trucks += t.vehicle_class == 3 ? 1 : 0;
        n.vehicle_km += std::fabs(t.points.back().x - t.points.front().x) / 1000.0;
      }
      n.crossings = FindLaneCrossings(rec).size();
      n.duration_s = rec.duration_s();
      for (const Lane& l : rec.road.lanes()) n.main_lanes += l.kind == LaneKind::kMain ? 1 : 0;
      counts.push_back(n);
      into.push_back(std::move(rec));
    }
  };
  for (const std::string& rel : sources.highd.fit) read(rel, "fit", fit);
  for (const std::string& rel : sources.highd.validation) read(rel, "validation", validation);
  Report(progress, "reading the highD recordings", files, files);
  HighDCalibrationResult result = CalibrateOnRecordings(fit, validation, progress, options);
  result.report.data_dir = data_dir;
  result.report.description = sources.highd.description;
  result.report.recordings = std::move(counts);
  result.fit_samples.description = "highD " + sources.highd.description;
  result.validation_samples.description = "held-out highD recordings";
  return result;
}

}  // namespace mpdm
