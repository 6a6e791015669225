#include "mpdm/common/recording.h"

#include <cmath>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/common/lane_estimation.h"
#include "mpdm/common/units.h"

namespace mpdm {
namespace {

// A table built by hand in NGSIM units. Lanes are 12 ft wide, centres at Local_X 6, 18, 30 ft.
class TableBuilder {
 public:
  explicit TableBuilder(std::string source = "test_site.csv", std::string location = "test-site") {
    table_.source = std::move(source);
    table_.locations = {std::move(location)};
    for (NgsimColumn c : {NgsimColumn::kVehicleId, NgsimColumn::kFrameId, NgsimColumn::kLocalX,
                          NgsimColumn::kLocalY, NgsimColumn::kLength, NgsimColumn::kLocation}) {
      table_.present[static_cast<int>(c)] = true;
    }
  }
  // A vehicle at Local_X = lateral(frame) ft, driving at `speed_fps` from Local_Y = y0.
  template <typename Lateral>
  TableBuilder& Vehicle(int id, int first, int last, double y0, double speed_fps, Lateral lateral,
                        double length_ft = 15.0, int location = 0) {
    for (int f = first; f <= last; ++f) {
      NgsimRow r;
      r.vehicle_id = id;
      r.frame_id = f;
      r.local_x = lateral(f);
      r.local_y = y0 + speed_fps * (f - first) * kFrameSeconds;
      r.length = length_ft;
      r.location = location;
      table_.rows.push_back(r);
    }
    return *this;
  }
  // Lane keepers filling lanes 1..3 so that lane geometry can be estimated.
  TableBuilder& Background(int first_id = 1000) {
    for (int lane = 0; lane < 3; ++lane) {
      for (int k = 0; k < 4; ++k) {
        const double x = 6.0 + 12.0 * lane + 0.3 * (k - 1.5);
        Vehicle(first_id + 10 * lane + k, 1, 300, 20.0 * k, 50.0, [x](int) { return x; });
      }
    }
    return *this;
  }
  NgsimTable& table() { return table_; }

