// `mpdm closed-loop`: the planner (or a rule-based ego) driving in calibrated traffic, scored.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/common/error.h"
#include "mpdm/evaluation/closed_loop.h"
#include "plan_options.h"
#include "progress.h"

namespace mpdm::cli {
namespace {

struct Shard {
  int index = 0, count = 1;  // 0-based
};

Shard ParseShard(const std::string& text) {
  int k = 0, n = 0;
  char slash = 0;
  std::istringstream in(text);
  if (!(in >> k >> slash >> n) || slash != '/' || n < 1 || k < 1 || k > n || !in.eof()) {
    throw UsageError("--shard: expected K/N with 1 <= K <= N, got '" + text + "'");
  }
  return {k - 1, n};
}

std::vector<std::string> Scenarios(const std::string& list) {
  if (list == "all") return ScenarioNames();
  std::vector<std::string> out;
  std::stringstream in(list);
  for (std::string s; std::getline(in, s, ',');) {
    if (!s.empty()) out.push_back(s);
  }
  if (out.empty()) throw UsageError("--scenario: no scenario given");
  return out;
}

std::string Ttc(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::isfinite(v) ? "%.2f" : "inf", v);
  return b;
}

void PrintSummary(const ClosedLoopSummary& s) {
  std::printf("%-14s %-22s %4s %6s %5s %8s %7s %7s %9s %9s %7s %7s %6s %9s %9s %5s %6s\n", "ego",
              "scenario", "eps", "hours", "coll", "at-fault", "minTTC", "TTC p5", "brakes/m",
              "others/m", "speed", "LC/min", "jerk", "plan ms", "plan p99", "fallb", "nosafe");
  std::printf(
      "%-14s %-22s %4d %6.2f %5d %8d %7s %7s %9.3f %9.3f %7.2f %7.3f %6.2f %9.2f %9.2f %5d %6d\n",
      s.ego.c_str(), s.scenario.c_str(), s.episodes, s.hours, s.collisions, s.at_fault_collisions,
      Ttc(s.min_ttc).c_str(), Ttc(s.min_ttc_p5).c_str(), s.ego_hard_brakes_per_min,
      s.others_hard_brakes_per_min, s.mean_speed, s.lane_changes_per_min, s.rms_jerk,
      s.planning_ms_mean, s.planning_ms_p99, s.fallbacks, s.no_safe_policy);
}

int RunClosedLoop(const ParsedArgs& args) {
  std::vector<EpisodeMetrics> episodes;
  if (args.Has("--merge")) {
    for (const std::string& file : args.GetAll("--merge")) {
      std::ifstream in(file);
      if (!in) throw FileError(file, 0, "cannot open");
      std::string line;
      for (std::size_t n = 1; std::getline(in, line); ++n) {
        if (line.empty()) continue;
        try {
          episodes.push_back(EpisodeMetricsFromJson(nlohmann::json::parse(line)));
        } catch (const std::exception& e) {
          throw FileError(file, n, e.what());
        }
      }
    }
  } else {
    ClosedLoopOptions o;
    const std::string ego = args.Get("--ego");
    o.ego = ego == "rule" ? "rule" : "mpdm";
    if (o.ego == "mpdm") o.predictor = ResolvePredictor(ego);
    o.label = ego == "rule" ? "rule (IDM+MOBIL)" : "mpdm+" + ego;
    o.planner = PlannerConfigFromArgs(args);
    o.episode_seconds = args.GetDouble("--seconds");
    o.seed = static_cast<std::uint64_t>(args.GetInt("--seed"));
    if (args.Has("--desired-speed")) o.desired_speed = args.GetDouble("--desired-speed");
    const Shard shard = ParseShard(args.Get("--shard"));
    const long n = args.GetInt("--episodes");
    if (n < 1) throw UsageError("--episodes must be at least 1");
    const std::vector<std::string> scenarios = Scenarios(args.Get("--scenario"));
    std::vector<int> mine;
    for (int k = 0; k < n; ++k) {
      if (k % shard.count == shard.index) mine.push_back(k);
    }
    std::ofstream out;
    if (args.Has("--episodes-out")) {
      out.open(args.Get("--episodes-out"));
      if (!out) throw FileError(args.Get("--episodes-out"), 0, "cannot write");
    }
    Progress progress("closed-loop " + o.label, static_cast<double>(mine.size()), "episodes");
    int done = 0, collisions = 0;
    for (const int k : mine) {
      // Episodes cycle through the scenarios; each has its own traffic seed.
      o.scenario = scenarios[static_cast<std::size_t>(k) % scenarios.size()];
      EpisodeMetrics m = RunEpisode(o, k);
      collisions += m.collisions;
      if (out.is_open()) out << ToJson(m).dump() << "\n" << std::flush;
      episodes.push_back(std::move(m));
      progress.Update(++done, "collisions " + std::to_string(collisions));
    }
    progress.Finish();
  }
  if (args.Has("--merge")) {
    // Slices of merged files: the same episodes for every ego (--episodes N: episodes 0..N-1),
    // one scenario at a time (--scenario).
    const long limit = args.Has("--episodes") ? args.GetInt("--episodes") : -1;
    const std::vector<std::string> keep =
        args.Has("--scenario") ? Scenarios(args.Get("--scenario")) : std::vector<std::string>{};
    std::erase_if(episodes, [&](const EpisodeMetrics& e) {
      return (limit >= 0 && e.episode >= limit) ||
             (!keep.empty() && std::find(keep.begin(), keep.end(), e.scenario) == keep.end());
    });
  }
  if (episodes.empty()) throw UsageError("no episodes (this shard or selection is empty)");
  const ClosedLoopSummary summary = Summarize(episodes);
  if (args.Has("--json")) {
    std::cout << ToJson(summary).dump(2) << "\n";
  } else {
    PrintSummary(summary);
  }
  return 0;
}

}  // namespace

