// The real NGSIM pieces in MPDM_DATA_DIR: counts as their SOURCE.md files state them.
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

}  // namespace
}  // namespace mpdm
