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

#include "command.h"
#include "mpdm/calibration/calibration.h"
#include "mpdm/calibration/data_sources.h"
#include "mpdm/calibration/report.h"
#include "mpdm/calibration/validation.h"
#include "mpdm/common/error.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/generator.h"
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

int RunCalibrate(const ParsedArgs& args) {
  const std::string data_dir = args.Has("--data-dir") ? args.Get("--data-dir") : DefaultDataDir();
  if (!std::filesystem::is_directory(data_dir)) {
    throw InputError("data directory '" + data_dir +
                     "' not found (give --data-dir or set MPDM_DATA_DIR)");
  }
  const bool validate = args.Has("--validate-scenario");
  if (!validate && (args.Has("--validate-minutes") || args.Has("--seed"))) {
    throw UsageError("--validate-minutes and --seed need --validate-scenario");
  }
  ScenarioSpec scenario;
  GeneratorOptions generator;
  if (validate) {
    scenario = MakeScenario(args.Get("--validate-scenario"));  // fail early on a bad name
    generator.minutes = args.GetDouble("--validate-minutes");
    if (!(generator.minutes > 0)) throw UsageError("--validate-minutes must be positive");
    const long seed = args.GetInt("--seed");
    if (seed < 0) throw UsageError("--seed must be >= 0");
    generator.seed = static_cast<std::uint64_t>(seed);
  }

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
  if (validate) {
    command += " --validate-scenario " + scenario.name + " --validate-minutes " +
               args.Get("--validate-minutes") + " --seed " + args.Get("--seed");
  }
  result.report.command_line = command;
  EnsureParent(population_path);
  SavePopulation(result.population, population_path);
  WriteText(doc_path, CalibrationMarkdown(result, v));
  std::fprintf(stderr, "wrote %s and %s\n", population_path.c_str(), doc_path.c_str());

  if (args.Has("--json")) {
    std::cout << ReportJson(result, v).dump(2) << "\n";
  } else {
    PrintReport(result, v);
  }
  return 0;
}

}  // namespace

void RegisterCalibrateCommand(Registry& registry) {
  registry.Add(
      {.path = {"calibrate"},
       .summary = "fit the driver population to the real NGSIM pieces and document it",
       .description =
           "Fits the driver population to the real NGSIM pieces in the data directory: IDM\n"
           "per car-following episode (I-80 per-lane files, US-101 subset tracks), the\n"
           "lane-change duration from logistic fits of the US-101 lane changes, log-normal\n"
           "gap acceptance from 1,012 real lane changes, and measurement noise from the raw\n"
           "US-101 sample. Writes the population as JSON and the fits, errors and counts as\n"
           "markdown. With --validate-scenario, also generates that scenario with the new\n"
           "population and compares its statistics with the real ones (KS distance).\n"
           "\n"
           "The data directory defaults to $MPDM_DATA_DIR, else ../shared/data; output\n"
           "paths are relative to the working directory (run from the repository root).",
       .options = {{.name = "--data-dir",
                    .value_name = "DIR",
                    .help = "the real NGSIM pieces (ngsim/, ngsim_raw/, ...)",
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
