#include "mpdm/traffic/highd_recording.h"

#include <cmath>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

// `vehicles` cars of 4.5 x 1.8 m at 30 m/s on lane 2's centre (d = -1.5 lane widths), on 10 Hz
// frames 1..frames, car i starting at s = start + 50 i, as the generator writes them (NGSIM
// units).
GeneratedTraffic Cruising(const ScenarioSpec& scenario, int vehicles, int frames,
                          double start = 300.0) {
  GeneratedTraffic g;
  for (int id = 1; id <= vehicles; ++id) {
    for (int f = 1; f <= frames; ++f) {
      NgsimRow r;
      r.vehicle_id = id;
      r.frame_id = f;
      r.length = 4.5 * kMetersToFeet;
      r.width = 1.8 * kMetersToFeet;
      r.vehicle_class = id == 2 ? 3 : 2;
      r.lane_id = 2;
      const double s = start + 50.0 * id + 30.0 * (f - 1) * kFrameSeconds;
      r.local_y = (s + 2.25) * kMetersToFeet;
      r.local_x = 1.5 * scenario.road.lane_width * kMetersToFeet;
      g.table.rows.push_back(r);
    }
  }
  return g;
}

TEST(RecordAsHighDTest, WritesTheReleasesGeometryAtFiveHertzFromOddFramesWithNeighbours) {
  const ScenarioSpec scenario = MakeScenario("highd-free");
  DriverPopulation exact;
  exact.velocity_error_longitudinal_mps = exact.velocity_error_lateral_mps = 0;
  const HighDTable t = RecordAsHighD(Cruising(scenario, 2, 11), scenario, exact, 1);
  const double w = scenario.road.lane_width;
  EXPECT_EQ(t.meta.frame_rate, 5.0);
  EXPECT_EQ(t.meta.location_id, kGeneratedHighDLocationId);
  ASSERT_EQ(t.meta.lower_lane_markings.size(), 4u);
  EXPECT_NEAR(t.meta.lower_lane_markings[3], kMedianMarkingY + 3 * w,
              0.0051);  // half the release grid
  EXPECT_TRUE(t.meta.upper_lane_markings.empty());
  ASSERT_EQ(t.tracks_meta.size(), 2u);
  EXPECT_FALSE(t.tracks_meta[0].truck);
  EXPECT_TRUE(t.tracks_meta[1].truck);
  // Frames 3, 5, 7, 9 (1 and 11 lack a neighbour) are file frames 2..5.
  EXPECT_EQ(t.tracks_meta[0].initial_frame, 2);
  EXPECT_EQ(t.tracks_meta[0].final_frame, 5);
  ASSERT_EQ(t.rows.size(), 8u);
  for (const HighDTrackRow& r : t.rows) {
    const double time = (2 * r.frame - 2) * kFrameSeconds;  // of 10 Hz frame 2 frame - 1
    // x from where the drone's view begins (s = 300 m); 0.0051: half the release grid.
    EXPECT_NEAR(r.x, 50.0 * static_cast<double>(r.id) + 30.0 * time - 2.25, 0.0051);
    EXPECT_NEAR(r.y, kMedianMarkingY + 1.5 * w - 0.9, 0.0051);
    EXPECT_EQ(r.width, 4.5);
    EXPECT_EQ(r.height, 1.8);
    EXPECT_EQ(r.vx, 30.0);
    EXPECT_EQ(r.vy, 0.0);
    EXPECT_EQ(r.ax, 0.0);
    EXPECT_EQ(r.lane_id, 2);
  }
  EXPECT_EQ(t.meta.num_vehicles, 2);
  EXPECT_EQ(t.meta.num_trucks, 1);
}

