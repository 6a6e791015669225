#include "mpdm/prediction/dataset.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <set>

#include <gtest/gtest.h>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

double Centre(int lane) { return -(lane - 0.5) * 3.66; }

// A hand-built recording on three straight lanes (no file, no smoothing): every point's lateral
// position is given, so crossings happen at known frames.
class SceneBuilder {
 public:
  SceneBuilder() {
    SyntheticRoadSpec spec;
    spec.location = "test-site";
    spec.main_lanes = 3;
    spec.length = 3000;
    rec_.road = Road::FromSpec(spec);
    rec_.location = "test-site";
    rec_.source = "hand-built";
  }
  // Vehicle `id` over frames [first, last] at 20 m/s from x0, lateral position d(frame).
  SceneBuilder& Vehicle(std::int64_t id, int first, int last, double x0,
                        const std::function<double(int)>& d) {
    Track t;
    t.vehicle_id = id;
    t.length = 4.5;
    t.width = 1.8;
    for (int f = first; f <= last; ++f) {
      TrackPoint p;
      p.frame = f;
      p.x = x0 + 2.0 * (f - first);
      p.y = d(f);
      p.vx = 20;
      p.vy = (d(f + 1) - d(f - 1)) / 0.2;
      p.lane_id = rec_.road.LaneAt(p.x, p.y).value_or(0);
      t.points.push_back(p);
    }
    rec_.tracks.push_back(std::move(t));
    return *this;
  }
  Recording Build() {
    std::sort(rec_.tracks.begin(), rec_.tracks.end(),
              [](const Track& a, const Track& b) { return a.vehicle_id < b.vehicle_id; });
    rec_.first_frame = rec_.tracks.front().first_frame();
    rec_.last_frame = rec_.tracks.front().last_frame();
    for (const Track& t : rec_.tracks) {
      rec_.first_frame = std::min(rec_.first_frame, t.first_frame());
      rec_.last_frame = std::max(rec_.last_frame, t.last_frame());
    }
    return rec_;
  }

 private:
  Recording rec_;
};

std::function<double(int)> Keep(int lane) {
  return [lane](int) { return Centre(lane); };
}
// From lane 2 to lane 1 at 1 m/s lateral: the dividing line (d = -3.66) is passed between frames
// `crossing - 1` and `crossing`.
std::function<double(int)> ChangeLeftAt(int crossing) {
  return [crossing](int f) {
    return std::clamp(-3.66 + 0.1 * (f - crossing) + 0.05, Centre(2), Centre(1));
  };
}

std::vector<const BehaviorSample*> SamplesOfEvent(const BehaviorDataset& ds, std::size_t e) {
  std::vector<const BehaviorSample*> out;
  for (const BehaviorSample& s : ds.samples()) {
    if (s.event == e) out.push_back(&s);
  }
  return out;
}

TEST(BehaviorDatasetTest, LabelsAndTtlcOfACrossingAtAKnownFrame) {
  SceneBuilder b;
  b.Vehicle(1, 1, 300, 0, ChangeLeftAt(150));
  BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  // One LC event; the stretch after the crossing (150..300, 15 s, ends at the track's end) is an
  // LK event; the 14.9 s before it is not (a stretch ending in a crossing needs 18 s).
  std::size_t lc = ds.events().size();
  for (std::size_t e = 0; e < ds.events().size(); ++e) {
    if (ds.events()[e].type == EventType::kLaneChange) lc = e;
  }
  ASSERT_LT(lc, ds.events().size());
  EXPECT_EQ(ds.events().size(), 2u);
  const BehaviorEvent& ev = ds.events()[lc];
  EXPECT_EQ(ev.crossing_frame, 150);
  EXPECT_EQ(ev.direction, Behavior::kLeft);
  const auto samples = SamplesOfEvent(ds, lc);
  ASSERT_EQ(samples.size(), 80u);  // TTLC 8.0 .. 0.1 s, history complete from frame 70 - 19
  for (const BehaviorSample* s : samples) {
    const float ttlc = static_cast<float>((150 - s->frame) * 0.1);
    EXPECT_NEAR(s->ttlc, ttlc, 1e-5);
    EXPECT_EQ(s->label, ttlc <= 4.0f + 1e-4f ? Behavior::kLeft : Behavior::kLaneKeep) << s->frame;
  }
  EXPECT_EQ(samples.front()->frame, 70);
  EXPECT_EQ(samples.back()->frame, 149);
}

TEST(BehaviorDatasetTest, TheLaneKeepWindowStartsTwoSecondsIntoTheStretch) {
  SceneBuilder b;
  b.Vehicle(1, 1, 300, 0, Keep(3));   // 30 s: one LK event
  b.Vehicle(2, 1, 115, 50, Keep(1));  // 11.5 s: too short
  BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  ASSERT_EQ(ds.events().size(), 1u);
  EXPECT_EQ(ds.events()[0].type, EventType::kLaneKeep);
  const auto samples = SamplesOfEvent(ds, 0);
  ASSERT_EQ(samples.size(), 80u);
  EXPECT_EQ(samples.front()->frame, 21);
  EXPECT_EQ(samples.back()->frame, 100);
  for (const BehaviorSample* s : samples) {
    EXPECT_TRUE(std::isinf(s->ttlc));
    EXPECT_EQ(s->label, Behavior::kLaneKeep);
  }
}

