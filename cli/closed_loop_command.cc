// `mpdm closed-loop`: the planner (or a rule-based ego) driving in calibrated traffic, scored.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/closed_loop/closed_loop.h"
#include "mpdm/closed_loop/recorded_closed_loop.h"
#include "mpdm/common/error.h"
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

// The scenarios of a summary as a table cell: "highd-01/1 +9" when they do not fit.
std::string ScenarioCell(const std::string& joined) {
  if (joined.size() <= 22) return joined;
  const std::size_t comma = joined.find(',');
  const long more = std::count(joined.begin(), joined.end(), ',');
  return joined.substr(0, comma) + " +" + std::to_string(more);
}

void PrintSummary(const ClosedLoopSummary& s) {
  std::printf("%-14s %-22s %4s %6s %5s %8s %7s %7s %9s %9s %7s %7s %6s %9s %9s %5s %6s\n", "ego",
              "scenario", "eps", "hours", "coll", "at-fault", "minTTC", "TTC p5", "brakes/m",
              "others/m", "speed", "LC/min", "jerk", "plan ms", "plan p99", "fallb", "nosafe");
  std::printf(
      "%-14s %-22s %4d %6.2f %5d %8d %7s %7s %9.3f %9.3f %7.2f %7.3f %6.2f %9.2f %9.2f %5d %6d\n",
      s.ego.c_str(), ScenarioCell(s.scenario).c_str(), s.episodes, s.hours, s.collisions,
      s.at_fault_collisions, Ttc(s.min_ttc).c_str(), Ttc(s.min_ttc_p5).c_str(),
      s.ego_hard_brakes_per_min, s.others_hard_brakes_per_min, s.mean_speed, s.lane_changes_per_min,
      s.rms_jerk, s.planning_ms_mean, s.planning_ms_p99, s.fallbacks, s.no_safe_policy);
  char progress[32] = "-";
  if (std::isfinite(s.progress_ratio))
    std::snprintf(progress, sizeof progress, "%.3f", s.progress_ratio);
  std::printf(
      "score %.3f   progress ratio %s   time with TTC < 0.95 s %.2f %%   comfortable "
      "episodes %.1f %%\n",
      s.score, progress, 100.0 * s.ttc_below_share, 100.0 * s.comfortable_share);
}