 private:
  NgsimTable table_;
};

// Lateral position of a lane change from lane 2 (18 ft) to lane 1 (6 ft): constant lateral speed
// of 3 ft/s, crossing the dividing line at 12 ft exactly at frame 150 + 20 = 170.
double LeftChange(int f) { return std::clamp(18.0 - 0.3 * (f - 150), 6.0, 18.0); }

TEST(RecordingTest, ConvertsToSiCentresAndSmoothedVelocity) {
  TableBuilder b;
  b.Background().Vehicle(
      7, 10, 109, 100.0, 40.0, [](int) { return 18.0; }, 16.0);
  const std::vector<Recording> recs = BuildRecordings(b.table());
  ASSERT_EQ(recs.size(), 1u);
  const Recording& rec = recs[0];
  EXPECT_EQ(rec.location, "test-site");
  const auto it = std::find_if(rec.tracks.begin(), rec.tracks.end(),
                               [](const Track& t) { return t.vehicle_id == 7; });
  ASSERT_NE(it, rec.tracks.end());
  const Track& t = *it;
  EXPECT_NEAR(t.length, 16.0 * 0.3048, 1e-12);
  ASSERT_EQ(t.points.size(), 100u);
  const TrackPoint& p = *t.At(50);
  // Front centre at Local_Y = 100 + 40 * 4.0 ft; the centre is half a length behind.
  EXPECT_NEAR(p.x, (100.0 + 160.0 - 8.0) * 0.3048, 1e-9);
  EXPECT_NEAR(p.y, -18.0 * 0.3048, 1e-9);
  EXPECT_NEAR(p.vx, 40.0 * 0.3048, 1e-9);
  EXPECT_NEAR(p.vy, 0.0, 1e-9);
  EXPECT_NEAR(p.heading, 0.0, 1e-9);
  EXPECT_EQ(p.lane_id, 2);
  EXPECT_EQ(t.At(9), nullptr);
  EXPECT_EQ(t.At(110), nullptr);
  EXPECT_EQ(rec.first_frame, 1);
  EXPECT_EQ(rec.last_frame, 300);
  EXPECT_EQ(rec.FrameCount(), 300u);
  EXPECT_NEAR(rec.duration_s(), 29.9, 1e-9);
}

TEST(RecordingTest, SplitsATrackWhereFramesJump) {
  TableBuilder b;
  b.Background().Vehicle(7, 10, 49, 0.0, 40.0, [](int) { return 18.0; });
  b.Vehicle(7, 60, 99, 200.0, 40.0, [](int) { return 18.0; });
  const Recording rec = BuildRecordings(b.table()).at(0);
  std::vector<const Track*> sevens;
  for (const Track& t : rec.tracks) {
    if (t.vehicle_id == 7) sevens.push_back(&t);
  }
  ASSERT_EQ(sevens.size(), 2u);
  EXPECT_EQ(sevens[0]->segment, 0);
  EXPECT_EQ(sevens[0]->last_frame(), 49);
  EXPECT_EQ(sevens[1]->segment, 1);
  EXPECT_EQ(sevens[1]->first_frame(), 60);
  EXPECT_EQ(rec.rows, b.table().rows.size());
}

TEST(RecordingTest, EstimatesLaneCentresAndWidthsFromLateralPositions) {
  TableBuilder b;
  b.Background();
  const Recording rec = BuildRecordings(b.table()).at(0);
  ASSERT_EQ(rec.road.lanes().size(), 3u);
  EXPECT_FALSE(rec.lane_ids_from_file);
  for (int id = 1; id <= 3; ++id) {
    const Lane& lane = rec.road.lane(id);
    EXPECT_EQ(lane.kind, LaneKind::kMain);
    const double s = 0.5 * (lane.s_begin + lane.s_end);
    EXPECT_NEAR(lane.centre_offset(s), -(6.0 + 12.0 * (id - 1)) * 0.3048, 0.05) << id;
    EXPECT_NEAR(lane.width(s), 12.0 * 0.3048, 0.1) << id;
  }
}

TEST(RecordingTest, FitsTheSitesLaneLatticeWhereLanesAreEmpty) {
  // US-101 has five main lanes; traffic in the first three only still gives all five, on the
  // lattice the populated ones define, and a lane-changing vehicle does not move any centre.
  TableBuilder b("us101_part.csv", "us-101");
  b.Background().Vehicle(7, 50, 299, 0.0, 50.0, LeftChange);
  const Recording rec = BuildRecordings(b.table()).at(0);
  ASSERT_EQ(rec.road.lanes().size(), 5u);
  for (int id = 1; id <= 5; ++id) {
    const Lane& lane = rec.road.lane(id);
    EXPECT_EQ(lane.kind, LaneKind::kMain);
    EXPECT_NEAR(lane.centre_offset(100.0), -(6.0 + 12.0 * (id - 1)) * 0.3048, 0.05) << id;
  }
}

TEST(RecordingTest, UsesTheFilesLaneIdsAndTheLocationProfile) {
  TableBuilder b("us101_ids.csv", "us-101");
  b.Background();
  // A lane right of the three, numbered 6 in the file as US-101's auxiliary lane is.
  b.Vehicle(50, 1, 300, 0.0, 50.0, [](int) { return 42.0; });
  b.Vehicle(51, 1, 300, 60.0, 50.0, [](int) { return 42.0; });
  NgsimTable& t = b.table();
  t.present[static_cast<int>(NgsimColumn::kLaneId)] = true;
  for (NgsimRow& r : t.rows)
    r.lane_id = r.local_x > 36.0 ? 6 : static_cast<int>(r.local_x / 12) + 1;
  const Recording rec = BuildRecordings(t).at(0);
  EXPECT_TRUE(rec.lane_ids_from_file);
  ASSERT_TRUE(rec.road.HasLane(6));
  EXPECT_EQ(rec.road.lane(6).kind, LaneKind::kAuxiliary);
  EXPECT_EQ(rec.road.lane(1).kind, LaneKind::kMain);
  EXPECT_FALSE(rec.road.HasLane(4));
}

TEST(RecordingTest, FindsALaneChangeAtTheCrossingFrame) {
  TableBuilder b;
  b.Background().Vehicle(7, 50, 299, 0.0, 50.0, LeftChange);
  const Recording rec = BuildRecordings(b.table()).at(0);
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  ASSERT_EQ(crossings.size(), 1u);
  const LaneCrossing& c = crossings[0];
  EXPECT_EQ(rec.tracks[c.track].vehicle_id, 7);
  EXPECT_EQ(c.from_lane, 2);
  EXPECT_EQ(c.to_lane, 1);
  EXPECT_TRUE(c.left());
  // The centre is exactly on the line at frame 170 (on the dividing offset, either lane); the
  // first frame fully in lane 1 is 170 or 171.
  EXPECT_GE(c.frame, 170);
  EXPECT_LE(c.frame, 171);
}

TEST(RecordingTest, WeavingNearADividingLineIsNotALaneChange) {
  TableBuilder b;
  // +-1 ft around the line at 12 ft with a 1.6 s period: visits of 0.8 s to each side.
  b.Background().Vehicle(7, 1, 300, 0.0, 50.0, [](int f) {
    return 12.0 + 1.0 * std::sin(2 * 3.14159265358979 * f / 16.0);
  });
  const Recording rec = BuildRecordings(b.table()).at(0);
  EXPECT_TRUE(FindLaneCrossings(rec).empty());
}

TEST(RecordingTest, CountsTwoCrossingsForATwoLaneMove) {
  TableBuilder b;
  b.Background().Vehicle(7, 1, 300, 0.0, 50.0, [](int f) {
    return std::clamp(6.0 + 0.4 * (f - 100), 6.0, 30.0);  // lane 1 -> 3 in 6 s
  });
  const Recording rec = BuildRecordings(b.table()).at(0);
  const std::vector<LaneCrossing> crossings = FindLaneCrossings(rec);
  ASSERT_EQ(crossings.size(), 2u);
  EXPECT_EQ(crossings[0].from_lane, 1);
  EXPECT_EQ(crossings[0].to_lane, 2);
  EXPECT_NEAR(crossings[0].frame, 115, 1);  // 6 + 0.4 (f - 100) = 12
  EXPECT_EQ(crossings[1].to_lane, 3);
  EXPECT_NEAR(crossings[1].frame, 145, 1);  // = 24
  EXPECT_FALSE(crossings[1].left());
}

TEST(RecordingTest, SplitsAPortalTableByLocationAndGuessesMissingOnes) {
  TableBuilder b("trajectories-i80-0400pm.csv");
  b.Background();
  b.table().locations = {"", "peachtree"};
  for (int k = 0; k < 4; ++k) {
    b.Vehicle(
        2000 + k, 1, 100, 30.0 * k, 30.0, [k](int) { return 6.0 + 12.0 * (k % 2); }, 15.0, 1);
  }
  const std::vector<Recording> recs = BuildRecordings(b.table());
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(recs[0].location, "i-80");  // from the file name
  EXPECT_EQ(recs[1].location, "peachtree");
  EXPECT_EQ(recs[1].tracks.size(), 4u);
  EXPECT_EQ(recs[0].rows + recs[1].rows, b.table().rows.size());
}

TEST(RecordingTest, RejectsAnEmptyTable) {
  NgsimTable empty;
  empty.source = "x.csv";
  EXPECT_THROW(BuildRecordings(empty), InputError);
  const std::vector<LaneSample> none;
  EXPECT_THROW(EstimateRoad("us-101", none), InputError);
}

}  // namespace
}  // namespace mpdm
