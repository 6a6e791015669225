// `mpdm demo run` and `mpdm demo recorded`: the planner at work, as pictures (an animated GIF
// following the ego, PNG frames, a timeline figure) and a summary. The drawing is demo_render.h.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.h"
#include "demo_render.h"
#include "mpdm/closed_loop/closed_loop.h"
#include "mpdm/closed_loop/recorded_closed_loop.h"
#include "mpdm/common/error.h"
#include "mpdm/common/recording.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/forward_sim/recorded_state.h"
#include "mpdm/traffic/scenario.h"
#include "plan_options.h"
#include "progress.h"

namespace mpdm::cli {
namespace {

// Half the along-road span of vehicles and lane lines put into a frame: the camera shows 200 m
// with the ego a third from the left, so 140 m covers it with margin.
constexpr double kSceneHalfWindow = 140.0;

DemoOutputOptions OutputOptions(const ParsedArgs& args) {
  DemoOutputOptions o;
  o.dir = args.Get("--out");
  o.png_every = static_cast<int>(args.GetInt("--every"));
  const double gif_dt = args.GetDouble("--gif-every");
  o.gif_every = static_cast<int>(std::lround(gif_dt / kFrameSeconds));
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
    const long step = std::lround(f.t / kFrameSeconds);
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
  return rec.first_frame + static_cast<std::int32_t>(std::lround(seconds / kFrameSeconds));
}

double SecondsAt(const Recording& rec, std::int32_t frame) {
  return (frame - rec.first_frame) * kFrameSeconds;
}

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

// The episode the recorded demo shows: the vehicle of --ego (from --from, default its takeover
// 2 s in), else the recording's first cut-in episode of a car (closed-loop's order), else the
// busiest lane changer; --to or --seconds shortens it.
RecordedEpisode DemoEpisode(const ParsedArgs& args, const std::string& path,
                            const std::vector<Recording>& recordings,
                            const std::vector<std::vector<LaneCrossing>>& crossings) {
  RecordedEpisode e;
  if (args.Has("--ego")) {
    const auto r = FindRecordingOfVehicle(recordings, args.GetInt("--ego"));
    if (!r) throw InputError(path + ": no vehicle " + args.Get("--ego"));
    e.recording = *r;
    e.track = *RecordedReplay(recordings[*r], {}).FindTrack(args.GetInt("--ego"));
  } else {
    const std::vector<RecordedEpisode> cut =
        FindRecordedEpisodes(recordings, crossings, {.set = EpisodeSet::kCutIn});
    // A car's episode first: a truck taking a car's gaps is a less telling picture.
    const auto car = std::find_if(cut.begin(), cut.end(), [&](const RecordedEpisode& c) {
      return recordings[c.recording].tracks[c.track].vehicle_class == 2;
    });
    if (car != cut.end()) {
      e = *car;
    } else if (!cut.empty()) {
      e = cut.front();
    } else {
      const auto busiest = RecordedReplay(recordings[0], crossings[0]).DefaultEgoTrack();
      if (!busiest) throw InputError(path + ": no vehicle changes lanes; give --ego ID");
      e.track = *busiest;
    }
  }
  const Recording& rec = recordings[e.recording];
  const Track& track = rec.tracks[e.track];
  e.ego_id = track.vehicle_id;
  const std::int32_t takeover = track.first_frame() + kHistoryFrames;
  e.from = args.Has("--from") ? FrameAt(rec, args.GetDouble("--from"))
                              : (e.from != 0 ? e.from : std::min(takeover, track.last_frame()));
  e.to = args.Has("--to") ? FrameAt(rec, args.GetDouble("--to"))
                          : e.from + static_cast<std::int32_t>(
                                         std::lround(args.GetDouble("--seconds") / kFrameSeconds));
  e.to = std::min(e.to, track.last_frame());
  if (track.At(e.from) == nullptr) {
    throw InputError(path + ": vehicle " + std::to_string(track.vehicle_id) +
                     " is not present at " + Seconds(SecondsAt(rec, e.from)) +
                     " (--from); it is from " + Seconds(SecondsAt(rec, track.first_frame())) +
                     " to " + Seconds(SecondsAt(rec, track.last_frame())));
  }
  if (e.to <= e.from) throw UsageError("--to must be after --from (and inside the ego's track)");
  return e;
}

int RunRecorded(const ParsedArgs& args) {
  const std::string path = args.Has("--recording") ? args.Get("--recording") : DefaultRecording();
  const std::vector<Recording> recordings = LoadRecordings(path);
  if (recordings.empty()) throw InputError(path + ": holds no recording");
  std::vector<std::vector<LaneCrossing>> crossings;
  for (const Recording& r : recordings) crossings.push_back(FindLaneCrossings(r));
  const RecordedEpisode episode = DemoEpisode(args, path, recordings, crossings);
  const Recording& rec = recordings[episode.recording];
  const Track& track = rec.tracks[episode.track];
  const RecordedReplay replay(rec, crossings[episode.recording]);

  const std::string predictor_name = args.Get("--predictor");
  RecordedClosedLoopOptions o;
  o.predictor = ResolvePredictor(predictor_name);
  o.label = "mpdm+" + predictor_name;
  o.planner = PlannerConfigFromArgs(args);
  if (args.Has("--desired-speed")) o.desired_speed = args.GetDouble("--desired-speed");
  const auto agents = ParseAgentMode(args.Get("--agents"));
  if (!agents) throw UsageError("--agents: expected log or reactive");
  o.agents = *agents;
  const long steps = episode.to - episode.from;

  // The ghost: the same episode driven by MPDM with another predictor, its ego drawn translucent.
  const std::string ghost = args.Get("--ghost");
  std::vector<VehicleState> ghost_states;
  if (ghost != "none") {
    RecordedClosedLoopOptions g = o;
    g.predictor = ghost == "oracle" ? "oracle" : ResolvePredictor(ghost);
    Progress progress("demo recorded, ghost mpdm+" + ghost, steps * kFrameSeconds, "s");
    RunRecordedEpisode(recordings, crossings, episode, g, 0, [&](const ClosedLoopFrame& f) {
      ghost_states.push_back(f.world->vehicle(f.ego).state);
      progress.Update(f.t);
    });
    progress.Finish();
  }

  // Which track each vehicle is at a frame (NGSIM splits a vehicle into segments).
  std::map<std::int64_t, std::vector<std::size_t>> tracks_of;
  for (std::size_t i = 0; i < rec.tracks.size(); ++i)
    tracks_of[rec.tracks[i].vehicle_id].push_back(i);
  const double desired = EpisodeDesiredSpeed(o, rec, track);
  DemoWriter writer(OutputOptions(args));
  Timeline timeline;
  Progress progress("demo recorded, ego " + std::to_string(track.vehicle_id), steps * kFrameSeconds,
                    "s");
  const std::string agents_line =
      o.agents == AgentMode::kReactive
          ? "others follow the recording, braking for what is tighter than in it (reactive)"
          : "others follow the recording (replayed, NOT reactive)";
  EpisodeMetrics metrics =
      RunRecordedEpisode(recordings, crossings, episode, o, 0, [&](const ClosedLoopFrame& f) {
        const World::Vehicle& e = f.world->vehicle(f.ego);
        timeline.Add(f.t, e.state.speed, f.decision);
        const long step = std::lround(f.t / kFrameSeconds);
        const std::int32_t frame = episode.from + static_cast<std::int32_t>(step);
        progress.Update(f.t, f.decision != nullptr ? ToString(f.decision->policy) : "");
        if (!writer.Wants(step)) return;
        DemoScene scene = SceneOfWorld(*f.world, f.ego, kSceneHalfWindow);
        // What each recorded vehicle then did, beside what the planner predicted of it.
        for (std::size_t k = 0; k < scene.ids.size(); ++k) {
          for (const std::size_t t : tracks_of[scene.ids[k]]) {
            if (t != episode.track && rec.tracks[t].At(frame) != nullptr) {
              scene.frame.vehicles[k].ground_truth = replay.LaneChangeTag(t, frame);
            }
          }
        }
        // Where the ego's vehicle was in another run of this episode (labelled only when apart
        // from the ego: on top of each other one label is enough).
        const auto add_other_run = [&](std::int64_t id, const VehicleState& s,
                                       viz::VehicleRole role, const std::string& label) {
          const bool apart = std::hypot(s.x - e.state.x, s.y - e.state.y) > 8.0;
          scene.Add(id, {.x = s.x,
                         .y = s.y,
                         .heading = s.heading,
                         .length = track.length,
                         .width = track.width,
                         .role = role,
                         .label = apart ? label : ""});
        };
        if (const TrackPoint* p = track.At(frame)) {
          add_other_run(-1, StateOf(rec.road, *p), viz::VehicleRole::kHighlighted, "recorded");
        }
        if (static_cast<std::size_t>(step) <= ghost_states.size() && step > 0) {
          add_other_run(-2, ghost_states[static_cast<std::size_t>(step) - 1],
                        viz::VehicleRole::kGhost, "mpdm+" + ghost);
        }
        scene.frame
            .vehicles[static_cast<std::size_t>(std::find(scene.ids.begin(), scene.ids.end(), e.id) -
                                               scene.ids.begin())]
            .label = "MPDM ego";
        if (f.decision != nullptr) AddDecision(*f.decision, scene);
        std::vector<std::string> extra = {
            "replay    " + std::string(ToString(rec.format)) + " " + RecordingLabel(rec) + " at " +
                std::to_string(static_cast<int>(SecondsAt(rec, frame))) + " s; " + agents_line,
            "arrows    the planner's " + predictor_name +
                " P(LK/LCL/LCR); yellow tags: what they did"};
        if (episode.cut_in_id != 0) {
          extra.push_back("cut-in    vehicle " + std::to_string(episode.cut_in_id) + " at " +
                          Seconds(SecondsAt(rec, episode.cut_in_frame)) +
                          (ghost != "none" ? "; translucent red: MPDM + " + ghost : ""));
        }
        scene.frame.info = InfoLines(f.t, e.state.speed, desired, f.decision, extra);
        writer.Add(step, scene);
      });
  progress.Finish();
  Finish(writer, timeline,
         "mpdm demo recorded: " + metrics.ego + " replacing vehicle " +
             std::to_string(track.vehicle_id) + " in " + RecordingLabel(rec),
         desired, metrics,
         {{"demo", "recorded"},
          {"recording", path},
          {"from_s", SecondsAt(rec, episode.from)},
          {"to_s", SecondsAt(rec, episode.to)},
          {"agents", ToString(o.agents)},
          {"cut_in_vehicle", episode.cut_in_id},
          {"ghost", ghost},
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
       .help = "recorded vehicle the MPDM ego replaces (default: the first cut-in episode, as "
               "closed-loop --episode-set cut-in orders them)"},
      {.name = "--from",
       .value_name = "S",
       .help = "start, s into the recording (default: 2 s after the ego appears)"},
      {.name = "--to",
       .value_name = "S",
       .help = "end, s into the recording (default: --seconds after the start)"},
      {.name = "--seconds",
       .value_name = "S",
       .help = "length of the window when --to is not given",
       .default_value = "60"},
      {.name = "--desired-speed",
       .value_name = "M/S",
       .help = "the MPDM ego's cruise speed (default: as mpdm closed-loop --recording)"},
      {.name = "--agents",
       .value_name = "log|reactive",
       .help = "the other vehicles replay the log or react to the ego (as closed-loop)",
       .default_value = "reactive"},
      {.name = "--ghost",
       .value_name = "cv|vlstm|oracle|none|FILE",
       .help = "also drive the episode with MPDM and this predictor, drawn translucent",
       .default_value = "cv"}};
  AddOutputOptions(recorded, "out/demo-recorded");
  AddPlannerOptions(recorded);
  registry.Add(
      {.path = {"demo", "recorded"},
       .summary =
           "replay a real NGSIM or highD recording with predictions and an MPDM ego, as pictures",
       .description =
           "One episode of `mpdm closed-loop --recording` (the same code), drawn: the MPDM ego\n"
           "(red) takes over a recorded vehicle (--ego; default the first cut-in episode) 2 s\n"
           "into its track; its recorded self is purple, and the same episode driven by MPDM\n"
           "with --ghost's predictor translucent red. Arrows: the planner's predictions of each\n"
           "vehicle (opacity = likelihood), next to what it then did (a yellow tag \"LCL in\n"
           "2.3 s\" in the 4 s before it crosses into another lane, \"LCL now\" at the\n"
           "crossing). The others are reactive (--agents): recorded, but braking for what is\n"
           "tighter than in the recording. Outputs as `mpdm demo run`.",
       .options = recorded,
       .run = RunRecorded});
}

}  // namespace mpdm::cli