// The summary as a Markdown table (header, rule, one row) for docs/planning.md's tables.
void PrintMarkdown(const ClosedLoopSummary& s) {
  std::printf(
      "| ego | eps | h | coll. | at fault | min TTC p5 s | ego brakes /min | others' brakes /min "
      "| speed m/s | progress | TTC < 0.95 s | comfortable | RMS jerk | score | plan ms p99 |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  char progress[32] = "";
  if (std::isfinite(s.progress_ratio)) {
    std::snprintf(progress, sizeof progress, "%.3f", s.progress_ratio);
  }
  char plan[32] = "";
  if (s.cycles > 0) std::snprintf(plan, sizeof plan, "%.1f", s.planning_ms_p99);
  std::printf(
      "| %s | %d | %.2f | %d | %d | %s | %.3f | %.3f | %.2f | %s | %.2f %% | %.1f %% | %.2f | "
      "%.3f | %s |\n",
      s.ego.c_str(), s.episodes, s.hours, s.collisions, s.at_fault_collisions,
      Ttc(s.min_ttc_p5).c_str(), s.ego_hard_brakes_per_min, s.others_hard_brakes_per_min,
      s.mean_speed, progress, 100.0 * s.ttc_below_share, 100.0 * s.comfortable_share, s.rms_jerk,
      s.score, plan);
}

// Every k-th of `all`, k = size / n (n = 0: all), so that a sample spreads over the recording.
std::vector<RecordedEpisode> Spread(std::vector<RecordedEpisode> all, long n) {
  if (n <= 0 || static_cast<std::size_t>(n) >= all.size()) return all;
  std::vector<RecordedEpisode> out;
  for (long k = 0; k < n; ++k) {
    out.push_back(all[static_cast<std::size_t>(k) * all.size() / static_cast<std::size_t>(n)]);
  }
  return out;
}

// How reports name the --ego choice.
std::string EgoLabel(const std::string& ego) {
  return ego == "rule" ? "rule (IDM+MOBIL)" : ego == "human" ? "human (log)" : "mpdm+" + ego;
}

RecordedClosedLoopOptions RecordedOptions(const ParsedArgs& args) {
  RecordedClosedLoopOptions o;
  const std::string ego = args.Get("--ego");
  o.ego = ego == "rule" || ego == "human" ? ego : "mpdm";
  if (o.ego == "mpdm") o.predictor = ego == "oracle" ? "oracle" : ResolvePredictor(ego);
  o.label = EgoLabel(ego);
  o.planner = PlannerConfigFromArgs(args);
  if (args.Has("--desired-speed")) o.desired_speed = args.GetDouble("--desired-speed");
  const auto agents = ParseAgentMode(args.Get("--agents"));
  if (!agents)
    throw UsageError("--agents: expected log or reactive, got '" + args.Get("--agents") + "'");
  o.agents = *agents;
  try {
    Validate(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return o;
}

// `mpdm closed-loop --recording FILE...`: episodes on recorded traffic.
std::vector<EpisodeMetrics> RunRecorded(const ParsedArgs& args, const Shard& shard,
                                        std::ofstream& out) {
  const RecordedClosedLoopOptions o = RecordedOptions(args);
  const auto set = ParseEpisodeSet(args.Get("--episode-set"));
  if (!set) {
    throw UsageError("--episode-set: expected all or cut-in, got '" + args.Get("--episode-set") +
                     "'");
  }
  const long per_recording = args.GetInt("--per-recording");
  if (per_recording < 0) throw UsageError("--per-recording must be 0 (all) or more");
  std::vector<Recording> recordings;
  std::vector<std::vector<LaneCrossing>> crossings;
  std::vector<RecordedEpisode> episodes;
  for (const std::string& file : args.GetAll("--recording")) {
    for (Recording& rec : LoadRecordings(file)) {
      crossings.push_back(FindLaneCrossings(rec));
      recordings.push_back(std::move(rec));
    }
  }
  // --per-recording spreads over each recording (they come in recording order).
  std::vector<RecordedEpisode> found = FindRecordedEpisodes(recordings, crossings, {.set = *set});
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    std::vector<RecordedEpisode> of_r;
    std::copy_if(found.begin(), found.end(), std::back_inserter(of_r),
                 [&](const RecordedEpisode& e) { return e.recording == r; });
    for (const RecordedEpisode& e : Spread(std::move(of_r), per_recording)) episodes.push_back(e);
  }
  std::vector<std::size_t> mine;
  for (std::size_t k = 0; k < episodes.size(); ++k) {
    if (static_cast<int>(k % static_cast<std::size_t>(shard.count)) == shard.index)
      mine.push_back(k);
  }
  std::fprintf(stderr,
               "closed-loop: %zu %s episodes on %zu recordings, %s agents; this shard runs %zu\n",
               episodes.size(), ToString(*set), recordings.size(), ToString(o.agents), mine.size());
  std::vector<EpisodeMetrics> results;
  Progress progress("closed-loop " + o.label, static_cast<double>(mine.size()), "episodes");
  int done = 0, collisions = 0;
  for (const std::size_t k : mine) {
    EpisodeMetrics m =
        RunRecordedEpisode(recordings, crossings, episodes[k], o, static_cast<int>(k));
    collisions += m.at_fault_collisions;
    if (out.is_open()) out << ToJson(m).dump() << "\n" << std::flush;
    results.push_back(std::move(m));
    progress.Update(++done, "at-fault collisions " + std::to_string(collisions));
  }
  progress.Finish();
  return results;
}

// --episodes-out, open (not open without the option): one JSON line per episode, for --merge.
std::ofstream EpisodesOut(const ParsedArgs& args) {
  std::ofstream out;
  if (args.Has("--episodes-out")) {
    out.open(args.Get("--episodes-out"));
    if (!out) throw FileError(args.Get("--episodes-out"), 0, "cannot write");
  }
  return out;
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
  } else if (args.Has("--recording")) {
    std::ofstream out = EpisodesOut(args);
    episodes = RunRecorded(args, ParseShard(args.Get("--shard")), out);
  } else {
    ClosedLoopOptions o;
    const std::string ego = args.Get("--ego");
    o.ego = ego == "rule" ? "rule" : "mpdm";
    if (o.ego == "mpdm") o.predictor = ResolvePredictor(ego);
    o.label = EgoLabel(ego);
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
    std::ofstream out = EpisodesOut(args);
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
    // A recorded road's name selects both its driving directions ("highd-01": highd-01/1, /2).
    const auto kept = [&](const std::string& scenario) {
      return keep.empty() || std::any_of(keep.begin(), keep.end(), [&](const std::string& k) {
               return scenario == k || scenario.starts_with(k + "/");
             });
    };
    std::erase_if(episodes, [&](const EpisodeMetrics& e) {
      return (limit >= 0 && e.episode >= limit) || !kept(e.scenario);
    });
  }
  if (episodes.empty()) throw UsageError("no episodes (this shard or selection is empty)");
  const ClosedLoopSummary summary = Summarize(episodes);
  if (args.Has("--json")) {
    std::cout << ToJson(summary).dump(2) << "\n";
  } else if (args.Has("--markdown")) {
    PrintMarkdown(summary);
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
       .value_name = "vbin|vlstm|slstm|clstm|simp|cv|oracle|rule|human|FILE",
       .help = "MPDM with that predictor (oracle, human: recorded only), the rule ego, the log",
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
      {.name = "--json", .help = "machine-readable summary"},
      {.name = "--markdown", .help = "the summary as a Markdown table"},
      {.name = "--recording",
       .value_name = "FILE",
       .help = "drive on recorded traffic (highD tracks file or NGSIM file) instead of generated",
       .repeatable = true},
      {.name = "--agents",
       .value_name = "log|reactive",
       .help = "recorded: the other vehicles replay the log or react (IDM) to the ego",
       .default_value = "reactive"},
      {.name = "--episode-set",
       .value_name = "all|cut-in",
       .help = "recorded: every vehicle with 8 s of track, or those a neighbour cuts in front of",
       .default_value = "all"},
      {.name = "--per-recording",
       .value_name = "N",
       .help = "recorded: at most N episodes per recorded road, spread evenly (0: all)",
       .default_value = "0"}};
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
           "and of its followers, mean speed, lane changes, RMS jerk, planning time, and a\n"
           "nuPlan-style score (docs/planning.md).\n"
           "\n"
           "With --recording FILE (repeatable; highD or NGSIM): one episode per recorded\n"
           "vehicle (--episode-set), in file, road and track order. The ego takes the vehicle\n"
           "over after its first 2 s and drives until its recorded track ends, on the road\n"
           "extended by 1 km past the section; the others replay the log or react to the ego\n"
           "(--agents). --ego oracle gives MPDM each neighbour's recorded next maneuver;\n"
           "--ego human scores the log itself. Progress is measured against the human.\n"
           "--episodes, --seed and --seconds apply to generated traffic only.",
       .options = options,
       .run = RunClosedLoop});
}

}  // namespace mpdm::cli
