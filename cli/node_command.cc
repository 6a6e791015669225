// `mpdm node ...`: the planner as a DDS service, and the sources that feed it (docs/dds.md).
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>
#include <iostream>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "command.h"
#include "mpdm/common/error.h"
#include "mpdm/common/recording.h"
#include "mpdm/dds/planner_node.h"
#include "mpdm/dds/road_node.h"
#include "mpdm/dds/security.h"
#include "mpdm/dds/sources.h"
#include "mpdm/dds/topics.h"
#include "mpdm/planner/planner.h"
#include "plan_options.h"

namespace mpdm::cli {
namespace {

// SIGINT / SIGTERM stop the node: the signals are blocked in every thread (so it must be
// created before the node: Cyclone's threads inherit the mask) and a watcher thread waits for
// them and calls the stop function, which is then free to do what a signal handler may not
// (trigger a guard condition). A signal before Stop() is set is remembered.
class SignalWatcher {
 public:
  SignalWatcher() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set_, &old_);
    thread_ = std::thread([this] {
      const timespec poll{0, 100'000'000};
      while (!done_.load()) {
        if (sigtimedwait(&set_, nullptr, &poll) > 0) {
          const std::lock_guard lock(mutex_);
          signalled_ = true;
          if (stop_) stop_();
          return;
        }
      }
    });
  }
  ~SignalWatcher() {
    done_.store(true);
    thread_.join();
    pthread_sigmask(SIG_SETMASK, &old_, nullptr);
  }
  SignalWatcher(const SignalWatcher&) = delete;
  SignalWatcher& operator=(const SignalWatcher&) = delete;

  // `stop` must stay callable until replaced (OnSignal(nullptr) before what it stops goes away).
  void OnSignal(std::function<void()> stop) {
    const std::lock_guard lock(mutex_);
    stop_ = std::move(stop);
    if (signalled_ && stop_) stop_();
  }

 private:
  sigset_t set_, old_;
  std::atomic<bool> done_{false};
  std::mutex mutex_;
  bool signalled_ = false;
  std::function<void()> stop_;
  std::thread thread_;
};

std::string DataDir() {
  const char* env = std::getenv("MPDM_DATA_DIR");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string("../shared/data");
}

// The first US-101 file of the shared NGSIM pieces, "" when there is none.
std::string DefaultRecording() {
  const std::filesystem::path dir = std::filesystem::path(DataDir()) / "ngsim";
  std::error_code ec;
  std::string best;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file() && name.starts_with("us101") &&
        (best.empty() || entry.path().string() < best)) {
      best = entry.path().string();
    }
  }
  return best;
}

std::string RecordingArg(const ParsedArgs& args, const std::string& option) {
  if (args.Has(option)) return args.Get(option);
  std::string file = DefaultRecording();
  if (file.empty()) {
    throw UsageError(option + " not given and no US-101 file in " + DataDir() +
                     "/ngsim (set MPDM_DATA_DIR)");
  }
  return file;
}

dds::NodeOptions NodeOptionsFromArgs(const ParsedArgs& args) {
  dds::NodeOptions o;
  o.domain = static_cast<int>(args.GetInt("--domain"));
  if (o.domain < 0 || o.domain > 230) {
    throw UsageError("--domain: must be in 0..230, got " + std::to_string(o.domain));
  }
  o.state_deadline_s = args.GetDouble("--state-deadline");
  if (!(o.state_deadline_s > 0)) throw UsageError("--state-deadline: must be positive");
  o.log_interval_s = args.GetDouble("--log-interval");
  o.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  const std::string uri = dds::UseLoopbackConfigUnlessSet();
  std::fprintf(stderr, "dds: domain %d, CYCLONEDDS_URI=%s\n", o.domain, uri.c_str());
  if (args.Has("--security")) {
    o.security_dir = args.Get("--security");
    dds::SecurityFilesIn(o.security_dir);  // the missing files named before any DDS work
    std::fprintf(stderr, "dds: DDS Security with the identity in %s\n", o.security_dir.c_str());
  }
  return o;
}

