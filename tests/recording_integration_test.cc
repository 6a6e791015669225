// The real NGSIM pieces and highD recordings in MPDM_DATA_DIR: counts as their SOURCE.md files
// state them.
#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "mpdm/common/recording.h"
#include "test_data.h"

namespace mpdm {
namespace {

struct Expected {
  const char* file;
  std::size_t rows, vehicles, frames;
  int lc_left, lc_right;  // SOURCE.md's estimate from Local_X (12-ft lanes, 1 s hold)
};

std::size_t Vehicles(const Recording& rec) {
  std::set<std::int64_t> ids;
  for (const Track& t : rec.tracks) ids.insert(t.vehicle_id);
  return ids.size();
}

class RealRecordingTest : public ::testing::TestWithParam<Expected> {};

TEST_P(RealRecordingTest, MatchesTheCountsOfSourceMd) {
  const Expected& e = GetParam();
  MPDM_REQUIRE_DATA(path, e.file);
  const std::vector<Recording> recs = LoadRecordings(path);
  ASSERT_EQ(recs.size(), 1u);
  const Recording& rec = recs[0];
  EXPECT_EQ(rec.location, "us-101");
  EXPECT_EQ(rec.rows, e.rows);
  EXPECT_EQ(Vehicles(rec), e.vehicles);
  EXPECT_EQ(rec.FrameCount(), e.frames);

  // Lane centres of the main lanes about 12 ft (3.66 m) apart.
  ASSERT_GE(rec.road.lanes().size(), 5u);
  for (int id = 1; id < 5; ++id) {
    const Lane& a = rec.road.lane(id);
    const Lane& b = rec.road.lane(id + 1);
    const double s = 0.5 * (a.s_begin + a.s_end);
    EXPECT_NEAR(a.centre_offset(s) - b.centre_offset(s), 3.66, 0.35) << "lanes " << id;
    EXPECT_EQ(a.kind, LaneKind::kMain);
  }

  // Lane changes: SOURCE.md counted them from raw Local_X with fixed 12-ft lanes and a 2-ft
  // margin; ours use the estimated dividing lines (1|2 lies at ~12.9 ft on the 07:50 subset,
  // where its density minimum is) with a 1-ft margin on smoothed centres. Vehicles that end a
  // change at 10-12 ft count for us and not for SOURCE.md, so allow 15 % (at least 2).
  int left = 0, right = 0;
  for (const LaneCrossing& c : FindLaneCrossings(rec)) (c.left() ? left : right)++;
  EXPECT_NEAR(left, e.lc_left, std::max(2.0, 0.15 * e.lc_left));
  EXPECT_NEAR(right, e.lc_right, std::max(2.0, 0.15 * e.lc_right));
}

INSTANTIATE_TEST_SUITE_P(
    Us101, RealRecordingTest,
    ::testing::Values(
        Expected{"ngsim/us101_0750am-0805am_subset370veh.csv", 156239, 291, 9402, 162, 78},
        Expected{"ngsim/us101_0805am-0820am_subset370veh.csv", 46794, 65, 8836, 38, 27},
        Expected{"ngsim/us101_0820am-0835am_subset370veh.csv", 11234, 14, 6269, 11, 1},
        Expected{"ngsim_raw/us101_0750am-0805am_raw_sample_200veh_first15s.csv", 29800, 200, 7967,
                 4, 4}));

TEST(RealRecordingTest, VehicleTwoIsTheCanonicalFirstTrack) {
  MPDM_REQUIRE_DATA(path, "ngsim_raw/us101_0750am-0805am_vehicle2_full_track.csv");
  const Recording rec = LoadRecordings(path).at(0);
  ASSERT_EQ(rec.tracks.size(), 1u);
  const Track& t = rec.tracks[0];
  EXPECT_EQ(t.vehicle_id, 2);
  EXPECT_EQ(t.points.size(), 437u);
  EXPECT_EQ(t.first_frame(), 13);
  EXPECT_EQ(t.last_frame(), 449);
  // It enters at 4.000 ft per frame = 40 ft/s = 12.19 m/s.
  EXPECT_NEAR(t.points[5].vx, 12.19, 0.6);
}

// ---- highD (highd/SOURCE.md, "Counts") ------------------------------------------------------

struct HighDExpected {
  const char* id;
  int location;
  double duration_s;
  std::size_t tracks, cars, trucks, rows;
  int lane_changes;  // markings crossed between laneId runs held >= 1 s
  int lanes;         // per direction
};

class HighDRecordingTest : public ::testing::TestWithParam<HighDExpected> {};

TEST_P(HighDRecordingTest, MatchesTheCountsOfSourceMd) {
  const HighDExpected& e = GetParam();
  MPDM_REQUIRE_DATA(path, std::string("highd/") + e.id + "_tracks.csv.gz");
  const std::vector<Recording> recs = LoadRecordings(path);
  ASSERT_EQ(recs.size(), 2u);
  std::size_t rows = 0, tracks = 0, cars = 0, trucks = 0;
  std::set<std::int64_t> ids;
  int crossings = 0;
  double duration = 0;
  std::size_t points = 0, backwards = 0;
  for (const Recording& rec : recs) {
    EXPECT_EQ(rec.format, RecordingFormat::kHighD);
    EXPECT_EQ(rec.location, "highd-" + std::to_string(e.location));
    EXPECT_EQ(static_cast<int>(rec.road.lanes().size()), e.lanes);
    rows += rec.rows;
    tracks += rec.tracks.size();
    for (const Track& t : rec.tracks) {
      ids.insert(t.vehicle_id);
      (t.vehicle_class == 3 ? trucks : cars)++;
      // A straight highway: every 10 Hz point moves forwards at a plausible speed, but for a
      // few of the data's own artefacts (vehicle 496 of recording 26 starts at +1 m/s against
      // its direction; stop and go jitters a few cm/s backwards, SOURCE.md's non-monotone steps).
      for (const TrackPoint& p : t.points) {
        ++points;
        backwards += p.vx < -0.1 ? 1 : 0;
        ASSERT_LT(p.vx, 70.0) << "vehicle " << t.vehicle_id << " frame " << p.frame;
      }
    }
    crossings += static_cast<int>(FindLaneCrossings(rec).size());
    duration = std::max(duration, (rec.last_frame - 1) * 0.1);
  }
  EXPECT_LE(backwards, points / 2000) << backwards << " of " << points << " points backwards";
  EXPECT_EQ(rows, e.rows);
  EXPECT_EQ(tracks, e.tracks);
  EXPECT_EQ(ids.size(), e.tracks);
  EXPECT_EQ(cars, e.cars);
  EXPECT_EQ(trucks, e.trucks);
  // The last 5 Hz frame is at duration - 0.2 s.
  EXPECT_NEAR(duration, e.duration_s - 0.2, 0.05);
  // Ours: the centre 0.3 m past the marking and both lanes held 1 s at 10 Hz; SOURCE.md's: runs of
  // the file's laneId held 5 frames at 5 Hz. They differ at the section's ends: vehicle 23 of
  // recording 01 crosses 0.8 s before its track ends, which SOURCE.md counts and we do not (we
  // count 112, 260, 208, 230, 325). Such changes never make LC events (1 s after is needed).
  EXPECT_NEAR(crossings, e.lane_changes, std::max(3.0, 0.07 * e.lane_changes));
}

INSTANTIATE_TEST_SUITE_P(
    HighD, HighDRecordingTest,
    ::testing::Values(HighDExpected{"01", 2, 901.4, 1047, 863, 184, 69304, 119, 2},
                      HighDExpected{"06", 3, 1212.4, 1368, 1004, 364, 90616, 261, 3},
                      HighDExpected{"26", 1, 1120.4, 2708, 2301, 407, 316131, 206, 3},
                      HighDExpected{"30", 1, 1202.0, 2135, 1675, 460, 151288, 234, 3},
                      HighDExpected{"36", 1, 1241.6, 2543, 1955, 588, 189452, 327, 3}));

TEST(HighDRecordingTest, LaneOneIsNextToTheMedianInBothDirections) {
  MPDM_REQUIRE_DATA(path, "highd/01_tracks.csv.gz");
  // Recording 01: upper markings 8.51;12.59;16.43, lower 21.00;24.96;28.80 (image y).
  for (const Recording& rec : LoadRecordings(path)) {
    const Lane& one = rec.road.lane(1);
    const Lane& two = rec.road.lane(2);
    EXPECT_GT(one.centre_offset(0.0), two.centre_offset(0.0));  // lane 1 left of lane 2
    const double w1 = rec.driving_direction == 1 ? 16.43 - 12.59 : 24.96 - 21.00;
    EXPECT_NEAR(one.width(0.0), w1, 1e-9) << rec.driving_direction;
    EXPECT_NEAR(one.LeftEdge(0.0), 0.0, 1e-9);  // the median marking is the reference line
  }
}

}  // namespace
}  // namespace mpdm
