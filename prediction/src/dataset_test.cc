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
  explicit SceneBuilder(RecordingFormat format = RecordingFormat::kNgsim) {
    rec_.format = format;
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
  SceneBuilder& Source(std::string source) {
    rec_.source = std::move(source);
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

TEST(BehaviorDatasetTest, StateAtIsTheLastStateOfTheHistory) {
  SceneBuilder b;
  b.Vehicle(1, 100, 300, 0, ChangeLeftAt(185));
  const BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  for (const std::int32_t frame : {100, 150, 184, 185, 300}) {
    const ObservedState a = ds.StateAt(0, 0, frame);
    const ObservedState h = ds.History(0, 0, frame).last();
    EXPECT_EQ(a.s, h.s);
    EXPECT_EQ(a.d, h.d);
    EXPECT_EQ(a.v_lat, h.v_lat);
    EXPECT_EQ(a.d_centre, h.d_centre);
    EXPECT_EQ(a.lane_id, h.lane_id);
  }
  EXPECT_EQ(ds.StateAt(0, 0, 184).lane_id, 2);
  EXPECT_EQ(ds.StateAt(0, 0, 185).lane_id, 1);
  EXPECT_THROW(ds.StateAt(0, 0, 99), std::invalid_argument);
  EXPECT_THROW(ds.StateAt(0, 1, 150), std::invalid_argument);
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

// ---- highD rules (../shared/docs/behavior-evaluation.md "highD recordings") -------------------

TEST(BehaviorDatasetHighDTest, AnLcEventNeedsSixSecondsBeforeAndOneAfter) {
  SceneBuilder b(RecordingFormat::kHighD);
  // The crossing detector itself needs the new lane held 1 s past a 0.3 m margin (0.3 s at this
  // lateral speed), so every crossing it finds has >= 1.3 s after it.
  b.Vehicle(1, 1, 85, 0, ChangeLeftAt(71));      // 7 s before, 1.4 s after: an event
  b.Vehicle(2, 1, 85, 200, ChangeLeftAt(60));    // 5.9 s before: none
  b.Vehicle(3, 1, 79, 400, ChangeLeftAt(71));    // 0.8 s after: none
  b.Vehicle(4, 1, 150, 600, ChangeLeftAt(120));  // 11.9 s before: TTLC from 8 s
  const BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  std::map<std::int64_t, const BehaviorEvent*> lc;
  for (const BehaviorEvent& e : ds.events()) {
    if (e.type == EventType::kLaneChange) lc[e.vehicle_id] = &e;
  }
  ASSERT_EQ(lc.size(), 2u);
  ASSERT_TRUE(lc.count(1));
  ASSERT_TRUE(lc.count(4));
  // Vehicle 1: from TTLC = 7.0 - 2.0 = 5.0 s (frame 21, the first with 2 s of history before
  // it) down to 0.1 s.
  const auto one = SamplesOfEvent(ds, static_cast<std::size_t>(lc[1] - ds.events().data()));
  ASSERT_EQ(one.size(), 50u);
  EXPECT_EQ(one.front()->frame, 21);
  EXPECT_NEAR(one.front()->ttlc, 5.0f, 1e-5);
  EXPECT_EQ(one.back()->frame, 70);
  const auto four = SamplesOfEvent(ds, static_cast<std::size_t>(lc[4] - ds.events().data()));
  ASSERT_EQ(four.size(), 80u);
  EXPECT_NEAR(four.front()->ttlc, 8.0f, 1e-5);
}

TEST(BehaviorDatasetHighDTest, GeneratedHighDLikeTrafficFollowsTheHighDRules) {
  // The same vehicles in an NGSIM-format recording of the generator's highD-like section.
  const auto events_of = [](const char* location) {
    SceneBuilder b;
    b.Vehicle(1, 1, 85, 0, ChangeLeftAt(71));  // 7 s before: a highD event, too short for NGSIM
    Recording rec = b.Build();
    rec.location = location;
    std::size_t lc = 0;
    const BehaviorDataset ds = BehaviorDataset::Build({rec}, {});
    for (const BehaviorEvent& e : ds.events()) {
      lc += e.type == EventType::kLaneChange ? 1 : 0;
    }
    return lc;
  };
  EXPECT_EQ(events_of("highd-sim"), 1u);
  EXPECT_EQ(events_of("us-101-sim"), 0u);
}

TEST(BehaviorDatasetHighDTest, LaneKeepSamplesKeepFourSecondsOfFutureAndAtMostEighty) {
  SceneBuilder b(RecordingFormat::kHighD);
  b.Vehicle(1, 1, 120, 0, Keep(2));    // 12 s: frames 21 .. 120 - 40 = 80
  b.Vehicle(2, 1, 99, 200, Keep(2));   // 9.9 s: too short
  b.Vehicle(3, 1, 300, 400, Keep(2));  // 30 s: the first 80, frames 21 .. 100
  // 12 s, entering lane 1 at frame 116, 0.5 s before its track ends: too late for a held
  // crossing, but no LK sample may see it in its 4 s of future: frames 21 .. 116 - 41 = 75.
  b.Vehicle(4, 1, 120, 600, ChangeLeftAt(116));
  const BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  std::map<std::int64_t, std::vector<const BehaviorSample*>> by_vehicle;
  for (std::size_t e = 0; e < ds.events().size(); ++e) {
    ASSERT_EQ(ds.events()[e].type, EventType::kLaneKeep);
    by_vehicle[ds.events()[e].vehicle_id] = SamplesOfEvent(ds, e);
  }
  ASSERT_EQ(by_vehicle.size(), 3u);
  ASSERT_EQ(by_vehicle[4].size(), 55u);
  EXPECT_EQ(by_vehicle[4].back()->frame, 75);
  ASSERT_EQ(by_vehicle[1].size(), 60u);
  EXPECT_EQ(by_vehicle[1].front()->frame, 21);
  EXPECT_EQ(by_vehicle[1].back()->frame, 80);  // frames 81..120 observed, no crossing
  ASSERT_EQ(by_vehicle[3].size(), 80u);
  EXPECT_EQ(by_vehicle[3].back()->frame, 100);
}

TEST(BehaviorDatasetHighDTest, NoFrameIsBothAnLkAndAnLcSample) {
  SceneBuilder b(RecordingFormat::kHighD);
  // 18 s of lane 2, then a change at frame 181: the LC event takes frames 101..180; the LK
  // stretch 1..180 ends before them, at frame 100 (not 180 - 41 = 139).
  b.Vehicle(1, 1, 200, 0, ChangeLeftAt(181));
  const BehaviorDataset ds = BehaviorDataset::Build({b.Build()}, {});
  std::set<std::int32_t> lc_frames, lk_frames;
  for (const BehaviorSample& s : ds.samples()) {
    (ds.events()[s.event].type == EventType::kLaneChange ? lc_frames : lk_frames).insert(s.frame);
  }
  ASSERT_EQ(lc_frames.size(), 80u);
  EXPECT_EQ(*lc_frames.begin(), 101);
  ASSERT_EQ(lk_frames.size(), 80u);
  EXPECT_EQ(*lk_frames.begin(), 21);
  EXPECT_EQ(*lk_frames.rbegin(), 100);
}

TEST(BehaviorDatasetHighDTest, BothDirectionsOfAFileAreSplitTogether) {
  // Ten vehicles, five per direction, ids interleaved: ranked over the file, ids 1-7 train, 8
  // validation, 9-10 test, whichever direction they drive in.
  SceneBuilder upper(RecordingFormat::kHighD), lower(RecordingFormat::kHighD);
  upper.Source("07_tracks.csv");
  lower.Source("07_tracks.csv");
  for (int id = 1; id <= 10; ++id) {
    (id % 2 == 0 ? upper : lower).Vehicle(id, 1, 200, 30.0 * id, Keep(2));
  }
  const BehaviorDataset ds = BehaviorDataset::Build({upper.Build(), lower.Build()}, {});
  std::map<std::int64_t, Split> split;
  for (const BehaviorEvent& e : ds.events()) split[e.vehicle_id] = e.split;
  ASSERT_EQ(split.size(), 10u);
  for (const auto& [id, sp] : split) {
    const Split expected = id <= 7 ? Split::kTrain : id == 8 ? Split::kValidation : Split::kTest;
    EXPECT_EQ(sp, expected) << id;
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