void RegisterClosedLoopCommand(Registry& registry) {
  std::vector<OptionSpec> options = {
      {.name = "--scenario",
       .value_name = "NAME[,NAME]",
       .help = "traffic scenario(s), episodes cycle through them; 'all' for every one",
       .default_value = "us101-dense"},
      {.name = "--episodes", .value_name = "N", .help = "episodes in total", .default_value = "10"},
      {.name = "--seed",
       .value_name = "S",
       .help = "episode k uses traffic seed S*1000+k",
       .default_value = "1"},
      {.name = "--ego",
       .value_name = "vbin|vlstm|cv|rule|FILE",
       .help = "MPDM with that predictor, or the rule-based IDM+MOBIL ego",
       .default_value = "vbin"},
      {.name = "--seconds",
       .value_name = "S",
       .help = "ego driving per episode",
       .default_value = "60"},
      {.name = "--desired-speed",
       .value_name = "M/S",
       .help = "the ego's cruise speed (default: the scenario's free-flow speed)"},
      {.name = "--shard",
       .value_name = "K/N",
       .help = "run only episodes k with k % N == K-1",
       .default_value = "1/1"},
      {.name = "--episodes-out",
       .value_name = "FILE.jsonl",
       .help = "write each episode's metrics as one JSON line (for --merge)"},
      {.name = "--merge",
       .value_name = "FILE.jsonl",
       .help = "summarise episode files of shards instead of running",
       .repeatable = true},
      {.name = "--json", .help = "machine-readable summary"}};
  AddPlannerOptions(options);
  registry.Add(
      {.path = {"closed-loop"},
       .summary = "drive the ego with the planner in calibrated traffic and score it",
       .description =
           "Each episode: calibrated traffic of the scenario is warmed up for 120 s on the\n"
           "scenario's road extended by 2.2 km of plain lanes downstream, then the car\n"
           "nearest s = 150 m becomes the ego and is driven for --seconds by MPDM\n"
           "(re-planning at 10 Hz, 80 ms deadline) or by the rule-based IDM+MOBIL driver.\n"
           "Reported: collisions (total, at fault), minimum TTC, hard brakes of the ego\n"
           "and of its followers, mean speed, lane changes, RMS jerk, planning time.",
       .options = options,
       .run = RunClosedLoop});
}

}  // namespace mpdm::cli
