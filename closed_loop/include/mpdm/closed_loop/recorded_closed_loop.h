#pragma once
// Closed loops on recorded traffic (highD, NGSIM): one recorded vehicle is taken over after its
// first 2 s by the ego under test (MPDM with a predictor, the rule-based driver, or the human of
// the log for reference) and driven until its recorded track ends, among the other recorded
// vehicles: replayed as recorded (log agents) or reacting to the ego (reactive agents, as
// nuPlan's). The road continues past the recorded section so that the ego and the planner's
// rollouts do not drive off its end. Scored as the generated episodes are (closed_loop.h), plus
// progress against the human it replaced.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "mpdm/closed_loop/closed_loop.h"
#include "mpdm/common/recording.h"
#include "mpdm/policies/idm.h"

namespace mpdm {

// How the recorded vehicles other than the ego move.
enum class AgentMode { kLog, kReactive };
const char* ToString(AgentMode mode);                              // "log", "reactive"
std::optional<AgentMode> ParseAgentMode(const std::string& text);  // nullopt on anything else

// Which recorded vehicles become egos.
//   kAll    every vehicle on a main lane at the takeover whose track lasts at least min_track_s;
//   kCutIn  of those, the ones that a recorded neighbour cuts in front of: the neighbour's
//           centre crosses into the lane the ego's centre is in, at most cut_in_gap_m ahead
//           (bumper to bumper), at least cut_in_after_s after the takeover and before the
//           track ends (the first such crossing is the episode's). Here prediction matters.
enum class EpisodeSet { kAll, kCutIn };
const char* ToString(EpisodeSet set);                                // "all", "cut-in"
std::optional<EpisodeSet> ParseEpisodeSet(const std::string& text);  // nullopt on anything else

struct EpisodeSetOptions {
  EpisodeSet set = EpisodeSet::kAll;
  double takeover_s = 2.0;  // of recorded history before the ego takes over
  double min_track_s = 8.0;
  double cut_in_gap_m = 40.0;
  double cut_in_after_s = 1.0;
};

struct RecordedEpisode {
  std::size_t recording = 0;  // index into the recordings
  std::size_t track = 0;      // the ego's track in it
  std::int64_t ego_id = 0;
  std::int32_t from = 0;  // takeover frame
  std::int32_t to = 0;    // the track's last frame: the episode ends there
  // kCutIn: who cuts in and the frame its centre crosses the line (0 for kAll).
  std::int64_t cut_in_id = 0;
  std::int32_t cut_in_frame = 0;
};

// The episodes of `recordings` in a fixed order: recording by recording as given, in each the
// tracks in their order (vehicle id, segment). `crossings[i]` are FindLaneCrossings of
// recordings[i] (sizes must match: std::invalid_argument).
std::vector<RecordedEpisode> FindRecordedEpisodes(
    const std::vector<Recording>& recordings,
    const std::vector<std::vector<LaneCrossing>>& crossings, const EpisodeSetOptions& options = {});

// Reactive agents: each keeps the recorded lateral motion (d and heading at the recorded time,
// so its lane changes happen when they did) and moves along the road as the log does plus a
// longitudinal deviation (ds, dv) that starts at zero and is driven by
//   dv/dt = min(0, IDM(now) - IDM(log)) - speed_gain dv - clamp(position_gain ds, +-max_catch_up)
// where IDM(now) is IDM's answer to whoever is ahead of the agent in the lanes its footprint
// covers in the simulated scene (the ego included) and IDM(log) its answer to the recorded scene
// at the same time (both bounded below by full braking). So an agent brakes only for what is
// tighter than in the log (a slower ego, a cut-in the human did not make); the log's own close
// following and accepted gaps stay the recording's. Then it catches up again (critically damped
// at the defaults). With the human as the ego the agents reproduce the log exactly; an agent
// held up ends its trip where its track ended (not when), moving on at its last recorded speed
// and lateral position until it gets there.
struct ReactiveAgentParams {
  IdmParams idm{.v0 = 45.0, .T = 1.0, .s0 = 2.0, .a = 1.5, .b = 3.0, .delta = 4.0};
  double speed_gain = 1.0;      // 1/s
  double position_gain = 0.25;  // 1/s^2
  double max_catch_up = 1.0;    // m/s^2
};

// The recorded vehicles of one episode other than the ego, frame by frame, replayed or reacting.
class RecordedTraffic {
 public:
  // `recording` and `road` (the recording's road, possibly extended) must outlive this. Starts
  // at `frame` with every track that covers it except `ego_track`.
  RecordedTraffic(const Recording& recording, const Road* road, AgentMode mode,
                  const ReactiveAgentParams& params, std::size_t ego_track, std::int32_t frame);