void AddNodeOptions(std::vector<OptionSpec>& options) {
  options.push_back({.name = "--domain",
                     .value_name = "N",
                     .help = "DDS domain id (0..230)",
                     .default_value = "0"});
  options.push_back({.name = "--state-deadline",
                     .value_name = "S",
                     .help = "deadline QoS of the state topics (s)",
                     .default_value = "0.3"});
  options.push_back({.name = "--log-interval",
                     .value_name = "S",
                     .help = "seconds between status lines on stderr (0: none)",
                     .default_value = "1"});
  options.push_back({.name = "--security",
                     .value_name = "DIR",
                     .help = "DDS Security with this node's identity directory (identity_ca.pem, "
                             "cert.pem, key.pem, permissions_ca.pem, governance.p7s, "
                             "permissions.p7s; scripts/dds_security.sh)",
                     .default_value = "plain DDS"});
}

int RunPlanner(const ParsedArgs& args) {
  SignalWatcher watcher;  // first: the planner's worker threads must inherit the mask too
  // MpdmPlanner validates the configuration (std::invalid_argument naming the field).
  const PlannerConfig config =
      args.Has("--config") ? LoadPlannerConfig(args.Get("--config")) : PlannerConfig{};
  dds::PlannerNodeOptions options;
  options.node = NodeOptionsFromArgs(args);
  options.rate_hz = args.GetDouble("--rate");
  if (!(options.rate_hz > 0)) throw UsageError("--rate: must be positive");
  options.loop.planning_deadline_s = 1e-3 * args.GetDouble("--deadline-ms");
  if (!(options.loop.planning_deadline_s > 0)) throw UsageError("--deadline-ms: must be positive");
  options.loop.desired_speed = args.GetDouble("--desired-speed");
  const std::string road_spec =
      args.Has("--road") ? args.Get("--road") : RecordingArg(args, "--road");
  std::optional<Road> road;
  if (road_spec != "dds") road = dds::LoadRoad(road_spec);
  auto planner = std::make_unique<MpdmPlanner>(
      config, LoadBehaviorPredictor(ResolvePredictor(args.Get("--model"))));
  std::fprintf(stderr, "planner: model %s, road %s (%s), %.0f Hz, deadline %.0f ms\n",
               planner->predictor().name().c_str(), road_spec.c_str(),
               road ? (std::to_string(road->lanes().size()) + " lanes").c_str()
                    : "from the source, on mpdm/road",
               options.rate_hz, 1e3 * options.loop.planning_deadline_s);
  dds::PlannerNode node(std::move(planner), std::move(road), options);
  watcher.OnSignal([&] { node.Stop(); });
  node.Run();
  watcher.OnSignal(nullptr);
  const dds::PlannerNodeStats s = node.stats();
  if (args.Has("--json")) {
    std::cout << nlohmann::json{{"cycles", s.cycles},
                                {"fallbacks", s.fallbacks},
                                {"planning_errors", s.planning_errors},
                                {"ego_samples", s.ego_samples},
                                {"vehicle_samples", s.vehicle_samples},
                                {"vehicles", s.vehicles},
                                {"qos_mismatches", s.qos_mismatches},
                                {"roads", s.roads},
                                {"road_errors", s.road_errors},
                                {"dropped", s.drops.total()},
                                {"dropped_by_reason", s.drops.Summary()},
                                {"max_cycle_s", s.max_cycle_s}}
                     .dump(2)
              << "\n";
  }
  std::fprintf(stderr, "planner: stopped after %ld cycles (%ld fallbacks), dropped %s\n", s.cycles,
               s.fallbacks, s.drops.Summary().c_str());
  return 0;
}

int RunReplay(const ParsedArgs& args) {
  SignalWatcher watcher;
  dds::ReplayNodeOptions options;
  options.node = NodeOptionsFromArgs(args);
  options.ego_id = args.GetInt("--ego");
  options.rate = args.GetDouble("--rate");
  if (!(options.rate > 0)) throw UsageError("--rate: must be positive");
  if (args.Has("--from")) options.from_s = args.GetDouble("--from");
  if (args.Has("--to")) options.to_s = args.GetDouble("--to");
  options.loop = args.Has("--loop");
  const std::string file = RecordingArg(args, "--recording");
  std::vector<Recording> recordings = LoadRecordings(file);
  if (recordings.empty()) throw InputError(file + ": no recording");
  const std::size_t which = FindRecordingOfVehicle(recordings, options.ego_id).value_or(0);
  dds::ReplayNode node(std::move(recordings[which]), options);
  watcher.OnSignal([&] { node.Stop(); });
  node.Run();
  watcher.OnSignal(nullptr);
  const dds::ReplayNodeStats s = node.stats();
  std::fprintf(stderr, "replay: %ld frames, %ld vehicle and %ld ego states written\n", s.frames,
               s.vehicle_samples, s.ego_samples);
  return 0;
}