TEST(BehaviorDatasetTest, SamplesWhoseHistoryIsCutAreLeftOut) {
  SceneBuilder b;
  // Starts at frame 100 and crosses at 185: TTLC 8 s is frame 105, but history is complete only
  // from frame 118 (118 - 19 = 99 < 100 is cut; 119 - 19 = 100 is the first frame).
  b.Vehicle(1, 100, 300, 0, ChangeLeftAt(185));
  BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  const auto samples = SamplesOfEvent(ds, 0);
  ASSERT_EQ(ds.events()[0].type, EventType::kLaneChange);
  ASSERT_EQ(samples.size(), 185u - 119u);
  EXPECT_EQ(samples.front()->frame, 119);
}

TEST(BehaviorDatasetTest, SplitsByVehicleSoNoVehicleIsInTwoSets) {
  SceneBuilder b;
  for (int id = 1; id <= 10; ++id) b.Vehicle(id, 1, 300, 30.0 * id, Keep(1 + id % 3));
  BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  std::map<std::int64_t, std::set<Split>> splits;
  for (const BehaviorSample& s : ds.samples()) {
    splits[ds.recordings()[0].tracks[s.track].vehicle_id].insert(s.split);
  }
  ASSERT_EQ(splits.size(), 10u);
  for (const auto& [id, set] : splits) {
    EXPECT_EQ(set.size(), 1u) << id;
    const Split expected = id <= 7 ? Split::kTrain : id == 8 ? Split::kValidation : Split::kTest;
    EXPECT_EQ(*set.begin(), expected) << id;
  }
}

TEST(BehaviorDatasetTest, NeighboursGridAndBatchRowsAreShared) {
  SceneBuilder b;
  b.Vehicle(1, 1, 300, 100, Keep(2));  // target
  b.Vehicle(2, 1, 300, 130, Keep(2));  // 30 m ahead: front, grid cell 6 - 30/4.572 -> 0
  b.Vehicle(3, 1, 300, 95, Keep(1));   // left, 5 m behind
  BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  const BehaviorSample* s = nullptr;
  for (const BehaviorSample& x : ds.samples()) {
    if (x.track == 0 && x.frame == 50) s = &x;
  }
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->neighbor[static_cast<int>(NeighborSlot::kFront)], 1);
  EXPECT_EQ(s->neighbor[static_cast<int>(NeighborSlot::kLeftClosest)], 2);
  EXPECT_EQ(s->neighbor[static_cast<int>(NeighborSlot::kRear)], -1);
  // 30 m ahead is 6.56 cells: u = 6.5 - 6.56 < 0 is outside the grid (it spans +-97.5 ft).
  EXPECT_EQ(s->grid[1 * kGridCells + 0], -1);
  // 5 m behind in the left lane: u = 6.5 + 5 / 4.572 = 7.59 -> cell 7 of lane 0.
  EXPECT_EQ(s->grid[0 * kGridCells + 7], 2);

  // The three vehicles' samples at frame 50 share rows: 3 real rows and the virtual ones.
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < ds.samples().size(); ++i) {
    if (ds.samples()[i].frame == 50) ids.push_back(i);
  }
  ASSERT_EQ(ids.size(), 3u);
  BehaviorBatch batch;
  ds.Gather(ids, FeatureNormalization::Identity(), batch);
  EXPECT_EQ(batch.num_targets(), 3);
  int virtual_rows = 0;
  for (const std::size_t i : ids) {
    for (const std::int32_t n : ds.samples()[i].neighbor) virtual_rows += n < 0 ? 1 : 0;
  }
  EXPECT_EQ(batch.num_vehicles(), 3 + virtual_rows);
  // The target's front neighbour row is vehicle 2's own target row.
  const int front = batch.neighbor_row[static_cast<int>(NeighborSlot::kFront)];
  EXPECT_TRUE(front == batch.target_row[0] || front == batch.target_row[1] ||
              front == batch.target_row[2]);
  // Connection feature of the front pair: 30 m ahead, same lateral position.
  EXPECT_NEAR(batch.connection(static_cast<int>(NeighborSlot::kFront), 0), 30.0f, 1e-4);
  EXPECT_NEAR(batch.connection(static_cast<int>(NeighborSlot::kFront), 1), 0.0f, 1e-4);
  // The left lane exists for the target in lane 2; its right lane (3) too.
  EXPECT_EQ(batch.area_valid[1], 1.0f);
}

TEST(BehaviorDatasetTest, CacheRoundTripAndRefusal) {
  SceneBuilder b;
  b.Vehicle(1, 1, 300, 0, ChangeLeftAt(150)).Vehicle(2, 1, 300, 40, Keep(3));
  const Recording rec = b.Build();
  BehaviorDataset ds = BehaviorDataset::Build({rec}, {});
  const std::string path =
      (std::filesystem::temp_directory_path() / "mpdm_dataset_cache_test.bin").string();
  ds.Save(path, "key-1");
  const BehaviorDataset back = BehaviorDataset::Load(path, "key-1", {rec});
  ASSERT_EQ(back.samples().size(), ds.samples().size());
  for (std::size_t i = 0; i < ds.samples().size(); ++i) {
    EXPECT_EQ(back.samples()[i].frame, ds.samples()[i].frame);
    EXPECT_EQ(back.samples()[i].neighbor, ds.samples()[i].neighbor);
  }
  EXPECT_THROW(BehaviorDataset::Load(path, "key-2", {rec}), FileError);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);
  EXPECT_THROW(BehaviorDataset::Load(path, "key-1", {rec}), FileError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace mpdm
