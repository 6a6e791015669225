#include "mpdm/calibration/car_following_data.h"

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

constexpr char kHeader[] =
    "vehicle_id, vehicle_type,start_lane,time stamp (1/10 sec),local_y (feet),calculated speed "
    "(mph), speed (mph), acceleration, preceeding_vehicle_id,local_y,calculated speed "
    "(mph),speed (mph),acceleration,following_vehicle_id,local_y,calculated speed "
    "(mph),speed,acceleration\r\n";

// A row in the files' layout: the vehicle fields only when `first`, short neighbour groups
// ("-1,0,0,0") for absent neighbours.
std::string Row(bool first, long id, long t, double y, long leader, double leader_y,
                long follower = -1, double follower_y = 0) {
  char buffer[256];
  std::string out = first ? std::to_string(id) + ",2,1," : ",,,";
  std::snprintf(buffer, sizeof(buffer), "%ld, %8.3f, %8.3f, %8.3f, %8.3f,", t, y, 20.0, 20.0, 0.0);
  out += buffer;
  if (leader == -1) {
    out += "-1,0,0,0,";
  } else {
    std::snprintf(buffer, sizeof(buffer), "%ld, %8.3f, %8.3f, %8.3f, %8.3f,", leader, leader_y,
                  20.0, 20.0, 0.0);
    out += buffer;
  }
  if (follower == -1) {
    out += "-1,0,0,0";
  } else {
    std::snprintf(buffer, sizeof(buffer), "%ld, %8.3f, %8.3f, %8.3f, %8.3f", follower, follower_y,
                  20.0, 20.0, 0.0);
    out += buffer;
  }
  return out + "\r\n";
}

TEST(DtwParseTest, ReadsFirstRowIdsBlankSeparatorsAndShortNeighbourGroups) {
  const std::string text = std::string(kHeader) +
                           Row(true, 2, 338, 66.048, 44, 144.343) +            // line 2
                           Row(false, 0, 339, 68.062, 44, 145.332, 7, 10.5) +  // line 3
                           "\r\n" +                                            // line 4
                           Row(true, 12, 489, 75.857, -1, 0, 39, 74.562) +     // line 5
                           Row(false, 0, 490, 79.508, -1, 0);                  // line 6
  const DtwTable t = ParseDtw(text, "inline.csv");
  EXPECT_EQ(t.source, "inline.csv");
  ASSERT_EQ(t.rows.size(), 4u);
  EXPECT_EQ(t.vehicles, 2u);
  EXPECT_EQ(t.rows[0].vehicle_id, 2);
  EXPECT_EQ(t.rows[1].vehicle_id, 2);  // carried over from the first row
  EXPECT_EQ(t.rows[1].vehicle_type, 2);
  EXPECT_EQ(t.rows[1].start_lane, 1);
  EXPECT_EQ(t.rows[1].time_stamp, 339);
  EXPECT_DOUBLE_EQ(t.rows[1].local_y_ft, 68.062);
  EXPECT_EQ(t.rows[1].preceding_id, 44);
  EXPECT_DOUBLE_EQ(t.rows[1].preceding_local_y_ft, 145.332);
  EXPECT_EQ(t.rows[1].following_id, 7);
  EXPECT_DOUBLE_EQ(t.rows[1].following_local_y_ft, 10.5);
  EXPECT_EQ(t.rows[2].vehicle_id, 12);
  EXPECT_EQ(t.rows[2].line, 5u);
  EXPECT_EQ(t.rows[2].preceding_id, -1);
  EXPECT_EQ(t.rows[2].following_id, 39);
  EXPECT_DOUBLE_EQ(t.rows[2].following_local_y_ft, 74.562);
  EXPECT_EQ(t.rows[3].vehicle_id, 12);
  EXPECT_EQ(t.rows[3].following_id, -1);
}