int RunRoad(const ParsedArgs& args) {
  SignalWatcher watcher;
  const std::string spec = args.Has("--road") ? args.Get("--road") : RecordingArg(args, "--road");
  const long version = args.GetInt("--version");
  if (version < 1 || version > 0xffffffffL) throw UsageError("--version: must be in 1..2^32-1");
  const Road road = dds::LoadRoad(spec);
  dds::RoadNode node(road, static_cast<std::uint32_t>(version), NodeOptionsFromArgs(args));
  std::fprintf(stderr, "road: %s (%zu lanes, %.0f m) as version %ld on mpdm/road\n", spec.c_str(),
               road.lanes().size(), road.reference().length(), version);
  watcher.OnSignal([&] { node.Stop(); });
  node.Run();
  watcher.OnSignal(nullptr);
  return 0;
}

int RunSim(const ParsedArgs& args) {
  SignalWatcher watcher;
  dds::SimNodeOptions options;
  options.node = NodeOptionsFromArgs(args);
  options.scenario = args.Get("--scenario");
  options.seconds = args.GetDouble("--seconds");
  options.seed = static_cast<std::uint64_t>(args.GetInt("--seed"));
  options.rate = args.GetDouble("--rate");
  if (args.Has("--config")) options.planner = LoadPlannerConfig(args.Get("--config"));
  if (!(options.seconds > 0) || !(options.rate > 0)) {
    throw UsageError("--seconds and --rate: must be positive");
  }
  dds::SimNode node(options);
  watcher.OnSignal([&] { node.Stop(); });
  const dds::SimMetrics m = node.Run();
  watcher.OnSignal(nullptr);
  const nlohmann::json j{{"simulated_s", m.simulated_s},
                         {"collisions", m.collisions},
                         {"min_ttc_s", std::isfinite(m.min_ttc_s) ? nlohmann::json(m.min_ttc_s)
                                                                  : nlohmann::json(nullptr)},
                         {"mean_speed_mps", m.mean_speed},
                         {"distance_m", m.distance_m},
                         {"lane_changes", m.lane_changes},
                         {"decisions", m.decisions},
                         {"fallback_decisions", m.fallback_decisions},
                         {"steps_without_decision", m.steps_without_decision},
                         {"road_end", m.road_end}};
  if (args.Has("--json")) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::printf("simulated      %.1f s%s\n", m.simulated_s, m.road_end ? " (road end)" : "");
    std::printf("collisions     %ld\n", m.collisions);
    std::printf("min TTC        %.2f s\n", m.min_ttc_s);
    std::printf("mean speed     %.2f m/s over %.0f m\n", m.mean_speed, m.distance_m);
    std::printf("lane changes   %ld\n", m.lane_changes);
    std::printf("decisions      %ld received (%ld fallback), %ld steps without one\n", m.decisions,
                m.fallback_decisions, m.steps_without_decision);
  }
  return 0;
}

}  // namespace

