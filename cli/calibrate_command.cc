// `mpdm calibrate`: fit the driver population to the real NGSIM pieces, write it as JSON and
// document the fits (docs/calibration.md); optionally validate generated traffic against them.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "calibration_plots.h"
#include "command.h"
#include "mpdm/calibration/calibration.h"
#include "mpdm/calibration/data_sources.h"
#include "mpdm/calibration/highd_calibration.h"
#include "mpdm/calibration/report.h"
#include "mpdm/calibration/validation.h"
#include "mpdm/common/error.h"
#include "mpdm/common/highd.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/highd_recording.h"
#include "mpdm/traffic/scenario.h"
#include "progress.h"

namespace mpdm::cli {
namespace {

std::string DefaultDataDir() {
  const char* env = std::getenv("MPDM_DATA_DIR");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string("../shared/data");
}

void EnsureParent(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
}

void WriteText(const std::string& path, const std::string& text) {
  EnsureParent(path);
  std::ofstream out(path);
  if (!out) throw FileError(path, 0, "cannot open for writing");
  out << text;
  out.close();
  if (!out) throw FileError(path, 0, "write failed");
}

// One progress line per stage of the calibration, replaced when the stage changes.
class StageProgress {
 public:
  void operator()(std::string_view stage, std::size_t done, std::size_t total) {
    if (stage != stage_) {
      current_.reset();
      stage_ = std::string(stage);
      current_ = std::make_unique<Progress>(stage_, static_cast<double>(total), "items");
    }
    current_->Update(static_cast<double>(done));
    if (total > 0 && done >= total) {
      current_->Finish();
    }
  }