TEST(DtwParseTest, MalformedLinesAreReportedWithTheirLineNumber) {
  const std::string good = std::string(kHeader) + Row(true, 2, 338, 66.0, 44, 144.0);
  {
    const std::string text = good + ",,,339, abc, 1, 1, 0,44,145,1,1,0,-1,0,0,0\n";
    try {
      ParseDtw(text, "bad.csv");
      FAIL() << "no error";
    } catch (const FileError& e) {
      EXPECT_EQ(e.file(), "bad.csv");
      EXPECT_EQ(e.line(), 3u);
      EXPECT_NE(e.reason().find("abc"), std::string::npos) << e.what();
    }
  }
  {
    const std::string text = good + ",,,339, 68.0, 1, 1\n";  // truncated
    try {
      ParseDtw(text, "bad.csv");
      FAIL() << "no error";
    } catch (const FileError& e) {
      EXPECT_EQ(e.line(), 3u);
    }
  }
  {
    // A continuation row right after a blank line has no vehicle to belong to.
    const std::string text = good + "\n" + Row(false, 0, 339, 68.0, 44, 145.0);
    try {
      ParseDtw(text, "bad.csv");
      FAIL() << "no error";
    } catch (const FileError& e) {
      EXPECT_EQ(e.line(), 4u);
    }
  }
  try {
    ParseDtw("Vehicle_ID,Frame_ID\n1,2\n", "other.csv");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.line(), 1u);
  }
  EXPECT_THROW(ParseDtw("", "empty.csv"), FileError);
  EXPECT_THROW(ReadDtwFile("/nonexistent/file.csv"), FileError);
}

// A follower at 20 ft/s behind leaders 80 ft ahead at the same speed; `change_at` switches the
// leader id, `skip_at` leaves out one time stamp.
std::string FollowingText(int rows, int change_at, int skip_at) {
  std::string text = kHeader;
  long t = 1000;
  for (int i = 0; i < rows; ++i, ++t) {
    if (i == skip_at) ++t;
    const double y = 100.0 + 2.0 * (t - 1000);
    text += Row(i == 0, 5, t, y, i < change_at ? 8 : 9, y + 80.0);
  }
  return text;
}

TEST(DtwEpisodesTest, EpisodesAreInSiWithTheLeaderRearBumper) {
  const DtwTable t = ParseDtw(FollowingText(200, 1000, -1), "f.csv");
  const std::vector<CarFollowingEpisode> e = DtwEpisodes(t);
  ASSERT_EQ(e.size(), 1u);
  const CarFollowingEpisode& ep = e[0];
  EXPECT_EQ(ep.follower_id, 5);
  EXPECT_EQ(ep.leader_id, 8);
  EXPECT_EQ(ep.first_time, 1000);
  ASSERT_EQ(ep.size(), 200u);
  EXPECT_NEAR(ep.duration_s(), 19.9, 1e-9);
  EXPECT_NEAR(ep.follower_x[0], 100.0 * 0.3048, 1e-9);
  // 80 ft front to front, minus the assumed 4.5 m leader length.
  EXPECT_NEAR(ep.Gap(0), 80.0 * 0.3048 - 4.5, 1e-9);
  EXPECT_NEAR(ep.leader_x[10], (100.0 + 20.0 + 80.0) * 0.3048 - 4.5, 1e-9);
  // 2 ft per 0.1 s = 6.096 m/s, exactly (a straight line is reproduced by the smoothing).
  for (std::size_t i = 0; i < ep.size(); ++i) {
    ASSERT_NEAR(ep.follower_v[i], 6.096, 1e-9);
    ASSERT_NEAR(ep.leader_v[i], 6.096, 1e-9);
  }
}

TEST(DtwEpisodesTest, SplitAtLeaderChangesAndTimeGapsAndDropShortPieces) {
  // 320 rows, leader 8 for the first 160 (15.9 s) and 9 for the rest: two episodes.
  EXPECT_EQ(DtwEpisodes(ParseDtw(FollowingText(320, 160, -1), "f.csv")).size(), 2u);
  // Leader changes after 100 rows: the 9.9 s piece is dropped.
  const auto e = DtwEpisodes(ParseDtw(FollowingText(320, 100, -1), "f.csv"));
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].leader_id, 9);
  EXPECT_EQ(e[0].size(), 220u);
  // A missing time stamp splits as well.
  EXPECT_EQ(DtwEpisodes(ParseDtw(FollowingText(320, 1000, 160), "f.csv")).size(), 2u);
  CarFollowingOptions longer;
  longer.min_duration_s = 40;
  EXPECT_TRUE(DtwEpisodes(ParseDtw(FollowingText(320, 1000, -1), "f.csv"), longer).empty());
}