  std::int32_t frame() const { return frame_; }
  // The agents now, as world vehicles (ids of the recording).
  std::vector<World::Vehicle> Vehicles() const;
  // Moves the agents to the next frame. `world` is the scene now: the agents (as Vehicles gave
  // them) and the ego; reactive agents react to it. Vehicles whose track begins at the next frame
  // enter as recorded, except on top of `ego_next` (the ego at the next frame): a track that
  // begins mid-section (highD's start where a vehicle becomes visible) would otherwise drop a
  // vehicle onto an ego that is not where the human was. Such a vehicle enters at the first frame
  // where it is clear of the ego.
  void Step(const World& world, const World::Vehicle& ego_next);

 private:
  struct Agent {
    std::size_t track = 0;
    double ds = 0, dv = 0;  // deviation from the log (reactive), m and m/s
    double da = 0;          // its last acceleration, m/s^2
    bool reactive = false;
  };
  World::Vehicle VehicleOf(const Agent& a) const;
  void Enter(std::int32_t frame, const World::Vehicle* keep_clear);

  const Recording* recording_;
  const Road* road_;
  AgentMode mode_;
  ReactiveAgentParams params_;
  std::size_t ego_track_;
  std::int32_t frame_;
  std::vector<Agent> agents_;
  std::vector<bool> entered_;  // by track
};

struct RecordedClosedLoopOptions {
  std::string ego = "mpdm";      // "mpdm", "rule" (IDM + MOBIL) or "human" (the log)
  std::string predictor = "cv";  // for "mpdm": "cv", "oracle" (OraclePredictor) or a model file
  std::string label;             // how reports name this ego ("" = ego / predictor file stem)
  PlannerConfig planner;
  AgentMode agents = AgentMode::kReactive;
  ReactiveAgentParams reactive;
  double road_extension = 1000.0;  // m of main lanes past the recorded section
  // m/s; 0: per episode the larger of the recording's operating speed (OperatingSpeed) and the
  // replaced human's top speed, so that the ego wants at least what its human did.
  double desired_speed = 0.0;
  double planning_deadline = 0.08;  // s per cycle
  double sensing_range = 150.0;     // m along the road
  double hard_brake = 3.0;          // m/s^2
  double oracle_horizon_s = 4.0;    // the oracle's look-ahead (the planner's horizon)
};

// Throws std::invalid_argument naming the bad field (an unknown ego, negative values, ...).
void Validate(const RecordedClosedLoopOptions& options);

// The 85th percentile of the recorded speeds along the road (every vehicle, once a second): the
// traffic engineer's operating speed, the free-flow pace of the section.
double OperatingSpeed(const Recording& recording);

// The ego's desired speed in an episode replacing `track`: options.desired_speed, or when that is
// 0 the larger of OperatingSpeed(recording) and the track's top speed.
double EpisodeDesiredSpeed(const RecordedClosedLoopOptions& options, const Recording& recording,
                           const Track& track);

// How reports name a recording: "highd-01/1" (file number / driving direction) for highD, the
// file name without extensions for NGSIM.
std::string RecordingLabel(const Recording& recording);

// Runs one episode. m.scenario is RecordingLabel, m.episode = `index`, m.traffic_seed 0, and the
// progress reference is the replaced human's recorded distance from `from` to `to`. The ego's
// first 2 s are the recording's: the MPDM ego's tracker observes them before the takeover, so the
// first cycle has full histories. Throws SimulationError / PlanningInputError on a broken
// simulation (named), std::invalid_argument on an episode that does not belong to `recordings`.
EpisodeMetrics RunRecordedEpisode(const std::vector<Recording>& recordings,
                                  const std::vector<std::vector<LaneCrossing>>& crossings,
                                  const RecordedEpisode& episode,
                                  const RecordedClosedLoopOptions& options, int index,
                                  const FrameCallback& on_frame = {});

}  // namespace mpdm
