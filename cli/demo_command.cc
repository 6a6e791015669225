// `mpdm demo run` and `mpdm demo recorded`: the planner at work, as pictures (an animated GIF
// following the ego, PNG frames, a timeline figure) and a summary. The drawing is demo_render.h.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.h"
#include "demo_render.h"
#include "mpdm/common/error.h"
#include "mpdm/common/recording.h"
#include "mpdm/common/units.h"
#include "mpdm/evaluation/closed_loop.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/planner/scene_io.h"
#include "mpdm/traffic/scenario.h"
#include "plan_options.h"
#include "progress.h"

namespace mpdm::cli {
namespace {

// Half the along-road span of vehicles and lane lines put into a frame: the camera shows 200 m
// with the ego a third from the left, so 140 m covers it with margin.
constexpr double kSceneHalfWindow = 140.0;
constexpr double kPlanningDeadline = 0.08;  // s, as the closed-loop evaluation
constexpr double kSensingRange = 150.0;     // m
constexpr double kHardBrake = 3.0;          // m/s^2, as ClosedLoopOptions::hard_brake

DemoOutputOptions OutputOptions(const ParsedArgs& args) {
  DemoOutputOptions o;
  o.dir = args.Get("--out");
  o.png_every = static_cast<int>(args.GetInt("--every"));
  const double gif_dt = args.GetDouble("--gif-every");
  o.gif_every = static_cast<int>(std::lround(gif_dt / kNgsimFrameSeconds));
  if (o.png_every < 1) throw UsageError("--every must be at least 1");
  if (!std::isfinite(gif_dt) || o.gif_every < 1) {
    throw UsageError("--gif-every must be at least 0.1 (s)");
  }
  return o;
}

// timeline.png, summary.json, the printed summary and where the pictures are.
void Finish(DemoWriter& writer, const Timeline& timeline, const std::string& title,
            double desired_speed, const EpisodeMetrics& metrics, nlohmann::json extra) {
  writer.Close();
  const std::string dir = writer.options().dir;
  if (!timeline.empty()) timeline.ToFigure(title, desired_speed).SavePng(dir + "/timeline.png");
  extra["gif_frames"] = writer.gif_frames();
  extra["png_frames"] = writer.pngs().size();
  extra["render_seconds"] = writer.render_seconds();
  const std::string summary = dir + "/summary.json";
  std::ofstream out(summary);
  out << SummaryJson(metrics, extra).dump(2) << "\n";
  if (!out) throw FileError(summary, 0, "cannot write");
  std::printf("%s\n", title.c_str());
  PrintSummary(metrics);
  std::printf("pictures        %s/demo.gif (%d frames), %s/frames/ (%zu PNG), %s/timeline.png\n",
              dir.c_str(), writer.gif_frames(), dir.c_str(), writer.pngs().size(), dir.c_str());
  std::printf("summary         %s (rendering took %.1f s)\n", summary.c_str(),
              writer.render_seconds());
}

int RunDemo(const ParsedArgs& args) {
  ClosedLoopOptions o;
  o.scenario = args.Get("--scenario");
  const std::vector<std::string> known = ScenarioNames();
  if (std::find(known.begin(), known.end(), o.scenario) == known.end()) {
    try {
      MakeScenario(o.scenario);  // its error lists the known names
    } catch (const InputError& e) {
      throw UsageError(std::string("--scenario: ") + e.what());
    }
  }
  const std::string ego = args.Get("--ego");
  o.predictor = ResolvePredictor(ego);
  o.label = "mpdm+" + ego;
  o.planner = PlannerConfigFromArgs(args);
  o.episode_seconds = args.GetDouble("--seconds");
  o.seed = static_cast<std::uint64_t>(args.GetInt("--seed"));
  try {
    Validate(o);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  const double desired = MakeScenario(o.scenario).free_flow_speed;

  DemoWriter writer(OutputOptions(args));
  Timeline timeline;
  Progress progress("demo " + o.scenario + " " + o.label, o.episode_seconds, "s");
  const EpisodeMetrics metrics = RunEpisode(o, 0, [&](const ClosedLoopFrame& f) {
    const World::Vehicle& e = f.world->vehicle(f.ego);
    timeline.Add(f.t, e.state.speed, f.decision);
    const long step = std::lround(f.t / kNgsimFrameSeconds);
    if (writer.Wants(step)) {
      DemoScene scene = SceneOfWorld(*f.world, f.ego, kSceneHalfWindow);
      if (f.decision != nullptr) AddDecision(*f.decision, scene);
      scene.frame.info = InfoLines(f.t, e.state.speed, desired, f.decision,
                                   {"traffic   " + o.scenario + ", calibrated drivers (reactive)"});
      writer.Add(step, scene);
    }
    progress.Update(f.t, f.decision != nullptr ? ToString(f.decision->policy) : "");
  });
  progress.Finish();
  Finish(writer, timeline,
         "mpdm demo run: " + o.label + " in " + o.scenario + ", traffic seed " +
             std::to_string(metrics.traffic_seed),
         desired, metrics, {{"demo", "run"}, {"predictor", ego}});
  return 0;
}

// `$MPDM_DATA_DIR` (else ../shared/data from here) / ngsim / the first us101_* file.
std::string DefaultRecording() {
  const char* env = std::getenv("MPDM_DATA_DIR");
  const std::filesystem::path dir =
      std::filesystem::path(env != nullptr && *env != 0 ? env : "../shared/data") / "ngsim";
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && e.path().filename().string().starts_with("us101_")) {
      files.push_back(e.path().string());
    }
  }
  if (files.empty()) {
    throw InputError("no NGSIM recording: no us101_* file in " + dir.string() +
                     " (set MPDM_DATA_DIR or give --recording FILE)");
  }
  std::sort(files.begin(), files.end());
  return files.front();
}

std::int32_t FrameAt(const Recording& rec, double seconds) {
  return rec.first_frame + static_cast<std::int32_t>(std::lround(seconds / kNgsimFrameSeconds));
}

double SecondsAt(const Recording& rec, std::int32_t frame) {
  return (frame - rec.first_frame) * kNgsimFrameSeconds;
}

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

int RunRecorded(const ParsedArgs& args) {
  const std::string path = args.Has("--recording") ? args.Get("--recording") : DefaultRecording();
  std::vector<Recording> recordings = LoadRecordings(path);
  if (recordings.empty()) throw InputError(path + ": holds no recording");
  const Recording& rec =
      recordings[args.Has("--ego")
                     ? FindRecordingOfVehicle(recordings, args.GetInt("--ego")).value_or(0)
                     : 0];
  const RecordedReplay replay(rec, FindLaneCrossings(rec));

  std::optional<std::size_t> ego_track;
  if (args.Has("--ego")) {
    ego_track = replay.FindTrack(args.GetInt("--ego"));
    if (!ego_track) throw InputError(path + ": no vehicle " + args.Get("--ego"));
  } else {
    ego_track = replay.DefaultEgoTrack(args.GetDouble("--seconds"));
    if (!ego_track) throw InputError(path + ": no vehicle changes lanes; give --ego ID");
  }
  const Track& track = rec.tracks[*ego_track];
  const std::int32_t from =
      args.Has("--from") ? FrameAt(rec, args.GetDouble("--from")) : track.first_frame();
  std::int32_t to = args.Has("--to")
                        ? FrameAt(rec, args.GetDouble("--to"))
                        : from + static_cast<std::int32_t>(
                                     std::lround(args.GetDouble("--seconds") / kNgsimFrameSeconds));
  to = std::min(to, rec.last_frame);
  if (track.At(from) == nullptr) {
    throw InputError(path + ": vehicle " + std::to_string(track.vehicle_id) +
                     " is not present at " + Seconds(SecondsAt(rec, from)) +
                     " (--from); it is from " + Seconds(SecondsAt(rec, track.first_frame())) +
                     " to " + Seconds(SecondsAt(rec, track.last_frame())));
  }
  if (to <= from) throw UsageError("--to must be after --from");

  const std::string predictor_name = args.Get("--predictor");
  const std::string predictor_file = ResolvePredictor(predictor_name);
  std::unique_ptr<BehaviorPredictor> predictor = LoadBehaviorPredictor(predictor_file);
  const double desired = args.GetDouble("--desired-speed");
  PlannerEgoDriver driver(std::make_unique<MpdmPlanner>(PlannerConfigFromArgs(args),
                                                        LoadBehaviorPredictor(predictor_file)),
                          &rec.road, desired, RoutePreference{}, kPlanningDeadline, kSensingRange);

  // The MPDM ego starts from the recorded vehicle's state; its history so far is the recording's.
  World::Vehicle ego;
  ego.id = track.vehicle_id;
  ego.shape = {track.length, track.width};
  ego.state = StateOf(rec.road, *track.At(from));
  VehicleHistory ego_history = replay.HistoryOf(*ego_track, from);
  double road_end = 0;
  for (const Lane& lane : rec.road.lanes()) road_end = std::max(road_end, lane.s_end);

  EpisodeMetrics metrics;
  metrics.scenario = std::filesystem::path(path).filename().string();
  metrics.ego = "mpdm+" + predictor_name;
  metrics.ego_id = track.vehicle_id;
  std::optional<EgoMetricsRecorder> recorder;
  CollisionTracker collisions;
  DemoWriter writer(OutputOptions(args));
  Timeline timeline;
  Progress progress("demo recorded, ego " + std::to_string(track.vehicle_id),
                    (to - from) * kNgsimFrameSeconds, "s");
  for (std::int32_t frame = from; frame <= to; ++frame) {
    const long step = frame - from;
    const double t = static_cast<double>(step) * kNgsimFrameSeconds;
    std::vector<World::Vehicle> vehicles = replay.WorldVehicles(frame, ego_track);
    vehicles.push_back(ego);
    const World world(&rec.road, std::move(vehicles));
    const std::size_t ego_index = world.size() - 1;
    const World::Vehicle& e = world.vehicle(ego_index);
    if (e.pose.s > road_end) break;  // the end of the recorded section
    if (step > 0) {
      ego_history.states.push_back(
          Observe(rec.road, e.pose.s, e.pose.d, e.pose.v_long, e.pose.v_lat, e.pose.heading_rel));
      if (ego_history.states.size() > static_cast<std::size_t>(kHistoryFrames)) {
        ego_history.states.erase(ego_history.states.begin());
      }
    }
    if (!recorder) recorder.emplace(ego.id, kHardBrake, world);
    recorder->Observe(world, collisions.Update(world));
    const Control control = driver.Act(world, ego_index, t);
    const Decision* decision = driver.last_decision();
    timeline.Add(t, e.state.speed, decision);

    if (writer.Wants(step)) {
      DemoScene scene;
      scene.road = &rec.road;
      scene.focus = {e.state.x, e.state.y};
      scene.focus_s = e.pose.s;
      scene.frame.lane_lines =
          LaneLines(rec.road, e.pose.s - kSceneHalfWindow, e.pose.s + kSceneHalfWindow);
      replay.AddVehicles(frame, ego_track, scene);
      // Where the human driver was at this moment, for comparison.
      if (const TrackPoint* p = track.At(frame)) {
        const VehicleState human = StateOf(rec.road, *p);
        // Labelled only when apart: on top of each other one label is enough.
        const bool apart = std::hypot(human.x - e.state.x, human.y - e.state.y) > 8.0;
        scene.Add(-1, {.x = human.x,
                       .y = human.y,
                       .heading = human.heading,
                       .length = track.length,
                       .width = track.width,
                       .role = viz::VehicleRole::kHighlighted,
                       .label = apart ? "recorded" : ""});
      }
      viz::VehicleBox ego_box = BoxOf(e, viz::VehicleRole::kEgo);
      ego_box.label = "MPDM ego";
      scene.Add(e.id, std::move(ego_box));
      if (decision != nullptr) AddDecision(*decision, scene);
      // Every recorded vehicle's behaviour from its full recorded history (the planner's own
      // predictions only know what it saw since it took over).
      std::vector<VehicleHistory> histories;
      for (const std::size_t i : replay.TracksAt(frame)) {
        if (i != *ego_track) histories.push_back(replay.HistoryOf(i, frame));
      }
      histories.push_back(ego_history);
      std::vector<BehaviorLikelihood> predicted = predictor->Predict(rec.road, histories);
      predicted.pop_back();  // the ego's own
      scene.SetBehaviors(predicted);
      scene.frame.info = InfoLines(
          t, e.state.speed, desired, decision,
          {"replay    " + std::string(ToString(rec.format)) + " " + rec.location + " at " +
               std::to_string(static_cast<int>(SecondsAt(rec, frame))) +
               " s; others follow the recording (NOT reactive)",
           "arrows    " + predictor->name() + " P(LK/LCL/LCR); yellow tags: what they did"});
      writer.Add(step, scene);
    }
    ego.state = StepVehicle(e.state, control, e.limits, kNgsimFrameSeconds);
    progress.Update(t, decision != nullptr ? ToString(decision->policy) : "");
  }
  progress.Finish();
  if (recorder) recorder->Finish(metrics);
  AddPlanningStats(*driver.stats(), metrics);
  Finish(writer, timeline,
         "mpdm demo recorded: " + metrics.ego + " replacing vehicle " +
             std::to_string(track.vehicle_id) + " in " + metrics.scenario,
         desired, metrics,
         {{"demo", "recorded"},
          {"recording", path},
          {"from_s", SecondsAt(rec, from)},
          {"to_s", SecondsAt(rec, to)},
          {"predictor", predictor_name}});
  return 0;
}

void AddOutputOptions(std::vector<OptionSpec>& options, const std::string& out) {
  options.push_back({.name = "--out",
                     .value_name = "DIR",
                     .help = "output folder (demo.gif, frames/, timeline.png, summary.json)",
                     .default_value = out});
  options.push_back({.name = "--every",
                     .value_name = "N",
                     .help = "write every N-th 0.1 s frame as frames/frame_XXXX.png",
                     .default_value = "50"});
  options.push_back({.name = "--gif-every",
                     .value_name = "S",
                     .help = "seconds between GIF frames (played back in real time)",
                     .default_value = "0.2"});
}

}  // namespace

