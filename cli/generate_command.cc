// `mpdm generate`: simulate a highway scenario with human drivers and write NGSIM trajectories.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/common/highd.h"
#include "mpdm/common/ngsim.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/highd_recording.h"
#include "mpdm/traffic/scenario.h"
#include "progress.h"

namespace mpdm::cli {
namespace {

std::string ScenarioList() {
  std::string out;
  for (const std::string& name : ScenarioNames()) {
    out += "  " + name + std::string(name.size() < 18 ? 18 - name.size() : 1, ' ') +
           MakeScenario(name).description + "\n";
  }
  return out;
}

// The calibrated population when it has been produced, else the literature defaults; the
// choice is announced so that an uncalibrated run is never mistaken for a calibrated one.
DriverPopulation ChoosePopulation(const ParsedArgs& args, const ScenarioSpec& scenario) {
  if (args.Has("--population")) return LoadPopulation(args.Get("--population"));
  const std::string calibrated = std::string(MPDM_POPULATION_DIR) + "/" + scenario.population;
  if (std::filesystem::exists(calibrated)) {
    std::fprintf(stderr, "population: %s\n", calibrated.c_str());
    return LoadPopulation(calibrated);
  }
  std::fprintf(stderr,
               "note: no calibrated population at %s; using the literature defaults "
               "(run 'mpdm calibrate' to produce one)\n",
               calibrated.c_str());
  return DefaultPopulation();
}

nlohmann::json CountersJson(const TrafficCounters& c) {
  return {{"arrived", c.arrived},
          {"spawned", c.spawned},
          {"spawned_onramp", c.spawned_onramp},
          {"delayed", c.delayed},
          {"delay_s", c.delay_s},
          {"exited", c.exited},
          {"exited_offramp", c.exited_offramp},
          {"missed_exits", c.missed_exits},
          {"forced_exits", c.forced_exits},
          {"removed_off_road", c.removed_off_road},
          {"lane_changes",
           {{"started", c.lane_changes_started},
            {"completed", c.lane_changes_completed},
            {"aborted", c.lane_changes_aborted},
            {"mandatory_started", c.mandatory_started},
            {"discretionary_started", c.discretionary_started},
            {"mandatory_completed", c.mandatory_completed},
            {"discretionary_completed", c.discretionary_completed},
            {"main_lanes_completed", c.main_lane_changes_completed}}},
          {"collisions", c.collisions},
          {"vehicle_steps", c.vehicle_steps}};
}

nlohmann::json SummaryJson(const GeneratedTraffic& g, const std::string& out_path,
                           const std::string& provenance, double write_s) {
  const TrafficCounters& r = g.recorded;
  return {{"scenario", g.scenario},
          {"output", out_path},
          {"population", provenance},
          {"rows", g.table.rows.size()},
          {"vehicles", g.recorded_vehicles},
          {"never_entered", g.never_entered},
          {"simulated_s", g.simulated_s},
          {"recorded_s", g.recorded_s},
          {"wall_s", g.wall_s},
          {"write_s", write_s},
          {"speed_up", g.wall_s > 0 ? g.simulated_s / g.wall_s : 0.0},
          {"mean_speed_mps", g.mean_speed_mps},
          {"vehicle_km", g.vehicle_km},
          {"lane_changes_per_vehicle_km",
           g.vehicle_km > 0 ? r.lane_changes_completed / g.vehicle_km : 0.0},
          {"collisions", g.warmup.collisions + r.collisions},
          {"recorded", CountersJson(r)},
          {"warmup", CountersJson(g.warmup)}};
}

void PrintSummary(const GeneratedTraffic& g, const std::string& out_path, double write_s) {
  const TrafficCounters& r = g.recorded;
  std::printf("%s: %zu rows, %ld vehicles, %.0f s recorded -> %s\n", g.scenario.c_str(),
              g.table.rows.size(), g.recorded_vehicles, g.recorded_s, out_path.c_str());
  std::printf(
      "  demand        %ld arrived, %ld entered (%ld from the on-ramp), %ld delayed "
      "(mean %.1f s), %ld never entered\n",
      r.arrived, r.spawned, r.spawned_onramp, r.delayed,
      r.delayed > 0 ? r.delay_s / static_cast<double>(r.delayed) : 0.0, g.never_entered);
  std::printf(
      "  departures    %ld (%ld via the off-ramp), missed exits %ld, forced exits %ld, "
      "off road %ld\n",
      r.exited, r.exited_offramp, r.missed_exits, r.forced_exits, r.removed_off_road);
  std::printf(
      "  lane changes  %ld completed (%ld mandatory, %ld discretionary; %ld between main "
      "lanes), %ld started, %ld aborted\n",
      r.lane_changes_completed, r.mandatory_completed, r.discretionary_completed,
      r.main_lane_changes_completed, r.lane_changes_started, r.lane_changes_aborted);
  std::printf("                %.2f per vehicle-km over %.1f vehicle-km\n",
              g.vehicle_km > 0 ? r.lane_changes_completed / g.vehicle_km : 0.0, g.vehicle_km);
  std::printf("  mean speed    %.1f m/s (%.1f mph)\n", g.mean_speed_mps,
              g.mean_speed_mps / 0.44704);
  std::printf("  collisions    %ld (warm-up %ld)\n", r.collisions, g.warmup.collisions);
  std::printf("  time          %.0f s simulated in %.2f s (%.0fx real time), written in %.2f s\n",
              g.simulated_s, g.wall_s, g.wall_s > 0 ? g.simulated_s / g.wall_s : 0.0, write_s);
}

int RunGenerate(const ParsedArgs& args) {
  if (args.Has("--list")) {
    std::cout << ScenarioList();
    return 0;
  }
  if (!args.Has("--scenario")) throw UsageError("--scenario NAME is required (see --list)");
  if (!args.Has("--out")) throw UsageError("--out FILE.csv or --out NN_tracks.csv is required");
  const ScenarioSpec scenario = MakeScenario(args.Get("--scenario"));
  GeneratorOptions options;
  options.minutes = args.GetDouble("--minutes");
  if (!(options.minutes > 0)) throw UsageError("--minutes must be positive");
  const long seed = args.GetInt("--seed");
  if (seed < 0) throw UsageError("--seed must be >= 0");
  options.seed = static_cast<std::uint64_t>(seed);
  options.warmup_s = args.GetDouble("--warmup");
  if (!(options.warmup_s >= 0)) throw UsageError("--warmup must be >= 0");
  options.population = ChoosePopulation(args, scenario);
  const std::string out_path = args.Get("--out");
  // A highD recording is asked for by its name, and needs a road the release's format can hold.
  const bool as_highd = out_path.ends_with("_tracks.csv");
  if (as_highd && !RecordableAsHighD(scenario)) {
    throw UsageError("--out " + out_path + ": scenario '" + scenario.name +
                     "' has ramps or curves, which a highD recording cannot hold; write it as "
                     "FILE.csv (NGSIM)");
  }

  GeneratedTraffic traffic;
  {
    Progress progress("generate " + scenario.name, options.warmup_s + options.minutes * 60.0,
                      "sim s");
    options.progress = [&progress](double done, double) { progress.Update(done); };
    traffic = GenerateTraffic(scenario, options);
    progress.Finish();
  }
  const auto write_start = std::chrono::steady_clock::now();
  if (as_highd) {
    WriteHighD(RecordAsHighD(traffic, scenario, options.population, options.seed), out_path);
  } else {
    WriteNgsimCsvFile(traffic.table, out_path);
  }
  const double write_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
  if (args.Has("--json")) {
    std::cout << SummaryJson(traffic, out_path, options.population.provenance, write_s).dump(2)
              << "\n";
  } else {
    PrintSummary(traffic, out_path, write_s);
  }
  return 0;
}

}  // namespace

void RegisterGenerateCommand(Registry& registry) {
  registry.Add(
      {.path = {"generate"},
       .summary = "simulate highway traffic and write it as NGSIM or highD trajectories",
       .description =
           "Simulates SCENARIO with human drivers drawn from the driver population (IDM,\n"
           "MOBIL, gap acceptance, lane-change paths, in-lane wander) and writes the\n"
           "recorded period as an NGSIM portal CSV with all 25 columns (feet, 10 Hz,\n"
           "Local_Y at the front centre, measurement noise on Local_X/Local_Y). The\n"
           "warm-up is simulated but not written. The same seed gives the same file.\n"
           "\n"
           "--out NN_tracks.csv writes a highD recording instead (NN_recordingMeta.csv\n"
           "and NN_tracksMeta.csv beside it; straight roads without ramps, the highd-*\n"
           "scenarios): 5 Hz, 0.01 resolution, velocities with the population's tracking\n"
           "error, as the shared highD copy was recorded (traffic/highd_recording.h).\n"
           "Models trained on highd-* traffic should be trained on these files.\n"
           "\n"
           "The population defaults to the calibrated one of the scenario's site when it\n"
           "exists (traffic/data/population.json, fitted to NGSIM, for us101-* and i80-*;\n"
           "traffic/data/population_highd.json, fitted to highD, for highd-*), else to\n"
           "literature defaults (with a note on stderr). A population fitted to highD\n"
           "carries highD's terms: non-commercial research use only.\n"
           "\n"
           "Scenarios:\n" +
           ScenarioList(),
       .options =
           {{.name = "--scenario", .value_name = "NAME", .help = "scenario to simulate"},
            {.name = "--minutes",
             .value_name = "M",
             .help = "recorded minutes",
             .default_value = "15"},
            {.name = "--seed", .value_name = "S", .help = "random seed", .default_value = "1"},
            {.name = "--out",
             .value_name = "FILE",
             .help = "output: FILE.csv (NGSIM) or NN_tracks.csv (highD)"},
            {.name = "--population",
             .value_name = "FILE.json",
             .help = "driver population (default: the calibrated one)"},
            {.name = "--warmup",
             .value_name = "S",
             .help = "seconds simulated before recording",
             .default_value = "120"},
            {.name = "--json", .help = "machine-readable summary on stdout"},
            {.name = "--list", .help = "list the scenarios and exit"}},
       .run = RunGenerate});
}

}  // namespace mpdm::cli