void RegisterNodeCommands(Registry& registry) {
  std::vector<OptionSpec> planner_options = {
      {.name = "--model",
       .value_name = "NAME|FILE",
       .help = "behaviour predictor: a bundled model name (vbin, vlstm, ...), a .safetensors file "
               "or cv",
       .default_value = "vbin"},
      {.name = "--config", .value_name = "FILE.json", .help = "planner configuration"},
      {.name = "--road",
       .value_name = "SPEC",
       .help = "the sources' road: dds (the one the source publishes on mpdm/road, followed "
               "when it changes), an NGSIM file (its estimated road), a highD tracks file "
               "(direction 1), sim:SCENARIO (the simulator's) or scenario:NAME",
       .default_value = "the first US-101 file in $MPDM_DATA_DIR/ngsim"},
      {.name = "--rate", .value_name = "HZ", .help = "planning rate", .default_value = "10"},
      {.name = "--deadline-ms",
       .value_name = "MS",
       .help = "deadline of one planning cycle",
       .default_value = "60"},
      {.name = "--desired-speed",
       .value_name = "M/S",
       .help = "the ego's cruise speed",
       .default_value = "29"},
      {.name = "--json", .help = "counters as JSON on stdout at the end"}};
  AddNodeOptions(planner_options);
  registry.Add(
      {.path = {"node", "planner"},
       .summary = "the MPDM planner as a DDS service (states in, decisions out)",
       .description =
           "Subscribes to mpdm/ego_state and mpdm/tracked_vehicles, keeps 2 s of history per\n"
           "vehicle, plans on every ego state (at most twice --rate; on the --rate clock when\n"
           "none comes) and publishes mpdm/behavior_prediction and mpdm/planner_decision. Stale\n"
           "inputs (no sample for 0.3 s, a missed deadline) give a flagged fallback decision\n"
           "naming the reason; bad samples are dropped and counted by reason in the status\n"
           "line. Runs on dds/config/loopback.xml unless CYCLONEDDS_URI is set. Stops on\n"
           "SIGINT / SIGTERM. See docs/dds.md.",
       .options = planner_options,
       .run = RunPlanner});

  std::vector<OptionSpec> replay_options = {
      {.name = "--recording",
       .value_name = "FILE",
       .help = "NGSIM file or highD NN_tracks.csv[.gz]",
       .default_value = "the first US-101 file in $MPDM_DATA_DIR/ngsim"},
      {.name = "--ego", .value_name = "ID", .help = "the vehicle published as the ego"},
      {.name = "--rate",
       .value_name = "X",
       .help = "playback speed (2: twice real time)",
       .default_value = "1"},
      {.name = "--from", .value_name = "S", .help = "start, s from the recording's first frame"},
      {.name = "--to", .value_name = "S", .help = "end, s from the recording's first frame"},
      {.name = "--loop", .help = "start over at the end (stamps keep increasing)"}};
  AddNodeOptions(replay_options);
  registry.Add(
      {.path = {"node", "replay"},
       .summary = "play an NGSIM or highD recording as DDS vehicle states, one vehicle as the ego",
       .description =
           "Writes every vehicle of each 10 Hz frame on mpdm/tracked_vehicles, then --ego's\n"
           "state on mpdm/ego_state; vehicles that leave are disposed. The window defaults to\n"
           "the ego's frames. Stops at the end (unless --loop) or on SIGINT / SIGTERM.",
       .options = replay_options,
       .run = RunReplay});

  std::vector<OptionSpec> road_options = {
      {.name = "--road",
       .value_name = "SPEC",
       .help = "the road: an NGSIM file (its estimated road), a highD tracks file (direction 1), "
               "sim:SCENARIO or scenario:NAME",
       .default_value = "the first US-101 file in $MPDM_DATA_DIR/ngsim"},
      {.name = "--version",
       .value_name = "N",
       .help = "the road's version, in the planners' logs",
       .default_value = "1"}};
  AddNodeOptions(road_options);
  registry.Add(
      {.path = {"node", "road"},
       .summary = "publish a road on mpdm/road for planners on --road dds (a map publisher)",
       .description =
           "Publishes the road on mpdm/road (reliable, transient-local: a planner that starts\n"
           "later still gets it) and keeps it there until SIGINT / SIGTERM. For sources that do\n"
           "not publish their road (the replay and the simulator do).",
       .options = road_options,
       .run = RunRoad});

  std::vector<OptionSpec> sim_options = {
      {.name = "--scenario",
       .value_name = "NAME",
       .help = "traffic scenario (mpdm generate --list)",
       .default_value = "us101-dense"},
      {.name = "--seconds", .value_name = "N", .help = "simulated time", .default_value = "60"},
      {.name = "--seed", .value_name = "S", .help = "traffic seed", .default_value = "1"},
      {.name = "--rate",
       .value_name = "X",
       .help = "simulated seconds per wall second",
       .default_value = "1"},
      {.name = "--config",
       .value_name = "FILE.json",
       .help = "the planner's configuration, whose executor drives the ego (give the planner's; "
               "default: built in)"},
      {.name = "--json", .help = "metrics as JSON"}};
  AddNodeOptions(sim_options);
  registry.Add(
      {.path = {"node", "sim"},
       .summary = "closed-loop traffic whose ego follows the planner's decisions over DDS",
       .description =
           "Runs the closed-loop evaluation's calibrated traffic (the scenario's section with\n"
           "its ramps, extended downstream; 120 s warm-up; the planner needs --road\n"
           "sim:SCENARIO) with human drivers; the ego (the car nearest s = 150 m) follows\n"
           "the policy\n"
           "of the latest decision (lane keeping when none is fresh, braking in lane on a\n"
           "fallback). Publishes the states every 0.1 s of simulated time and prints the ego's\n"
           "collisions, minimum TTC, mean speed and lane changes at the end.",
       .options = sim_options,
       .run = RunSim});
}

}  // namespace mpdm::cli