void RegisterDemoCommands(Registry& registry) {
  std::vector<OptionSpec> run = {
      {.name = "--scenario",
       .value_name = "NAME",
       .help = "traffic scenario (mpdm generate --list)",
       .default_value = "us101-dense"},
      {.name = "--seconds", .value_name = "S", .help = "ego driving time", .default_value = "60"},
      {.name = "--seed",
       .value_name = "S",
       .help = "traffic seed (as closed-loop: S*1000)",
       .default_value = "1"},
      {.name = "--ego",
       .value_name = "vbin|vlstm|cv|FILE",
       .help = "the planner's behaviour predictor",
       .default_value = "vbin"}};
  AddOutputOptions(run, "out/demo");
  AddPlannerOptions(run);
  std::erase_if(run, [](const OptionSpec& o) { return o.name == "--predictor"; });  // --ego
  registry.Add(
      {.path = {"demo", "run"},
       .summary = "one closed-loop episode of the planner in calibrated traffic, as pictures",
       .description =
           "Runs one episode as `mpdm closed-loop` does (120 s of traffic warm-up, then the car\n"
           "nearest s = 150 m is driven by MPDM, re-planning at 10 Hz) and draws it: demo.gif\n"
           "follows the ego (red) with its plan (bold blue), the other candidate policies (faint\n"
           "blue) and each neighbour's predicted behaviour as three arrows (green LK, blue LCL,\n"
           "orange LCR, opacity = likelihood); frames/ holds PNG stills, timeline.png the speed,\n"
           "decision and policy scores over time, summary.json the episode's metrics.\n"
           "docs/demos.md explains how to read the pictures.",
       .options = run,
       .run = RunDemo});

  std::vector<OptionSpec> recorded = {
      {.name = "--recording",
       .value_name = "FILE",
       .help = "NGSIM file or highD NN_tracks.csv[.gz] (default: the first us101_* file in "
               "$MPDM_DATA_DIR/ngsim, else "
               "../shared/data/ngsim)"},
      {.name = "--ego",
       .value_name = "ID",
       .help = "recorded vehicle the MPDM ego replaces (default: of the vehicles that change "
               "lanes, the one with the most traffic around it)"},
      {.name = "--from",
       .value_name = "S",
       .help = "start, s into the recording (default: where the ego appears)"},
      {.name = "--to",
       .value_name = "S",
       .help = "end, s into the recording (default: --seconds after the start)"},
      {.name = "--seconds",
       .value_name = "S",
       .help = "length of the window when --to is not given",
       .default_value = "60"},
      {.name = "--desired-speed",
       .value_name = "M/S",
       .help = "the MPDM ego's cruise speed",
       .default_value = "29"}};
  AddOutputOptions(recorded, "out/demo-recorded");
  AddPlannerOptions(recorded);
  registry.Add(
      {.path = {"demo", "recorded"},
       .summary =
           "replay a real NGSIM or highD recording with predictions and an MPDM ego, as pictures",
       .description =
           "Replays the recording frame by frame. Every vehicle's behaviour is predicted from its\n"
           "recorded 2 s history (--predictor) and drawn as three arrows (opacity = likelihood)\n"
           "next to what it then did: a yellow tag \"LCL in 2.3 s\" in the 4 s before it crosses\n"
           "into another lane, \"LCL now\" at the crossing. One vehicle (--ego) is taken over by\n"
           "the MPDM planner from its recorded state; its recorded self is drawn in purple.\n"
           "The other vehicles follow their recording: they are replayed, NOT reactive, so they\n"
           "neither yield to nor avoid the MPDM ego (a rear-end by a replayed follower is not the\n"
           "planner's doing). Outputs as `mpdm demo run`; the replay stops at the section's end.",
       .options = recorded,
       .run = RunRecorded});
}

}  // namespace mpdm::cli