 private:
  std::string stage_;
  std::unique_ptr<Progress> current_;
};

nlohmann::json SummaryJson(const Summary& s) {
  return {{"n", s.n},     {"mean", s.mean},     {"stddev", s.stddev},
          {"p10", s.p10}, {"median", s.median}, {"p90", s.p90}};
}

nlohmann::json ParameterJson(const IdmParameterFit& f) {
  return {{"kept", SummaryJson(f.kept)},  {"identified", SummaryJson(f.identified)},
          {"at_lower_bound", f.at_lower}, {"at_upper_bound", f.at_upper},
          {"robust_median", f.median},    {"robust_log_sigma", f.log_sigma}};
}

nlohmann::json ReportJson(const CalibrationResult& r, const ValidationResult* v) {
  const CalibrationReport& c = r.report;
  nlohmann::json j = {
      {"data_dir", c.data_dir},
      {"population", ToJson(r.population)},
      {"idm",
       {{"episodes_available", c.idm.episodes_available},
        {"episodes_fitted", c.idm.episodes_fitted},
        {"not_converged", c.idm.not_converged},
        {"rejected_relative_error", c.idm.rejected_error},
        {"kept", c.idm.kept},
        {"v0", ParameterJson(c.idm.v0)},
        {"T", ParameterJson(c.idm.T)},
        {"s0", ParameterJson(c.idm.s0)},
        {"a", ParameterJson(c.idm.a)},
        {"b", ParameterJson(c.idm.b)},
        {"rmse_gap_m", SummaryJson(c.idm.rmse_gap_m)},
        {"relative_error", SummaryJson(c.idm.relative_error)}}},
      {"lane_changes",
       {{"crossings", c.lane_changes.crossings},
        {"accepted", c.lane_changes.accepted},
        {"duration_s", SummaryJson(c.lane_changes.duration_s)},
        {"lateral_speed_at_crossing_mps",
         SummaryJson(c.lane_changes.lateral_speed_at_crossing_mps)},
        {"peak_lateral_accel_mps2", SummaryJson(c.lane_changes.peak_lateral_accel_mps2)},
        {"fit_rmse_m", SummaryJson(c.lane_changes.rmse_m)}}},
      {"gaps",
       {{"rows", c.gaps.rows},
        {"lead",
         {{"mu", c.gaps.lead.mu},
          {"sigma", c.gaps.lead.sigma},
          {"excluded_non_positive", c.gaps.lead.excluded},
          {"median_data_m", c.gaps.lead_m.median},
          {"ks_d", c.gaps.lead_ks_d}}},
        {"lag",
         {{"mu", c.gaps.lag.mu},
          {"sigma", c.gaps.lag.sigma},
          {"excluded_non_positive", c.gaps.lag.excluded},
          {"median_data_m", c.gaps.lag_m.median},
          {"ks_d", c.gaps.lag_ks_d}}}}},
      {"noise",
       {{"longitudinal_m", c.noise.longitudinal_m},
        {"lateral_m", c.noise.lateral_m},
        {"samples", c.noise.samples}}},
      {"speed_mps", SummaryJson(c.speed_mps)},
      {"time_headway_s", SummaryJson(c.time_headway_s)}};
  if (v != nullptr) {
    nlohmann::json stats = nlohmann::json::array();
    for (const ComparedStatistic& s : v->statistics) {
      stats.push_back({{"name", s.name},
                       {"unit", s.unit},
                       {"real", SummaryJson(s.real)},
                       {"generated", SummaryJson(s.generated)},
                       {"ks_d", s.ks.d},
                       {"ks_p", s.ks.p_value}});
    }
    j["validation"] = {
        {"generated", v->generated_description},
        {"statistics", stats},
        {"real_lane_changes_per_vehicle_km", v->real_lane_changes_per_vehicle_km},
        {"generated_lane_changes_per_vehicle_km", v->generated_lane_changes_per_vehicle_km}};
  }
  return j;
}

nlohmann::json HighDJson(const HighDCalibrationResult& r, const ValidationResult& v) {
  const HighDCalibrationReport& c = r.report;
  nlohmann::json stats = nlohmann::json::array();
  for (const ComparedStatistic& s : v.statistics) {
    stats.push_back({{"name", s.name},
                     {"real_median", s.real.median},
                     {"generated_median", s.generated.median},
                     {"ks_d", s.ks.d}});
  }
  return {{"population", ToJson(r.population)},
          {"reference_speed_mps", r.reference_speed_mps},
          {"idm", {{"kept", c.idm.kept}, {"T", ParameterJson(c.idm.T)}}},
          {"free_speed",
           {{"cars", SummaryJson(c.free_speed.car_mps)},
            {"trucks", SummaryJson(c.free_speed.truck_mps)},
            {"truck_share", c.free_speed.truck_share},
            {"correction", c.free_speed.correction}}},
          {"critical_gaps",
           {{"drivers", c.critical_gaps.drivers},
            {"inconsistent", c.critical_gaps.inconsistent},
            {"lead_median_m", c.critical_gaps.lead_median()},
            {"lead_sigma", c.critical_gaps.params.lead_sigma},
            {"lag_median_m", c.critical_gaps.lag_median()},
            {"lag_sigma", c.critical_gaps.params.lag_sigma}}},
          {"wander",
           {{"phi", c.wander.phi},
            {"dt", c.wander.dt},
            {"sigma_e", c.wander.sigma_e},
            {"stationary_sd_m", c.wander.StationarySd()}}},
          {"velocity_error",
           {{"residuals", c.velocity_error.residuals},
            {"sd_longitudinal_mps", c.velocity_error.sd_longitudinal},
            {"correlation_longitudinal", c.velocity_error.correlation_longitudinal},
            {"sd_lateral_mps", c.velocity_error.sd_lateral},
            {"correlation_lateral", c.velocity_error.correlation_lateral}}},
          {"lane_change_duration_s", SummaryJson(c.lane_changes.duration_s)},
          {"validation",
           {{"generated", v.generated_description},
            {"statistics", stats},
            {"real_lane_changes_per_vehicle_km", v.real_lane_changes_per_vehicle_km},
            {"generated_lane_changes_per_vehicle_km", v.generated_lane_changes_per_vehicle_km}}}};
}

void PrintReport(const CalibrationResult& r, const ValidationResult* v) {
  const CalibrationReport& c = r.report;
  std::printf(
      "IDM         %zu of %zu fitted episodes kept (%zu not converged, %zu rel. error > "
      "0.5); RMSE gap median %.2f m\n",
      c.idm.kept, c.idm.episodes_fitted, c.idm.not_converged, c.idm.rejected_error,
      c.idm.rmse_gap_m.median);
  std::printf("            identified medians: T %.2f s, s0 %.2f m, a %.2f m/s^2, b %.2f m/s^2\n",
              c.idm.T.median, c.idm.s0.median, c.idm.a.median, c.idm.b.median);
  std::printf(
      "lane change %zu of %zu crossings fitted; duration %.2f +- %.2f s, lateral speed at "
      "crossing median %.2f m/s\n",
      c.lane_changes.accepted, c.lane_changes.crossings, c.lane_changes.duration_s.mean,
      c.lane_changes.duration_s.stddev, c.lane_changes.lateral_speed_at_crossing_mps.median);
  std::printf("gaps        lead median %.2f m (fit %.2f), lag median %.2f m (fit %.2f), %zu rows\n",
              c.gaps.lead_m.median, c.gaps.lead.Median(), c.gaps.lag_m.median, c.gaps.lag.Median(),
              c.gaps.rows);
  std::printf("noise       longitudinal %.3f m, lateral %.3f m\n", c.noise.longitudinal_m,
              c.noise.lateral_m);
  if (v != nullptr) {
    for (const ComparedStatistic& s : v->statistics) {
      std::printf("validate    %-32s median real %7.2f generated %7.2f  KS D %.3f\n",
                  s.name.c_str(), s.real.median, s.generated.median, s.ks.d);
    }
    std::printf("validate    lane changes per vehicle-km: real %.2f, generated %.2f\n",
                v->real_lane_changes_per_vehicle_km, v->generated_lane_changes_per_vehicle_km);
  }
}

void PrintHighDReport(const HighDCalibrationResult& r) {
  const HighDCalibrationReport& c = r.report;
  std::printf(
      "highD IDM   %zu of %zu fitted episodes kept; RMSE gap median %.2f m; identified medians "
      "T %.2f s, s0 %.2f m, a %.2f, b %.2f m/s^2\n",
      c.idm.kept, c.idm.episodes_fitted, c.idm.rmse_gap_m.median, c.idm.T.median, c.idm.s0.median,
      c.idm.a.median, c.idm.b.median);
  std::printf(
      "highD speed free cars median %.1f m/s (n %zu), trucks %.1f m/s (n %zu); trucks %.1f %%\n",
      c.free_speed.car_mps.median, c.free_speed.car_mps.n, c.free_speed.truck_mps.median,
      c.free_speed.truck_mps.n, 100 * c.free_speed.truck_share);
  std::printf(
      "highD gaps  %zu drivers (%zu with rejected gaps, %zu inconsistent, %zu alongside): critical "
      "lead median "
      "%.1f m (sigma %.2f), lag %.1f m (sigma %.2f); accepted alone: lead %.1f m, lag %.1f m\n",
      c.critical_gaps.drivers, c.critical_gaps.with_rejected, c.critical_gaps.inconsistent,
      c.critical_gaps.non_positive, c.critical_gaps.lead_median(),
      c.critical_gaps.params.lead_sigma, c.critical_gaps.lag_median(),
      c.critical_gaps.params.lag_sigma, c.accepted_lead.Median(), c.accepted_lag.Median());
  std::printf("highD lc    %zu of %zu crossings fitted; duration median %.2f s\n",
              c.lane_changes.accepted, c.lane_changes.crossings, c.lane_changes.duration_s.median);
  std::printf(
      "highD wander AR(1) phi %.3f at %.1f s, sigma_e %.3f m: sd %.3f m, correlation time %.1f s "
      "(%zu stretches)\n",
      c.wander.phi, c.wander.dt, c.wander.sigma_e, c.wander.StationarySd(),
      c.wander.CorrelationTimeS(), c.wander.series);
  std::printf(
      "highD velocity error sd %.4f / %.4f m/s, correlation %.2f / %.2f (along / lateral)\n",
      c.velocity_error.sd_longitudinal, c.velocity_error.sd_lateral,
      c.velocity_error.correlation_longitudinal, c.velocity_error.correlation_lateral);
}

int RunCalibrate(const ParsedArgs& args) {
  const std::string data_dir = args.Has("--data-dir") ? args.Get("--data-dir") : DefaultDataDir();
  if (!std::filesystem::is_directory(data_dir)) {
    throw InputError("data directory '" + data_dir +
                     "' not found (give --data-dir or set MPDM_DATA_DIR)");
  }
  const bool validate = args.Has("--validate-scenario");
  // Both validations (NGSIM with --validate-scenario, highD always) run this long and seeded so.
  GeneratorOptions generator;
  generator.minutes = args.GetDouble("--validate-minutes");
  if (!(generator.minutes > 0)) throw UsageError("--validate-minutes must be positive");
  const long seed = args.GetInt("--seed");
  if (seed < 0) throw UsageError("--seed must be >= 0");
  generator.seed = static_cast<std::uint64_t>(seed);
  // Fail early on a bad name.
  const ScenarioSpec scenario =
      validate ? MakeScenario(args.Get("--validate-scenario")) : ScenarioSpec{};
  const ScenarioSpec highd_scenario = MakeScenario(args.Get("--validate-highd-scenario"));

  const std::string sources_file =
      args.Has("--sources") ? args.Get("--sources") : DefaultCalibrationSourcesFile();
  const CalibrationSources sources = LoadCalibrationSources(sources_file);
  std::fprintf(stderr, "calibrating against %s (files named in %s)\n", data_dir.c_str(),
               sources_file.c_str());
  CalibrationResult result;
  {
    StageProgress stages;
    result = Calibrate(data_dir, sources, std::ref(stages));
  }

  HighDCalibrationResult highd;
  const bool with_highd = !sources.highd.fit.empty();
  ValidationResult highd_validation, highd_baseline;
  TrafficSamples highd_generated, highd_generated_baseline;
  if (with_highd) {
    {
      StageProgress stages;
      highd = CalibrateHighD(data_dir, sources, std::ref(stages));
    }
    // The held-out recordings against the highD-like scenario, driven by the new population
    // and, for comparison, by the NGSIM one fitted above (what the generator had before).
    GeneratorOptions g = generator;
    const auto samples_of = [&](const DriverPopulation& population, const std::string& label) {
      g.population = population;
      const GeneratedTraffic traffic = GenerateTraffic(highd_scenario, g);
      const std::vector<Recording> recordings =
          BuildHighDRecordings(RecordAsHighD(traffic, highd_scenario, population, g.seed));
      TrafficSamples t = TrafficSamplesFromRecordings(recordings);
      char description[200];
      std::snprintf(description, sizeof(description),
                    "scenario %s, %.1f recorded minutes, seed %llu, %s",
                    highd_scenario.name.c_str(), g.minutes, static_cast<unsigned long long>(g.seed),
                    label.c_str());
      t.description = description;
      return t;
    };
    std::fprintf(stderr, "validating %s against the held-out highD recordings\n",
                 highd_scenario.name.c_str());
    highd_generated = samples_of(highd.population, "highD population");
    highd_generated_baseline = samples_of(result.population, "NGSIM population");
    highd_validation = Validate(highd.validation_samples, highd_generated);
    highd_baseline = Validate(highd.validation_samples, highd_generated_baseline);
  }

  ValidationResult validation;
  if (validate) {
    generator.population = result.population;
    GeneratedTraffic traffic;
    {
      Progress progress("generate " + scenario.name, generator.warmup_s + generator.minutes * 60.0,
                        "sim s");
      generator.progress = [&progress](double done, double) { progress.Update(done); };
      traffic = GenerateTraffic(scenario, generator);
      progress.Finish();
    }
    std::fprintf(stderr, "extracting statistics of %zu generated rows\n",
                 traffic.table.rows.size());
    TrafficSamples generated = TrafficSamplesFromTable(traffic.table);
    char description[160];
    std::snprintf(description, sizeof(description),
                  "scenario %s, %.1f recorded minutes, seed %llu, calibrated population",
                  scenario.name.c_str(), generator.minutes,
                  static_cast<unsigned long long>(generator.seed));
    generated.description = description;
    validation = Validate(result.real, generated);
  }
  const ValidationResult* v = validate ? &validation : nullptr;

  const std::string population_path = args.Get("--out-population");
  const std::string doc_path = args.Get("--out-doc");
  std::string command = "mpdm calibrate";
  if (args.Has("--data-dir")) command += " --data-dir " + data_dir;
  if (args.Has("--sources")) command += " --sources " + sources_file;
  command += " --out-population " + population_path + " --out-doc " + doc_path;
  if (with_highd) {
    command += " --out-highd-population " + args.Get("--out-highd-population") +
               " --out-highd-doc " + args.Get("--out-highd-doc") + " --out-highd-figure " +
               args.Get("--out-highd-figure") + " --validate-highd-scenario " +
               args.Get("--validate-highd-scenario");
  }
  if (validate) command += " --validate-scenario " + scenario.name;
  if (validate || with_highd) {
    command +=
        " --validate-minutes " + args.Get("--validate-minutes") + " --seed " + args.Get("--seed");
  }
  result.report.command_line = command;
  EnsureParent(population_path);
  SavePopulation(result.population, population_path);
  if (with_highd) {
    const std::string highd_population = args.Get("--out-highd-population");
    const std::string highd_doc = args.Get("--out-highd-doc");
    highd.report.command_line = command;
    EnsureParent(highd_population);
    SavePopulation(highd.population, highd_population);
    const std::string figure = args.Get("--out-highd-figure");
    const std::vector<SampleSide> sides = {
        {"real, held out", &highd.validation_samples},
        {"generated, highD population", &highd_generated},
        {"generated, NGSIM population", &highd_generated_baseline}};
    EnsureParent(figure);
    ValidationCdfFigure(sides, "Validation: " + highd_scenario.name + " against held-out highD")
        .SavePng(figure);
    const std::filesystem::path doc_dir = std::filesystem::absolute(highd_doc).parent_path();
    WriteText(highd_doc,
              HighDCalibrationMarkdown(
                  highd, &highd_validation, &highd_baseline,
                  std::filesystem::absolute(figure).lexically_relative(doc_dir).generic_string()));
    std::fprintf(stderr, "wrote %s, %s and %s\n", highd_population.c_str(), highd_doc.c_str(),
                 figure.c_str());
  }
  WriteText(doc_path, CalibrationMarkdown(result, v));
  std::fprintf(stderr, "wrote %s and %s\n", population_path.c_str(), doc_path.c_str());

  if (args.Has("--json")) {
    nlohmann::json j = ReportJson(result, v);
    if (with_highd) j["highd"] = HighDJson(highd, highd_validation);
    std::cout << j.dump(2) << "\n";
  } else {
    PrintReport(result, v);
    if (with_highd) PrintHighDReport(highd);
  }
  return 0;
}

}  // namespace

void RegisterCalibrateCommand(Registry& registry) {
  registry.Add(
      {.path = {"calibrate"},
       .summary = "fit the driver populations to real NGSIM and highD traffic and document them",
       .description =
           "Fits the driver population to the real NGSIM pieces in the data directory: IDM\n"
           "per car-following episode (I-80 per-lane files, US-101 subset tracks), the\n"
           "lane-change duration from logistic fits of the US-101 lane changes, log-normal\n"
           "gap acceptance from 1,012 real lane changes, and measurement noise from the raw\n"
           "US-101 sample. Writes the population as JSON and the fits, errors and counts as\n"
           "markdown. With --validate-scenario, also generates that scenario with the new\n"
           "population and compares its statistics with the real ones (KS distance).\n"
           "\n"
           "When the sources file names highD recordings (calibration/data/sources.json\n"
           "does), also fits a second population to them: IDM with the real leader, desired\n"
           "speeds of free drivers, trucks, critical gaps from accepted and rejected gaps\n"
           "(Troutbeck), lane-change profile, AR(1) wander, lane-change rates. It is\n"
           "validated by generating --validate-highd-scenario and comparing it with the\n"
           "held-out recordings, beside the same scenario with the NGSIM population.\n"
           "highD is for non-commercial research use only, and so is that population.\n"
           "\n"
           "The data directory defaults to $MPDM_DATA_DIR, else ../shared/data; output\n"
           "paths are relative to the working directory (run from the repository root).",
       .options = {{.name = "--data-dir",
                    .value_name = "DIR",
                    .help = "the real data (ngsim/, ngsim_raw/, highd/, ...)",
                    .default_value = "$MPDM_DATA_DIR or ../shared/data"},
                   {.name = "--sources",
                    .value_name = "FILE.json",
                    .help = "which files of the data directory to fit, by role",
                    .default_value = "calibration/data/sources.json"},
                   {.name = "--out-population",
                    .value_name = "FILE.json",
                    .help = "population output",
                    .default_value = "traffic/data/population.json"},
                   {.name = "--out-doc",
                    .value_name = "FILE.md",
                    .help = "documentation output",
                    .default_value = "docs/calibration.md"},
                   {.name = "--out-highd-population",
                    .value_name = "FILE.json",
                    .help = "population fitted to highD (when the sources name highD recordings)",
                    .default_value = "traffic/data/population_highd.json"},
                   {.name = "--out-highd-doc",
                    .value_name = "FILE.md",
                    .help = "documentation of the highD fits and validation",
                    .default_value = "docs/calibration-highd.md"},
                   {.name = "--out-highd-figure",
                    .value_name = "FILE.png",
                    .help = "distribution functions of the highD validation, embedded in the doc",
                    .default_value = "docs/images/calibration-highd-validation.png"},
                   {.name = "--validate-highd-scenario",
                    .value_name = "NAME",
                    .help = "the scenario validated against the held-out highD recordings",
                    .default_value = "highd-free"},
                   {.name = "--validate-scenario",
                    .value_name = "NAME",
                    .help = "generate this scenario (see 'mpdm generate --list') and validate"},
                   {.name = "--validate-minutes",
                    .value_name = "M",
                    .help = "recorded minutes of the validation run",
                    .default_value = "10"},
                   {.name = "--seed",
                    .value_name = "S",
                    .help = "seed of the validation run",
                    .default_value = "1"},
                   {.name = "--json", .help = "machine-readable report on stdout"}},
       .run = RunCalibrate});
}

}  // namespace mpdm::cli
