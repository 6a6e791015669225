#include "mpdm/closed_loop/recorded_closed_loop.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "mpdm/closed_loop/oracle_predictor.h"
#include "mpdm/common/error.h"
#include "mpdm/common/statistics.h"
#include "mpdm/common/units.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/forward_sim/recorded_state.h"

namespace mpdm {
namespace {

constexpr double kDt = kFrameSeconds;

std::int32_t Frames(double seconds) {
  return static_cast<std::int32_t>(std::lround(seconds / kDt));
}

// The recorded scene at `frame`: every track covering it, the ego's included.
std::vector<World::Vehicle> LogVehicles(const Recording& rec, const Road& road, std::int32_t frame,
                                        std::size_t ego_track, std::size_t* ego_index) {
  std::vector<World::Vehicle> out;
  for (std::size_t i = 0; i < rec.tracks.size(); ++i) {
    const Track& t = rec.tracks[i];
    const TrackPoint* p = t.At(frame);
    if (p == nullptr) continue;
    if (i == ego_track && ego_index != nullptr) *ego_index = out.size();
    World::Vehicle v;
    v.id = t.vehicle_id;
    v.shape = {t.length, t.width};
    v.state = StateOf(road, *p);
    out.push_back(v);
  }
  return out;
}

// IDM's answer to vehicle i's leader in `world`: the nearest ahead in the lanes its footprint
// covers.
double IdmOnLeader(const IdmParams& idm, const World& world, std::size_t i, double v) {
  const RoadPose& pose = world.vehicle(i).pose;
  Neighbor leader;
  for (const int lane : {pose.lane_id, pose.other_lane_id}) {
    if (lane == 0) continue;
    const Neighbor n = world.Leader(i, lane);
    if (n.exists() && n.gap < leader.gap) leader = n;
  }
  return IdmAcceleration(idm, v, leader.gap, leader.speed);
}

}  // namespace

const char* ToString(AgentMode mode) { return mode == AgentMode::kLog ? "log" : "reactive"; }

std::optional<AgentMode> ParseAgentMode(const std::string& text) {
  if (text == "log") return AgentMode::kLog;
  if (text == "reactive") return AgentMode::kReactive;
  return std::nullopt;
}

const char* ToString(EpisodeSet set) { return set == EpisodeSet::kAll ? "all" : "cut-in"; }

std::optional<EpisodeSet> ParseEpisodeSet(const std::string& text) {
  if (text == "all") return EpisodeSet::kAll;
  if (text == "cut-in") return EpisodeSet::kCutIn;
  return std::nullopt;
}

std::vector<RecordedEpisode> FindRecordedEpisodes(
    const std::vector<Recording>& recordings,
    const std::vector<std::vector<LaneCrossing>>& crossings, const EpisodeSetOptions& o) {
  CheckArgument(recordings.size() == crossings.size(), "FindRecordedEpisodes",
                "one list of crossings per recording");
  CheckNonNegative(o.takeover_s, "EpisodeSetOptions::takeover_s");
  CheckNonNegative(o.min_track_s, "EpisodeSetOptions::min_track_s");
  CheckNonNegative(o.cut_in_gap_m, "EpisodeSetOptions::cut_in_gap_m");
  CheckNonNegative(o.cut_in_after_s, "EpisodeSetOptions::cut_in_after_s");
  std::vector<RecordedEpisode> out;
  for (std::size_t r = 0; r < recordings.size(); ++r) {
    const Recording& rec = recordings[r];
    for (std::size_t i = 0; i < rec.tracks.size(); ++i) {
      const Track& t = rec.tracks[i];
      const std::int32_t from = t.first_frame() + Frames(o.takeover_s);
      const std::int32_t to = t.last_frame();
      if (static_cast<double>(t.points.size()) * kDt < o.min_track_s || from >= to) continue;
      if (!rec.road.IsMain(t.At(from)->lane_id)) continue;
      RecordedEpisode e{.recording = r, .track = i, .ego_id = t.vehicle_id, .from = from, .to = to};
      if (o.set == EpisodeSet::kCutIn) {
        for (const LaneCrossing& c : crossings[r]) {
          CheckArgument(c.track < rec.tracks.size(), "FindRecordedEpisodes",
                        "crossing of an unknown track");
          if (c.track == i || c.frame < from + Frames(o.cut_in_after_s) || c.frame > to) continue;
          if (e.cut_in_frame != 0 && c.frame >= e.cut_in_frame) continue;
          const TrackPoint* ego = t.At(c.frame);
          const Track& other = rec.tracks[c.track];
          const TrackPoint* n = other.At(c.frame);
          if (ego == nullptr || n == nullptr || ego->lane_id != c.to_lane) continue;
          const double gap = n->x - ego->x - 0.5 * (t.length + other.length);
          if (gap < 0 || gap > o.cut_in_gap_m) continue;
          e.cut_in_id = other.vehicle_id;
          e.cut_in_frame = c.frame;
        }
        if (e.cut_in_frame == 0) continue;
      }
      out.push_back(e);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

RecordedTraffic::RecordedTraffic(const Recording& recording, const Road* road, AgentMode mode,
                                 const ReactiveAgentParams& params, std::size_t ego_track,
                                 std::int32_t frame)
    : recording_(&recording),
      road_(road),
      mode_(mode),
      params_(params),
      ego_track_(ego_track),
      frame_(frame),
      entered_(recording.tracks.size(), false) {
  CheckArgument(road != nullptr, "RecordedTraffic", "road must not be null");
  Validate(params.idm);
  Enter(frame, nullptr);
}

void RecordedTraffic::Enter(std::int32_t frame, const World::Vehicle* keep_clear) {
  for (std::size_t i = 0; i < recording_->tracks.size(); ++i) {
    if (entered_[i] || i == ego_track_ || recording_->tracks[i].At(frame) == nullptr) continue;
    const Agent a{.track = i, .reactive = mode_ == AgentMode::kReactive};
    if (keep_clear != nullptr && Overlap(BoxOf(VehicleOf(a)), BoxOf(*keep_clear))) continue;
    entered_[i] = true;
    agents_.push_back(a);
  }
}

namespace {

// The log at `frame`, continued past the track's end at its last speed, lateral position and
// heading zero (a held-up agent still on its way to where the track ended).
TrackPoint LogPoint(const Track& t, std::int32_t frame) {
  if (const TrackPoint* p = t.At(frame)) return *p;
  TrackPoint p = t.points.back();
  p.x += p.vx * static_cast<double>(frame - p.frame) * kDt;
  p.frame = frame;
  p.vy = p.ax = p.ay = p.heading = 0;
  return p;
}

// The agent's speed: the log's plus its deviation, never reversing. Recorded speeds of stopped
// vehicles can be slightly negative (noise); without deviation the log's value stays as it is,
// so that an undisturbed agent is exactly the recorded vehicle.
double AgentSpeed(double log_speed, double dv) {
  return dv == 0.0 ? log_speed : std::max(0.0, log_speed + dv);
}

// Bounded below by full braking: beyond it IDM's answers all mean the same.
double Bounded(double idm) { return std::max(idm, -9.0); }

}  // namespace

World::Vehicle RecordedTraffic::VehicleOf(const Agent& a) const {
  const Track& t = recording_->tracks[a.track];
  TrackPoint p = LogPoint(t, frame_);
  p.x += a.ds;
  p.vx = AgentSpeed(p.vx, a.dv);
  p.ax += a.da;
  World::Vehicle v;
  v.id = t.vehicle_id;
  v.shape = {t.length, t.width};
  v.state = StateOf(*road_, p);
  return v;
}

std::vector<World::Vehicle> RecordedTraffic::Vehicles() const {
  std::vector<World::Vehicle> out;
  out.reserve(agents_.size());
  for (const Agent& a : agents_) out.push_back(VehicleOf(a));
  return out;
}

void RecordedTraffic::Step(const World& world, const World::Vehicle& ego_next) {
  const std::int32_t next = frame_ + 1;
  // The recorded scene now (the replaced human included): what each agent reacted to in the log.
  std::optional<World> log;
  if (mode_ == AgentMode::kReactive) {
    log.emplace(road_, LogVehicles(*recording_, *road_, frame_, ego_track_, nullptr));
  }
  for (Agent& a : agents_) {
    if (!a.reactive) continue;
    const Track& t = recording_->tracks[a.track];
    const int i = world.IndexOf(t.vehicle_id);
    CheckArgument(i >= 0, "RecordedTraffic::Step",
                  "the world lacks agent " + std::to_string(t.vehicle_id));
    const TrackPoint p = LogPoint(t, frame_);
    const double v = AgentSpeed(p.vx, a.dv);
    const double now = Bounded(IdmOnLeader(params_.idm, world, static_cast<std::size_t>(i), v));
    const int j = log->IndexOf(t.vehicle_id);
    const double then =
        j >= 0 ? Bounded(IdmOnLeader(params_.idm, *log, static_cast<std::size_t>(j), p.vx))
               : Bounded(IdmAcceleration(params_.idm, p.vx, std::numeric_limits<double>::infinity(),
                                         0.0));
    const double recover =
        -params_.speed_gain * a.dv -
        std::clamp(params_.position_gain * a.ds, -params_.max_catch_up, params_.max_catch_up);
    const double da = std::min(0.0, now - then) + recover;
    // No reversing: the deviation cannot take the speed below zero.
    const TrackPoint q = LogPoint(t, next);
    const double dv = std::max(a.dv + da * kDt, -std::max(q.vx, 0.0));
    a.ds += 0.5 * (a.dv + dv) * kDt;
    a.da = (dv - a.dv) / kDt;
    a.dv = dv;
  }
  std::erase_if(agents_, [&](const Agent& a) {
    const Track& t = recording_->tracks[a.track];
    if (t.At(next) != nullptr) return false;
    // Its track has ended: a replayed vehicle leaves; a reactive one once it is where it left.
    return !a.reactive || LogPoint(t, next).x + a.ds >= t.points.back().x - 1.0;
  });
  frame_ = next;
  Enter(next, &ego_next);
}

// ---------------------------------------------------------------------------------------------

void Validate(const RecordedClosedLoopOptions& o) {
  CheckArgument(o.ego == "mpdm" || o.ego == "rule" || o.ego == "human",
                "RecordedClosedLoopOptions::ego",
                "must be mpdm, rule or human, got '" + o.ego + "'");
  CheckNonNegative(o.road_extension, "RecordedClosedLoopOptions::road_extension");
  CheckNonNegative(o.desired_speed, "RecordedClosedLoopOptions::desired_speed");
  CheckPositive(o.planning_deadline, "RecordedClosedLoopOptions::planning_deadline");
  CheckPositive(o.sensing_range, "RecordedClosedLoopOptions::sensing_range");
  CheckPositive(o.hard_brake, "RecordedClosedLoopOptions::hard_brake");
  CheckPositive(o.oracle_horizon_s, "RecordedClosedLoopOptions::oracle_horizon_s");
  CheckNonNegative(o.reactive.speed_gain, "ReactiveAgentParams::speed_gain");
  CheckNonNegative(o.reactive.position_gain, "ReactiveAgentParams::position_gain");
  CheckNonNegative(o.reactive.max_catch_up, "ReactiveAgentParams::max_catch_up");
  Validate(o.reactive.idm);
  Validate(o.planner);
}

double OperatingSpeed(const Recording& rec) {
  std::vector<double> speeds;
  const std::int32_t every = Frames(1.0);
  for (const Track& t : rec.tracks) {
    for (std::size_t k = 0; k < t.points.size(); k += static_cast<std::size_t>(every)) {
      speeds.push_back(t.points[k].vx);
    }
  }
  return Percentile(std::move(speeds), 0.85);
}

double EpisodeDesiredSpeed(const RecordedClosedLoopOptions& o, const Recording& rec,
                           const Track& track) {
  if (o.desired_speed > 0) return o.desired_speed;
  double top_speed = 0;
  for (const TrackPoint& p : track.points) top_speed = std::max(top_speed, p.vx);
  return std::max(OperatingSpeed(rec), top_speed);
}

std::string RecordingLabel(const Recording& rec) {
  std::string name = std::filesystem::path(rec.source).filename().string();
  name = name.substr(0, name.find('.'));
  if (rec.format == RecordingFormat::kHighD) {
    return "highd-" + name.substr(0, name.find('_')) + "/" + std::to_string(rec.driving_direction);
  }
  return name;
}

EpisodeMetrics RunRecordedEpisode(const std::vector<Recording>& recordings,
                                  const std::vector<std::vector<LaneCrossing>>& crossings,
                                  const RecordedEpisode& episode,
                                  const RecordedClosedLoopOptions& o, int index,
                                  const FrameCallback& on_frame) {
  Validate(o);
  CheckArgument(recordings.size() == crossings.size(), "RunRecordedEpisode",
                "one list of crossings per recording");
  CheckArgument(episode.recording < recordings.size(), "RunRecordedEpisode",
                "the episode's recording is not among the recordings");
  const Recording& rec = recordings[episode.recording];
  CheckArgument(episode.track < rec.tracks.size(), "RunRecordedEpisode",
                "the episode's track is not in its recording");
  const Track& track = rec.tracks[episode.track];
  CheckArgument(track.At(episode.from) != nullptr && track.At(episode.to) != nullptr &&
                    episode.from < episode.to,
                "RunRecordedEpisode", "the episode's frames are not inside its track");
  const Road road = rec.road.ExtendedDownstream(o.road_extension);
  double road_end = 0;
  for (const Lane& lane : road.lanes()) road_end = std::max(road_end, lane.s_end);

  const double desired = EpisodeDesiredSpeed(o, rec, track);

  EpisodeMetrics m;
  m.scenario = RecordingLabel(rec);
  m.ego = !o.label.empty()  ? o.label
          : o.ego != "mpdm" ? o.ego
                            : "mpdm-" + std::filesystem::path(o.predictor).stem().string();
  m.episode = index;
  m.ego_id = track.vehicle_id;

  const auto frame = std::make_shared<std::int32_t>(episode.from);
  std::unique_ptr<Driver> driver;
  PlannerEgoDriver* planner_ego = nullptr;
  std::shared_ptr<const PlanningStats> stats;
  if (o.ego == "rule") {
    driver = MakeRuleEgo(desired);
  } else if (o.ego == "mpdm") {
    std::unique_ptr<BehaviorPredictor> predictor =
        o.predictor == "oracle"
            ? MakeOraclePredictor(rec, crossings[episode.recording], frame, o.oracle_horizon_s)
            : LoadBehaviorPredictor(o.predictor);
    auto ego = std::make_unique<PlannerEgoDriver>(
        std::make_unique<MpdmPlanner>(o.planner, std::move(predictor)), &road, desired,
        RoutePreference{}, o.planning_deadline, o.sensing_range);
    // The tracker has watched the recorded scene before the takeover.
    for (std::int32_t f = std::max(track.first_frame(), episode.from - (kHistoryFrames - 1));
         f < episode.from; ++f) {
      std::size_t self = 0;
      const World seen(&road, LogVehicles(rec, road, f, episode.track, &self));
      ego->Observe(seen, self, static_cast<double>(f - episode.from) * kDt);
    }
    planner_ego = ego.get();
    stats = ego->stats();
    driver = std::move(ego);
  }

  RecordedTraffic traffic(rec, &road, o.agents, o.reactive, episode.track, episode.from);
  World::Vehicle ego;
  ego.id = track.vehicle_id;
  ego.shape = {track.length, track.width};
  ego.state = StateOf(road, *track.At(episode.from));
  const auto scene = [&]() {
    std::vector<World::Vehicle> vehicles = traffic.Vehicles();
    vehicles.push_back(ego);
    return World(&road, std::move(vehicles));
  };
  World world = scene();
  CollisionTracker collisions;
  collisions.Update(world);  // contacts already there at the takeover are not the ego's doing
  EgoMetricsRecorder recorder(ego.id, o.hard_brake, world);
  for (std::int32_t f = episode.from; f < episode.to; ++f) {
    *frame = f;
    const std::size_t self = world.size() - 1;
    const double t = static_cast<double>(f - episode.from) * kDt;
    if (driver) {
      const World::Vehicle& e = world.vehicle(self);
      ego.state = StepVehicle(e.state, driver->Act(world, self, t), e.limits, kDt);
    } else {
      ego.state = StateOf(road, *track.At(f + 1));
    }
    traffic.Step(world, ego);
    world = scene();
    if (world.vehicle(world.size() - 1).pose.s > road_end) break;  // past the extension
    recorder.Observe(world, collisions.Update(world));
    if (on_frame) {
      on_frame({t + kDt, &world, world.size() - 1,
                planner_ego != nullptr ? planner_ego->last_decision() : nullptr});
    }
  }
  recorder.Finish(m);
  if (stats) AddPlanningStats(*stats, m);
  SetReference(m, track.At(episode.to)->x - track.At(episode.from)->x);
  return m;
}

}  // namespace mpdm