TEST(DtwEpisodesTest, RowsWithoutLeaderAreNotCarFollowing) {
  std::string text = kHeader;
  for (int i = 0; i < 200; ++i) text += Row(i == 0, 5, 1000 + i, 100.0 + 2 * i, -1, 0);
  EXPECT_TRUE(DtwEpisodes(ParseDtw(text, "f.csv")).empty());
}

// A headway table: vehicle 3 at 10 m/s in lane 2 (Local_X 18 ft) with a leader whose
// front-to-front headway is `headway(i)` ft.
template <typename Headway, typename LocalX>
NgsimTable HeadwayTable(int rows, Headway headway, LocalX local_x) {
  NgsimTable t;
  t.source = "headway.csv";
  for (NgsimColumn c : {NgsimColumn::kVehicleId, NgsimColumn::kFrameId, NgsimColumn::kLocalX,
                        NgsimColumn::kLocalY, NgsimColumn::kSpaceHeadway}) {
    t.present[static_cast<int>(c)] = true;
  }
  for (int i = 0; i < rows; ++i) {
    NgsimRow r;
    r.vehicle_id = 3;
    r.frame_id = 100 + i;
    r.local_x = local_x(i);
    r.local_y = (50.0 + 1.0 * i) / kFeetToMeters;  // 10 m/s
    r.space_headway = headway(i);
    t.rows.push_back(r);
  }
  return t;
}

TEST(HeadwayEpisodesTest, ReconstructsTheLeaderFromTheHeadway) {
  // The headway grows by 0.1 ft per frame: the leader is 1 ft/s = 0.3048 m/s faster.
  const NgsimTable t = HeadwayTable(
      200, [](int i) { return 60.0 + 0.1 * i; }, [](int) { return 18.0; });
  const auto e = HeadwayEpisodes(t);
  ASSERT_EQ(e.size(), 1u);
  const CarFollowingEpisode& ep = e[0];
  EXPECT_EQ(ep.follower_id, 3);
  EXPECT_EQ(ep.leader_id, 0);
  ASSERT_EQ(ep.size(), 200u);
  EXPECT_NEAR(ep.follower_x[0], 50.0, 1e-9);
  EXPECT_NEAR(ep.Gap(0), 60.0 * 0.3048 - 4.5, 1e-9);
  EXPECT_NEAR(ep.follower_v[100], 10.0, 1e-9);
  EXPECT_NEAR(ep.leader_v[100], 10.0 + 0.3048, 1e-9);
}

TEST(HeadwayEpisodesTest, SplitsAtNewLeadersMissingLeadersAndLaneChanges) {
  const auto same_lane = [](int) { return 18.0; };
  // A 5 m jump of the headway at row 200: a new leader.
  EXPECT_EQ(
      HeadwayEpisodes(HeadwayTable(
                          400, [](int i) { return i < 200 ? 60.0 : 60.0 + 5 / 0.3048; }, same_lane))
          .size(),
      2u);
  // No leader (headway 0) at rows 195..204.
  EXPECT_EQ(
      HeadwayEpisodes(HeadwayTable(
                          400, [](int i) { return i >= 195 && i < 205 ? 0.0 : 60.0; }, same_lane))
          .size(),
      2u);
  // A lane change from lane 2 to lane 3 at row 200, moving 12 ft over 4 s: the 3 s margin
  // around the lane boundary and the lateral motion are cut, leaving two 15+ s pieces.
  const auto changing = [](int i) { return 18.0 + 12.0 * std::clamp((i - 180) / 40.0, 0.0, 1.0); };
  const auto e = HeadwayEpisodes(HeadwayTable(
      500, [](int) { return 60.0; }, changing));
  ASSERT_EQ(e.size(), 2u);
  EXPECT_LE(e[0].first_time + static_cast<long>(e[0].size()), 100 + 180);
  EXPECT_GE(e[1].first_time, 100 + 220);
  NgsimTable no_headway = HeadwayTable(
      200, [](int) { return 60.0; }, same_lane);
  no_headway.present[static_cast<int>(NgsimColumn::kSpaceHeadway)] = false;
  EXPECT_THROW(HeadwayEpisodes(no_headway), InputError);
}

}  // namespace
}  // namespace mpdm
