#include "mpdm/closed_loop/recorded_closed_loop.h"

#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "mpdm/closed_loop/oracle_predictor.h"
#include "mpdm/forward_sim/recorded_state.h"
#include "mpdm/prediction/batch.h"

namespace mpdm {
namespace {

// A hand-built highD-like recording on two straight lanes, 15 s at 10 Hz:
//   A (1)  lane 2, x = 50 m at frame 0, 25 m/s: the ego of the cut-in episode;
//   C (3)  lane 1, 20 m (bumper to bumper) ahead of A, 25 m/s; moves into lane 2 over frames
//          35..65, its centre crossing the dividing line at frame 50: a cut-in in front of A;
//   F (2)  lane 2, 25.5 m behind A, 25 m/s: A's follower;
//   B (4)  lane 1 far ahead, only 5 s long: too short to be an ego.
constexpr int kFrames = 150;
constexpr double kSpeed = 25.0;
constexpr double kLength = 4.5;

struct Scene {
  Recording rec;
  std::vector<LaneCrossing> crossings;
};

Track StraightTrack(const Road& road, std::int64_t id, int lane, double x0, int frames) {
  Track t;
  t.vehicle_id = id;
  t.length = kLength;
  t.width = 1.8;
  const double d = road.lane(lane).centre_offset(0.0);
  for (int f = 0; f < frames; ++f) {
    t.points.push_back(
        {.frame = f, .x = x0 + kSpeed * f * 0.1, .y = d, .vx = kSpeed, .lane_id = lane});
  }
  return t;
}

Scene CutInScene() {
  Scene s;
  s.rec.format = RecordingFormat::kHighD;
  s.rec.driving_direction = 1;
  s.rec.source = "/data/highd/07_tracks.csv";
  s.rec.location = "highd-9";
  SyntheticRoadSpec spec;
  spec.main_lanes = 2;
  spec.length = 600.0;
  s.rec.road = Road::FromSpec(spec);
  const Road& road = s.rec.road;
  s.rec.tracks.push_back(StraightTrack(road, 1, 2, 50.0, kFrames));
  s.rec.tracks.push_back(StraightTrack(road, 2, 2, 50.0 - kLength - 25.5, kFrames));
  Track c = StraightTrack(road, 3, 1, 50.0 + kLength + 20.0, kFrames);
  const double d1 = road.lane(1).centre_offset(0.0), d2 = road.lane(2).centre_offset(0.0);
  for (TrackPoint& p : c.points) {
    const double u = std::clamp((p.frame - 35) / 30.0, 0.0, 1.0);
    const double shape = u * u * (3 - 2 * u);  // smoothstep: the crossing (shape 0.5) at 50
    p.y = d1 + (d2 - d1) * shape;
    p.vy = (d2 - d1) * 6 * u * (1 - u) / 3.0;  // d shape/dt, 30 frames = 3 s
    p.lane_id = p.frame < 50 ? 1 : 2;
  }
  s.rec.tracks.push_back(c);
  s.rec.tracks.push_back(StraightTrack(road, 4, 1, 300.0, 50));
  s.rec.first_frame = 0;
  s.rec.last_frame = kFrames - 1;
  s.crossings = {{.track = 2, .frame = 50, .from_lane = 1, .to_lane = 2}};
  return s;
}

TEST(RecordedEpisodesTest, AllTakesLongMainLaneTracksAndCutInTheOnesCutInFront) {
  const Scene s = CutInScene();
  const std::vector<Recording> recs = {s.rec};
  const std::vector<std::vector<LaneCrossing>> cx = {s.crossings};
  const std::vector<RecordedEpisode> all = FindRecordedEpisodes(recs, cx);
  ASSERT_EQ(all.size(), 3u);  // A, F, C in track order; B lasts 5 s
  EXPECT_EQ(all[0].ego_id, 1);
  EXPECT_EQ(all[1].ego_id, 2);
  EXPECT_EQ(all[2].ego_id, 3);
  EXPECT_EQ(all[0].from, 20);  // after 2 s
  EXPECT_EQ(all[0].to, kFrames - 1);
  EXPECT_EQ(all[0].cut_in_id, 0);

  // C crosses 20 m ahead of A (in lane 2 then); 50 m ahead of F: too far.
  const std::vector<RecordedEpisode> cut =
      FindRecordedEpisodes(recs, cx, {.set = EpisodeSet::kCutIn});
  ASSERT_EQ(cut.size(), 1u);
  EXPECT_EQ(cut[0].ego_id, 1);
  EXPECT_EQ(cut[0].cut_in_id, 3);
  EXPECT_EQ(cut[0].cut_in_frame, 50);
  // ... unless the cut-in has to come later after the takeover than it does (frame 50 is 3 s
  // after it).
  EXPECT_TRUE(
      FindRecordedEpisodes(recs, cx, {.set = EpisodeSet::kCutIn, .cut_in_after_s = 3.5}).empty());
  EXPECT_EQ(
      FindRecordedEpisodes(recs, cx, {.set = EpisodeSet::kCutIn, .cut_in_gap_m = 60.0}).size(),
      2u);  // F too
  EXPECT_THROW(FindRecordedEpisodes(recs, {}), std::invalid_argument);
}

TEST(RecordedClosedLoopTest, ReactiveAgentsReproduceTheLogAroundTheHuman) {
  const Scene s = CutInScene();
  const std::vector<Recording> recs = {s.rec};
  const std::vector<std::vector<LaneCrossing>> cx = {s.crossings};
  const RecordedEpisode e = FindRecordedEpisodes(recs, cx).at(0);
  RecordedClosedLoopOptions o;
  o.ego = "human";
  double worst = 0;
  int frames = 0;
  const EpisodeMetrics m = RunRecordedEpisode(recs, cx, e, o, 7, [&](const ClosedLoopFrame& f) {
    ++frames;
    const std::int32_t frame = e.from + static_cast<std::int32_t>(std::lround(f.t / 0.1));
    for (const World::Vehicle& v : f.world->vehicles()) {
      for (const Track& t : s.rec.tracks) {
        if (t.vehicle_id != v.id) continue;
        ASSERT_NE(t.At(frame), nullptr) << "vehicle " << v.id << " frame " << frame;
        worst = std::max(
            {worst, std::abs(v.state.x - t.At(frame)->x), std::abs(v.state.y - t.At(frame)->y)});
      }
    }
  });
  EXPECT_EQ(frames, e.to - e.from);
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(m.scenario, "highd-07/1");
  EXPECT_EQ(m.ego, "human");
  EXPECT_EQ(m.episode, 7);
  EXPECT_EQ(m.collisions, 0);
  EXPECT_NEAR(m.progress_ratio, 1.0, 1e-12);
  EXPECT_NEAR(m.mean_speed, kSpeed, 1e-9);
  EXPECT_NEAR(m.score, 1.0, 1e-12);
}

TEST(RecordedClosedLoopTest, ReactiveFollowersBrakeForASlowEgoWhereReplayedOnesRunIntoIt) {
  const Scene s = CutInScene();
  const std::vector<Recording> recs = {s.rec};
  const std::vector<std::vector<LaneCrossing>> cx = {s.crossings};
  const RecordedEpisode e = FindRecordedEpisodes(recs, cx).at(0);  // A, F 25.5 m behind
  RecordedClosedLoopOptions o;
  o.ego = "rule";
  o.desired_speed = 12.0;  // the ego slows down from 25 m/s
  o.agents = AgentMode::kLog;
  const EpisodeMetrics log = RunRecordedEpisode(recs, cx, e, o, 0);
  EXPECT_GE(log.collisions, 1);  // F keeps 25 m/s into the ego's back
  EXPECT_EQ(log.at_fault_collisions, 0);
  EXPECT_LT(log.progress_ratio, 0.8);
  o.agents = AgentMode::kReactive;
  double follower_min_speed = kSpeed;
  const EpisodeMetrics reactive =
      RunRecordedEpisode(recs, cx, e, o, 0, [&](const ClosedLoopFrame& f) {
        const int i = f.world->IndexOf(2);
        if (i >= 0) {
          follower_min_speed = std::min(follower_min_speed,
                                        f.world->vehicle(static_cast<std::size_t>(i)).state.speed);
        }
      });
  EXPECT_EQ(reactive.collisions, 0);
  EXPECT_LT(follower_min_speed, 20.0);      // F slowed down behind the ego (from 25 m/s)
  EXPECT_LT(reactive.progress_ratio, 0.8);  // the ego still slowed down
}

TEST(RecordedTrafficTest, AVehicleAppearingOnTheEgoWaitsUntilItIsClear) {
  // X's track begins mid-section at frame 1, x = 100 m in lane 2 (it became visible there).
  Scene s = CutInScene();
  Track x = StraightTrack(s.rec.road, 9, 2, 100.0 - kSpeed * 0.1, 20);
  x.points.erase(x.points.begin());  // frames 1..19
  s.rec.tracks.push_back(x);
  const std::size_t ego_track = 0;  // A
  RecordedTraffic traffic(s.rec, &s.rec.road, AgentMode::kReactive, {}, ego_track, 0);
  const auto has = [&](std::int64_t id) {
    for (const World::Vehicle& v : traffic.Vehicles()) {
      if (v.id == id) return true;
    }
    return false;
  };
  // An ego that is not where A was: on X's spot at frame 1, 30 m behind it from frame 2 on.
  World::Vehicle ego;
  ego.id = 1;
  ego.state = StateOf(s.rec.road, x.points[0]);
  const auto world_with = [&](const World::Vehicle& e) {
    std::vector<World::Vehicle> v = traffic.Vehicles();
    v.push_back(e);
    return World(&s.rec.road, std::move(v));
  };
  traffic.Step(world_with(ego), ego);
  EXPECT_EQ(traffic.frame(), 1);
  EXPECT_FALSE(has(9));
  World::Vehicle behind = ego;
  behind.state.x = x.points[1].x - 30.0;
  traffic.Step(world_with(ego), behind);
  ASSERT_TRUE(has(9));
  for (const World::Vehicle& v : traffic.Vehicles()) {
    if (v.id == 9) {
      EXPECT_DOUBLE_EQ(v.state.x, x.points[1].x);  // where the log has it then
    }
  }
}

TEST(RecordedClosedLoopTest, MpdmWithTheOracleKnowsTheCutInBeforeItHappens) {
  const Scene s = CutInScene();
  const std::vector<Recording> recs = {s.rec};
  const std::vector<std::vector<LaneCrossing>> cx = {s.crossings};
  const RecordedEpisode e = FindRecordedEpisodes(recs, cx, {.set = EpisodeSet::kCutIn}).at(0);
  RecordedClosedLoopOptions o;
  o.predictor = "oracle";
  o.planner.max_scenarios = 4;
  std::map<long, double> p_right;  // frame -> the oracle's P(LCR) of C
  int cycles = 0;
  const EpisodeMetrics m = RunRecordedEpisode(recs, cx, e, o, 0, [&](const ClosedLoopFrame& f) {
    ASSERT_NE(f.decision, nullptr);
    ++cycles;
    // The decision was made at the previous frame.
    const long frame = e.from + std::lround(f.t / 0.1) - 1;
    for (const BehaviorLikelihood& l : f.decision->predictions) {
      if (l.id == 3) p_right[frame] = l.p[static_cast<std::size_t>(Behavior::kRight)];
    }
  });
  EXPECT_EQ(m.ego, "mpdm-oracle");
  EXPECT_EQ(m.cycles, cycles);
  // Lane 1 is left of lane 2, so C's move is LCR: certain from the takeover (30 frames, within
  // the 4 s horizon, before the crossing) until the crossing, LK after it.
  ASSERT_FALSE(p_right.empty());
  for (const auto& [frame, p] : p_right) EXPECT_EQ(p, frame < 50 ? 1.0 : 0.0) << frame;
  EXPECT_EQ(m.at_fault_collisions, 0);
  EXPECT_NEAR(m.reference_distance_m, kSpeed * (e.to - e.from) * 0.1, 1e-9);
}

TEST(OraclePredictorTest, GivesTheNextRecordedCrossingWithinTheHorizon) {
  const Scene s = CutInScene();
  auto frame = std::make_shared<std::int32_t>(0);
  std::unique_ptr<BehaviorPredictor> oracle = MakeOraclePredictor(s.rec, s.crossings, frame, 4.0);
  EXPECT_EQ(oracle->name(), "oracle");
  const Road& road = s.rec.road;
  const auto history = [&](std::int64_t id, std::int32_t f) {
    for (const Track& t : s.rec.tracks) {
      if (t.vehicle_id != id) continue;
      const TrackPoint& p = *t.At(f);
      return VehicleHistory{id, kLength, {Observe(road, p.x, p.y, p.vx, p.vy, 0.0)}};
    }
    return VehicleHistory{
        id, kLength, {Observe(road, 100.0, road.lane(1).centre_offset(0), 25, 0, 0)}};
  };
  const auto p_of = [&](std::int64_t id, std::int32_t f) {
    *frame = f;
    const std::vector<VehicleHistory> h = {history(id, f)};
    return oracle->Predict(road, h).at(0).p;
  };
  const std::array<double, 3> lk{1, 0, 0}, right{0, 0, 1};
  // C crosses from lane 1 into lane 2 (right in highD's numbering) at frame 50.
  EXPECT_EQ(p_of(3, 5), lk);      // 4.5 s ahead: beyond the horizon
  EXPECT_EQ(p_of(3, 10), right);  // 4.0 s ahead
  EXPECT_EQ(p_of(3, 49), right);
  EXPECT_EQ(p_of(3, 50), lk);   // crossed: keeping its new lane
  EXPECT_EQ(p_of(1, 20), lk);   // A never changes lanes
  EXPECT_EQ(p_of(99, 20), lk);  // not in the recording (the ego of a closed loop)
  // A recorded change towards a lane that does not exist where the vehicle is: LK.
  std::unique_ptr<BehaviorPredictor> wrong = MakeOraclePredictor(
      s.rec, {{.track = 0, .frame = 60, .from_lane = 2, .to_lane = 3}}, frame, 4.0);
  *frame = 40;
  const std::vector<VehicleHistory> a = {history(1, 40)};
  EXPECT_EQ(wrong->Predict(road, a).at(0).p, lk);
  EXPECT_THROW(MakeOraclePredictor(s.rec, {}, nullptr, 4.0), std::invalid_argument);
  EXPECT_THROW(MakeOraclePredictor(s.rec, {}, frame, 0.0), std::invalid_argument);
}

// The recorder's time below the TTC bound and outside the comfort bounds, on hand-built scenes
// 0.1 s apart: the ego at 20 m/s behind a leader at 10 m/s.
TEST(EgoMetricsRecorderTest, CountsTimeBelowTheTtcBoundAndOutsideTheComfortBounds) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 2;
  const Road road = Road::FromSpec(spec);
  const double d = road.lane(1).centre_offset(0);
  const auto scene = [&](double gap, double accel, double curvature) {
    World::Vehicle ego, lead;
    ego.id = 1;
    ego.state = {.x = 100, .y = d, .speed = 20, .accel = accel, .curvature = curvature};
    lead.id = 2;
    lead.state = {.x = 100 + 4.5 + gap, .y = d, .speed = 10};
    return World(&road, {ego, lead});
  };
  EgoMetricsRecorder r(1, 3.0, scene(50, 0, 0));
  r.Observe(scene(50, 0, 0), {});     // TTC 5 s, comfortable
  r.Observe(scene(9, -5.0, 0), {});   // TTC 0.9 s < 0.95; braking beyond -4.05
  r.Observe(scene(9.6, 2.5, 0), {});  // TTC 0.96 s; accelerating beyond 2.40
  // Lateral: v^2 kappa = 400 * 0.013 = 5.2 > 4.89 m/s^2.
  r.Observe(scene(20, 0, 0.013), {});
  r.Observe(scene(20, 0, 0.012), {});  // 4.8: within
  EpisodeMetrics m;
  r.Finish(m);
  EXPECT_NEAR(m.duration_s, 0.5, 1e-12);
  EXPECT_NEAR(m.ttc_below_s, 0.1, 1e-12);
  EXPECT_NEAR(m.uncomfortable_s, 0.3, 1e-12);
  EXPECT_EQ(m.ego_hard_brakes, 1);
  EXPECT_DOUBLE_EQ(m.score, 0.0);  // both terms lost, and there is no progress term
  EXPECT_TRUE(std::isnan(m.progress_ratio));
}

TEST(EpisodeScoreTest, NuplanStyleMultipliersAndWeightedTerms) {
  EpisodeMetrics m;
  m.duration_s = 10;
  EXPECT_DOUBLE_EQ(EpisodeScore(m), 1.0);  // no reference: TTC and comfort only
  m.ttc_below_s = 0.1;
  EXPECT_DOUBLE_EQ(EpisodeScore(m), 2.0 / 7.0);
  m.ttc_below_s = 0;
  m.distance_m = 150;
  SetReference(m, 300);
  EXPECT_DOUBLE_EQ(m.progress_ratio, 0.5);
  EXPECT_DOUBLE_EQ(m.score, (5 + 5 * 0.5 + 2) / 12.0);
  m.uncomfortable_s = 0.2;
  EXPECT_DOUBLE_EQ(EpisodeScore(m), (5 + 5 * 0.5) / 12.0);
  SetReference(m, 100);  // faster than the human: progress counts at most 1
  EXPECT_DOUBLE_EQ(EpisodeScore(m), 10.0 / 12.0);
  SetReference(m, 1000);  // not making progress (ratio 0.15 < 0.2)
  EXPECT_DOUBLE_EQ(m.score, 0.0);
  SetReference(m, 0);  // no usable reference
  EXPECT_TRUE(std::isnan(m.progress_ratio));
  m.at_fault_collisions = 1;
  EXPECT_DOUBLE_EQ(EpisodeScore(m), 0.0);
}

TEST(RecordedClosedLoopTest, NamesAndOptionsAreChecked) {
  const Scene s = CutInScene();
  EXPECT_EQ(RecordingLabel(s.rec), "highd-07/1");
  Recording ngsim;
  ngsim.source = "data/us101_0750am-0805am.csv.gz";
  EXPECT_EQ(RecordingLabel(ngsim), "us101_0750am-0805am");
  EXPECT_DOUBLE_EQ(OperatingSpeed(s.rec), kSpeed);
  EXPECT_EQ(ParseAgentMode("log"), AgentMode::kLog);
  EXPECT_EQ(ParseAgentMode("reactive"), AgentMode::kReactive);
  EXPECT_FALSE(ParseAgentMode("smart"));
  EXPECT_EQ(ParseEpisodeSet("cut-in"), EpisodeSet::kCutIn);
  EXPECT_FALSE(ParseEpisodeSet("cutin"));
  RecordedClosedLoopOptions o;
  o.ego = "robot";
  EXPECT_THROW(Validate(o), std::invalid_argument);
  o = {};
  o.reactive.idm.T = -1;
  EXPECT_THROW(Validate(o), std::invalid_argument);
  const std::vector<Recording> recs = {s.rec};
  const std::vector<std::vector<LaneCrossing>> cx = {s.crossings};
  RecordedEpisode bad{.recording = 0, .track = 0, .ego_id = 1, .from = 20, .to = 400};
  EXPECT_THROW(RunRecordedEpisode(recs, cx, bad, {}, 0), std::invalid_argument);
  bad = {.recording = 3};
  EXPECT_THROW(RunRecordedEpisode(recs, cx, bad, {}, 0), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
