#include "demo_render.h"

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

namespace mpdm::cli {
namespace {

Road TinyRoad() {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.lane_width = 3.6;
  spec.length = 300;
  return Road::FromSpec(spec);
}

// A 3-lane, 300 m road with two recorded vehicles: 10 (frames 100-199, lane 2, crosses into
// lane 1 at frame 150) and 20 (frames 120-140, lane 3).
Recording TinyRecording() {
  Recording rec;
  rec.source = "tiny";
  rec.location = "tiny";
  rec.road = TinyRoad();
  const auto track = [&](std::int64_t id, int first, int last, int lane) {
    Track t;
    t.vehicle_id = id;
    t.length = 4.0 + static_cast<double>(id) / 10;
    t.width = 1.8;
    const double y = rec.road.lane(lane).centre_offset(0);
    for (int f = first; f <= last; ++f) {
      TrackPoint p;
      p.frame = f;
      p.x = 10.0 + 1.0 * (f - first);  // 10 m/s
      p.y = y;
      p.vx = 10;
      p.lane_id = lane;
      t.points.push_back(p);
    }
    return t;
  };
  rec.tracks = {track(10, 100, 199, 2), track(20, 120, 140, 3)};
  rec.first_frame = 100;
  rec.last_frame = 199;
  return rec;
}

std::vector<LaneCrossing> TinyCrossings() {
  return {{.track = 0, .frame = 150, .from_lane = 2, .to_lane = 1}};
}

TEST(RecordedReplay, LaneChangeTagsLeadUpToTheCrossingAndHoldBriefly) {
  const Recording rec = TinyRecording();
  const RecordedReplay replay(rec, TinyCrossings());
  EXPECT_EQ(replay.LaneChangeTag(0, 105), std::nullopt);  // 4.5 s ahead: beyond the lead
  EXPECT_EQ(replay.LaneChangeTag(0, 110), "LCL in 4.0 s");
  EXPECT_EQ(replay.LaneChangeTag(0, 127), "LCL in 2.3 s");
  EXPECT_EQ(replay.LaneChangeTag(0, 150), "LCL now");
  EXPECT_EQ(replay.LaneChangeTag(0, 150 + RecordedReplay::kNowFrames - 1), "LCL now");
  EXPECT_EQ(replay.LaneChangeTag(0, 150 + RecordedReplay::kNowFrames), std::nullopt);
  EXPECT_EQ(replay.LaneChangeTag(1, 130), std::nullopt);  // never changes lanes
}

TEST(RecordedReplay, PicksTheEgo) {
  const Recording rec = TinyRecording();
  const RecordedReplay replay(rec, TinyCrossings());
  EXPECT_EQ(replay.DefaultEgoTrack(), 0u);
  EXPECT_EQ(replay.FindTrack(20), 1u);
  EXPECT_EQ(replay.FindTrack(99), std::nullopt);
  EXPECT_EQ(RecordedReplay(rec, {}).DefaultEgoTrack(), std::nullopt);

  // A longer-present lane changer that drives alone (200 m ahead of everyone) loses to the one
  // with company.
  Recording more = rec;
  Track lonely = rec.tracks[0];
  lonely.vehicle_id = 30;
  for (TrackPoint& p : lonely.points) p.x += 200;
  lonely.points.push_back(lonely.points.back());
  lonely.points.back().frame += 1;
  more.tracks.push_back(lonely);
  std::vector<LaneCrossing> crossings = TinyCrossings();
  crossings.push_back({.track = 2, .frame = 150, .from_lane = 2, .to_lane = 1});
  EXPECT_EQ(RecordedReplay(more, crossings).DefaultEgoTrack(), 0u);
}

TEST(LaneLines, EdgesSolidDividersDashedEachOnce) {
  const Road road = TinyRoad();
  const std::vector<viz::LaneLine> lines = LaneLines(road, 20, 100);
  ASSERT_EQ(lines.size(), 4u);
  int solid = 0, dashed = 0;
  for (const viz::LaneLine& l : lines) {
    (l.style == viz::LineStyle::kSolid ? solid : dashed)++;
    ASSERT_GE(l.points.size(), 2u);
    // Starts on the dash grid so that the dashes stay put on the road as the camera moves.
    EXPECT_NEAR(std::fmod(l.points.front().x(), 12.0), 0.0, 1e-9);
    EXPECT_LE(l.points.back().x(), 100.0 + 1e-9);
  }
  EXPECT_EQ(solid, 2);
  EXPECT_EQ(dashed, 2);
}

TEST(DemoScene, BehavioursMatchedById) {
  DemoScene scene;
  scene.Add(7, {});
  scene.Add(8, {});
  const std::vector<BehaviorLikelihood> p = {{.id = 8, .p = {0.2, 0.7, 0.1}}};
  scene.SetBehaviors(p);
  EXPECT_FALSE(scene.frame.vehicles[0].behavior.has_value());
  ASSERT_TRUE(scene.frame.vehicles[1].behavior.has_value());
  EXPECT_DOUBLE_EQ((*scene.frame.vehicles[1].behavior)[1], 0.7);
}

TEST(DemoScene, DecisionGivesPlanAlternativesAndArrows) {
  Decision d;
  d.policy = {LateralIntent::kLeft, SpeedVariant::kKeep};
  d.trajectory = {{.t = 0, .x = 0, .y = 0}, {.t = 1, .x = 20, .y = 1}};
  PolicyEvaluation chosen;
  chosen.policy = d.policy;
  chosen.trajectory = d.trajectory;
  PolicyEvaluation other;
  other.trajectory = {{.t = 0, .x = 0, .y = 0}, {.t = 1, .x = 25, .y = 0}};
  d.evaluations = {other, chosen};
  d.predictions = {{.id = 3, .p = {0.5, 0.0, 0.5}}};
  DemoScene scene;
  scene.Add(3, {});
  AddDecision(d, scene);
  EXPECT_EQ(scene.frame.ego_plan.size(), 2u);
  ASSERT_EQ(scene.frame.alternatives.size(), 1u);
  EXPECT_DOUBLE_EQ(scene.frame.alternatives[0][1].x(), 25.0);
  EXPECT_TRUE(scene.frame.vehicles[0].behavior.has_value());
  const std::vector<std::string> info = InfoLines(1.0, 20, 29, &d);
  EXPECT_NE(info[2].find("LCL-keep"), std::string::npos);
  EXPECT_EQ(info.back(), "fallback  no");
}

TEST(Timeline, FigureHasTwoPanelsAndRenders) {
  Timeline timeline;
  EXPECT_TRUE(timeline.empty());
  Decision d;
  d.target_lane = 2;
  PolicyEvaluation e;
  e.score = 0.5;
  d.evaluations = {e};
  for (int k = 0; k < 20; ++k) timeline.Add(0.1 * k, 20 + 0.1 * k, k == 0 ? nullptr : &d);
  const viz::Figure fig = timeline.ToFigure("t", 29);
  ASSERT_EQ(fig.panels.size(), 2u);
  // Every policy and the fallback in the key; only LK-keep has markers (the first sample has no
  // decision; one marker every 5 samples).
  ASSERT_EQ(fig.panels[0].scatters.size(), AllEgoPolicies().size() + 1);
  EXPECT_EQ(fig.panels[0].scatters[0].x.size(), 3u);  // samples 5, 10, 15
  EXPECT_TRUE(fig.panels[0].scatters[1].x.empty());
  viz::PlotStats stats;
  const viz::Image img = fig.Render(&stats);
  EXPECT_GT(stats.drawn_points, 0);
  EXPECT_EQ(img.width(), fig.width);
  EXPECT_NO_THROW(Timeline().ToFigure("empty", 29).Render());
}

TEST(DemoWriter, WritesGifAndEveryNthFrame) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("demo_writer_test_" + std::to_string(::getpid()));
  const Road road = TinyRoad();
  {
    DemoWriter writer(
        {.dir = dir.string(), .png_every = 4, .gif_every = 2, .width_px = 300, .height_px = 120});
    for (long step = 0; step < 9; ++step) {
      DemoScene scene;
      scene.road = &road;
      scene.focus = {50.0 + step, road.lane(2).centre_offset(0)};
      scene.focus_s = scene.focus.x();
      scene.frame.lane_lines = LaneLines(road, 0, 200);
      scene.Add(1, {.x = scene.focus.x(), .y = scene.focus.y(), .role = viz::VehicleRole::kEgo});
      if (writer.Wants(step)) writer.Add(step, scene);
    }
    writer.Close();
    EXPECT_EQ(writer.gif_frames(), 5);    // steps 0, 2, 4, 6, 8
    EXPECT_EQ(writer.pngs().size(), 3u);  // 0, 4, 8
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "demo.gif"));
  EXPECT_TRUE(std::filesystem::exists(dir / "frames" / "frame_0008.png"));
  std::filesystem::remove_all(dir);
}

TEST(Summary, Json) {
  EpisodeMetrics m;
  m.planning_ms = {1, 2, 3};
  const nlohmann::json j = SummaryJson(m, {{"demo", "run"}});
  EXPECT_EQ(j.at("demo"), "run");
  EXPECT_FALSE(j.contains("planning_ms"));
  EXPECT_NEAR(j.at("planning_ms_p99").get<double>(), 2.98, 1e-9);
}

}  // namespace
}  // namespace mpdm::cli