TEST(RecordAsHighDTest, OnlyTheObservedStretchIsRecorded) {
  // highd-free simulates 870 m and the drone sees s 300-720: a car driving from s 250 at 30 m/s
  // is recorded from where its centre enters the view until it leaves it.
  const ScenarioSpec scenario = MakeScenario("highd-free");
  ASSERT_EQ(scenario.observed_s_begin, 300.0);
  ASSERT_EQ(scenario.observed_s_end, 720.0);
  const HighDTable t =
      RecordAsHighD(Cruising(scenario, 1, 181, 200.0), scenario, DriverPopulation{}, 1);
  ASSERT_FALSE(t.rows.empty());
  // Centre s = 250 + 3 (f - 1) on 10 Hz frame f: in view for f in [17.67, 157.67], so the odd
  // frames 19..157, file frames 10..79.
  EXPECT_EQ(t.rows.front().frame, 10);
  EXPECT_EQ(t.rows.back().frame, 79);
  EXPECT_NEAR(t.rows.front().x, 250.0 + 3.0 * 18 - 300.0 - 2.25, 0.0051);
  EXPECT_EQ(t.rows.size(), 70u);
}

TEST(RecordAsHighDTest, VelocitiesCarryThePopulationsAutoregressiveError) {
  // Every car in view all the time: the road long and seen whole.
  ScenarioSpec scenario = MakeScenario("highd-free");
  scenario.road.length = 20000.0;
  scenario.observed_s_begin = scenario.observed_s_end = 0.0;
  DriverPopulation p;
  p.velocity_error_longitudinal_mps = 0.08;
  p.velocity_error_longitudinal_correlation = 0.35;
  p.velocity_error_lateral_mps = 0.03;
  p.velocity_error_lateral_correlation = 0.8;
  const HighDTable t = RecordAsHighD(Cruising(scenario, 200, 401), scenario, p, 7);
  // Errors about the true 30 m/s and 0, with the rounding's 0.01^2 / 12 removed.
  double sx = 0, sy = 0, cx = 0, cy = 0;
  std::size_t n = 0, pairs = 0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const double ex = t.rows[i].vx - 30.0, ey = t.rows[i].vy;
    sx += ex * ex;
    sy += ey * ey;
    ++n;
    if (i > 0 && t.rows[i - 1].id == t.rows[i].id) {
      cx += ex * (t.rows[i - 1].vx - 30.0);
      cy += ey * t.rows[i - 1].vy;
      ++pairs;
    }
  }
  const double vx = sx / n - 1e-4 / 12, vy = sy / n - 1e-4 / 12;
  EXPECT_NEAR(std::sqrt(vx), 0.08, 0.004);
  EXPECT_NEAR(std::sqrt(vy), 0.03, 0.0015);
  EXPECT_NEAR(cx / pairs / vx, 0.35, 0.04);
  EXPECT_NEAR(cy / pairs / vy, 0.8, 0.04);
  // The same seed records the same error; another seed another.
  const HighDTable again = RecordAsHighD(Cruising(scenario, 200, 401), scenario, p, 7);
  const HighDTable other = RecordAsHighD(Cruising(scenario, 200, 401), scenario, p, 8);
  EXPECT_EQ(again.rows[17].vy, t.rows[17].vy);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < t.rows.size(); ++i) differ += other.rows[i].vx != t.rows[i].vx;
  EXPECT_GT(differ, t.rows.size() / 2);
}

TEST(RecordAsHighDTest, RefusesRoadsTheReleaseCannotHoldAndErrorsThatAreNone) {
  const ScenarioSpec us101 = MakeScenario("us101-free");
  EXPECT_THROW(RecordAsHighD(Cruising(us101, 1, 11), us101, DriverPopulation{}, 1), InputError);
  const ScenarioSpec highd = MakeScenario("highd-free");
  DriverPopulation p;
  p.velocity_error_lateral_correlation = 1.0;  // a random walk, not a tracking error
  EXPECT_THROW(RecordAsHighD(Cruising(highd, 1, 11), highd, p, 1), std::invalid_argument);
  p.velocity_error_lateral_correlation = 0;
  p.velocity_error_longitudinal_mps = std::nan("");
  EXPECT_THROW(RecordAsHighD(Cruising(highd, 1, 11), highd, p, 1), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
