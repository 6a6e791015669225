#include "mpdm/prediction/behavior_predictor.h"

#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "generated_dataset.h"
#include "mpdm/common/error.h"
#include "mpdm/prediction/training.h"
#include "scene_batch.h"

namespace mpdm {
namespace {

const std::string kModels = MPDM_MODELS_DIR;

BehaviorModel Model(const std::string& kind) {
  return LoadBehaviorModel(kModels + "/" + kind + ".safetensors");
}

// --- Hand-built scenes on a straight three-lane road (lane 1 leftmost, d positive left). ---

Road ThreeLanes() {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 1000;
  return Road::FromSpec(spec);
}

double Centre(const Road& road, int lane) { return road.lane(lane).centre_offset(500.0); }

// `frames` states at constant velocity, the last at (s, d): what a tracker would report for a
// vehicle driving steadily.
VehicleHistory Steady(const Road& road, std::int64_t id, double s, double d, double v_long,
                      double v_lat, int frames) {
  VehicleHistory h;
  h.id = id;
  for (int k = 0; k < frames; ++k) {
    const double t = 0.1 * (k - (frames - 1));
    h.states.push_back(Observe(road, s + v_long * t, d + v_lat * t, v_long, v_lat, 0.0));
  }
  return h;
}

// A target in the middle lane drifting left and vehicles around it.
std::vector<VehicleHistory> BusyScene(const Road& road, int target_frames) {
  return {Steady(road, 1, 500, Centre(road, 2) + 0.4, 25, 0.3, target_frames),
          Steady(road, 2, 530, Centre(road, 2), 24, 0, kHistoryFrames),
          Steady(road, 3, 480, Centre(road, 2), 26, 0, kHistoryFrames),
          Steady(road, 4, 505, Centre(road, 1), 28, 0, kHistoryFrames),
          Steady(road, 5, 490, Centre(road, 3), 22, 0, kHistoryFrames)};
}

// The network (VBIN) and the constant-velocity predictor: the scene rules hold for both.
std::vector<std::unique_ptr<BehaviorPredictor>> BothKinds() {
  std::vector<std::unique_ptr<BehaviorPredictor>> out;
  out.push_back(MakeNetworkPredictor(Model("vbin")));
  out.push_back(MakeConstantVelocityPredictor());
  return out;
}

template <typename M>
bool Same(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && a == b;
}

void ExpectDistribution(const std::array<double, 3>& p) {
  double sum = 0;
  for (const double x : p) {
    EXPECT_GE(x, 0.0);
    sum += x;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

TEST(BehaviorPredictorTest, NamesAndLoading) {
  EXPECT_EQ(LoadBehaviorPredictor("cv")->name(), "cv");
  EXPECT_EQ(LoadBehaviorPredictor(kModels + "/vbin.safetensors")->name(), "vbin");
  EXPECT_EQ(LoadBehaviorPredictor(kModels + "/vlstm.safetensors")->name(), "vlstm");
  try {
    LoadBehaviorPredictor("no/such/model.safetensors");
    FAIL() << "expected FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "no/such/model.safetensors");
  }
  EXPECT_STREQ(ToString(LikelihoodSource::kModel), "model");
  EXPECT_STREQ(ToString(LikelihoodSource::kPadded), "padded");
  EXPECT_STREQ(ToString(LikelihoodSource::kPrior), "prior");
  EXPECT_THROW(MakeNetworkPredictor(BehaviorModel{}), std::invalid_argument);
}

TEST(BehaviorPredictorTest, EmptySceneGivesEmptyResult) {
  const Road road = ThreeLanes();
  EXPECT_TRUE(MakeNetworkPredictor(Model("vbin"))->Predict(road, {}).empty());
  EXPECT_TRUE(MakeConstantVelocityPredictor()->Predict(road, {}).empty());
}

TEST(BehaviorPredictorTest, BadScenesAreRefusedNamingTheVehicle) {
  const Road road = ThreeLanes();
  for (const auto& predictor : BothKinds()) {
    std::vector<VehicleHistory> scene = BusyScene(road, kHistoryFrames);
    scene[2].states[3].v_lat = std::nan("");
    EXPECT_THAT([&] { predictor->Predict(road, scene); },
                testing::ThrowsMessage<std::invalid_argument>(
                    testing::HasSubstr("vehicle 3 has a non-finite state 3")));
    scene = BusyScene(road, kHistoryFrames);
    scene[4].id = 2;
    EXPECT_THAT([&] { predictor->Predict(road, scene); },
                testing::ThrowsMessage<std::invalid_argument>(
                    testing::HasSubstr("vehicle 2 appears more than once")));
    scene = BusyScene(road, kHistoryFrames);
    scene[1].states.clear();
    EXPECT_THAT([&] { predictor->Predict(road, scene); },
                testing::ThrowsMessage<std::invalid_argument>(
                    testing::HasSubstr("vehicle 2 has no states")));
    scene = BusyScene(road, kHistoryFrames);
    scene[3].states.back().lane_id = 9;
    EXPECT_THAT([&] { predictor->Predict(road, scene); },
                testing::ThrowsMessage<std::invalid_argument>(
                    testing::HasSubstr("vehicle 4 is on lane 9")));
  }
}

TEST(BehaviorPredictorTest, OneStateVehicleGetsTheLaneKeepPriorAndStillServesAsNeighbour) {
  const Road road = ThreeLanes();
  auto predictor = MakeNetworkPredictor(Model("vbin"));
  // Middle lane: both changes exist, 0.05 each; leftmost lane: LCL does not exist.
  std::vector<VehicleHistory> scene = {Steady(road, 7, 400, Centre(road, 2), 25, 0, 1),
                                       Steady(road, 8, 600, Centre(road, 1), 25, 0, 1)};
  const std::vector<BehaviorLikelihood> out = predictor->Predict(road, scene);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].id, 7);
  EXPECT_EQ(out[0].source, LikelihoodSource::kPrior);
  EXPECT_NEAR(out[0].p[0], kPriorLaneKeep, 1e-12);
  EXPECT_NEAR(out[0].p[1], (1 - kPriorLaneKeep) / 2, 1e-12);
  EXPECT_NEAR(out[0].p[2], (1 - kPriorLaneKeep) / 2, 1e-12);
  EXPECT_EQ(out[1].source, LikelihoodSource::kPrior);
  EXPECT_NEAR(out[1].p[0], kPriorLaneKeep, 1e-12);
  EXPECT_EQ(out[1].p[1], 0.0);
  EXPECT_NEAR(out[1].p[2], 1 - kPriorLaneKeep, 1e-12);

  // A vehicle seen once, 12 m ahead of a full-history target, is its (padded) front neighbour:
  // the target's prediction is the one with that vehicle's back-extrapolated full history.
  const VehicleHistory target = Steady(road, 1, 500, Centre(road, 2) + 0.4, 25, 0.3, 20);
  const std::vector<VehicleHistory> with_new = {target,
                                                Steady(road, 2, 512, Centre(road, 2), 20, 0, 1)};
  const std::vector<VehicleHistory> with_full = {target,
                                                 Steady(road, 2, 512, Centre(road, 2), 20, 0, 20)};
  const std::vector<VehicleHistory> alone = {target};
  const BehaviorLikelihood a = predictor->Predict(road, with_new)[0];
  const BehaviorLikelihood b = predictor->Predict(road, with_full)[0];
  const BehaviorLikelihood c = predictor->Predict(road, alone)[0];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.p[k], b.p[k], 1e-6) << k;
  double change = 0;
  for (int k = 0; k < 3; ++k) change += std::abs(a.p[k] - c.p[k]);
  EXPECT_GT(change, 1e-4) << "the new vehicle must not be replaced by a virtual one";
}

TEST(BehaviorPredictorTest, TenStateVehicleIsPaddedByConstantVelocityBackExtrapolation) {
  const Road road = ThreeLanes();
  for (const std::string kind : {"vbin", "vlstm"}) {
    auto predictor = MakeNetworkPredictor(Model(kind));
    const std::vector<BehaviorLikelihood> padded = predictor->Predict(road, BusyScene(road, 10));
    // The explicitly back-extrapolated history: the same steady motion over the whole 2 s.
    const std::vector<BehaviorLikelihood> full =
        predictor->Predict(road, BusyScene(road, kHistoryFrames));
    ASSERT_EQ(padded.size(), 5u);
    EXPECT_EQ(padded[0].source, LikelihoodSource::kPadded);
    EXPECT_EQ(full[0].source, LikelihoodSource::kModel);
    for (std::size_t v = 0; v < padded.size(); ++v) {
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(padded[v].p[k], full[v].p[k], 1e-6) << kind << v;
      ExpectDistribution(padded[v].p);
    }
    // Below kMinHistoryFrames the prior, whatever the motion.
    const std::vector<BehaviorLikelihood> young =
        predictor->Predict(road, BusyScene(road, kMinHistoryFrames - 1));
    EXPECT_EQ(young[0].source, LikelihoodSource::kPrior);
    EXPECT_EQ(predictor->Predict(road, BusyScene(road, kMinHistoryFrames))[0].source,
              LikelihoodSource::kPadded);
  }
}

TEST(BehaviorPredictorTest, OffRoadVehicleGetsLaneKeep) {
  const Road road = ThreeLanes();
  std::vector<VehicleHistory> scene = BusyScene(road, kHistoryFrames);
  scene.push_back(Steady(road, 9, 500, Centre(road, 1) + 6.0, 25, 0, kHistoryFrames));
  ASSERT_EQ(scene.back().last().lane_id, 0);
  for (const auto& predictor : BothKinds()) {
    const std::vector<BehaviorLikelihood> out = predictor->Predict(road, scene);
    ASSERT_EQ(out.size(), 6u);
    EXPECT_EQ(out[5].id, 9);
    EXPECT_EQ(out[5].source, LikelihoodSource::kPrior);
    EXPECT_EQ(out[5].p, (std::array<double, 3>{1.0, 0.0, 0.0}));
    EXPECT_EQ(out[0].source, LikelihoodSource::kModel);
  }
}

TEST(BehaviorPredictorTest, ChangesTowardsMissingLanesHaveProbabilityZero) {
  const Road road = ThreeLanes();
  auto predictor = MakeNetworkPredictor(Model("vbin"));
  // Drifting towards the road edges at 0.5 m/s: the networks would put mass on the change.
  const std::vector<VehicleHistory> scene = {
      Steady(road, 1, 500, Centre(road, 1) + 1.2, 25, 0.5, kHistoryFrames),
      Steady(road, 2, 500, Centre(road, 3) - 1.2, 25, -0.5, kHistoryFrames),
      Steady(road, 3, 560, Centre(road, 2) + 1.2, 25, 0.5, kHistoryFrames)};
  const std::vector<BehaviorLikelihood> out = predictor->Predict(road, scene);
  EXPECT_EQ(out[0].p[static_cast<int>(Behavior::kLeft)], 0.0);
  EXPECT_GT(out[0].p[static_cast<int>(Behavior::kRight)], 0.0);
  EXPECT_EQ(out[1].p[static_cast<int>(Behavior::kRight)], 0.0);
  EXPECT_GT(out[1].p[static_cast<int>(Behavior::kLeft)], 0.0);
  for (const BehaviorLikelihood& l : out) ExpectDistribution(l.p);
  // In the middle lane the same drift is a likely change left.
  EXPECT_EQ(out[2].source, LikelihoodSource::kModel);
  EXPECT_GT(out[2].p[static_cast<int>(Behavior::kLeft)],
            out[2].p[static_cast<int>(Behavior::kRight)]);
}

TEST(BehaviorPredictorTest, TemperatureIsApplied) {
  const Road road = ThreeLanes();
  BehaviorModel hot = Model("vbin");
  BehaviorModel cold = Model("vbin");
  cold.temperature = 1.0;
  hot.temperature = 2.0;
  const std::vector<VehicleHistory> scene = BusyScene(road, kHistoryFrames);
  const BehaviorLikelihood a = MakeNetworkPredictor(std::move(cold))->Predict(road, scene)[0];
  const BehaviorLikelihood b = MakeNetworkPredictor(std::move(hot))->Predict(road, scene)[0];
  // Middle lane: nothing is masked, so T = 2 is ApplyTemperature(2) of the T = 1 output.
  std::vector<PredictionRow> rows(1);
  rows[0].p = a.p;
  ApplyTemperature(rows, 2.0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.p[k], rows[0].p[k], 1e-6) << k;
  EXPECT_GT(std::abs(a.p[0] - b.p[0]), 1e-4);
}

// --- Constant velocity. ---

TEST(ConstantVelocityPredictorTest, LateralDriftDecides) {
  const Road road = ThreeLanes();
  auto cv = MakeConstantVelocityPredictor({.horizon_s = 3.0, .confidence = 0.9});
  // Lane 2, 1.0 m left of its centre at 0.5 m/s: in 3 s 2.5 m left of the centre, past the
  // dividing line at 1.83 m.
  const std::vector<VehicleHistory> scene = {
      Steady(road, 1, 500, Centre(road, 2) + 1.0, 25, 0.5, kHistoryFrames),
      Steady(road, 2, 450, Centre(road, 2), 25, 0.0, kHistoryFrames),
      Steady(road, 3, 400, Centre(road, 1) + 1.0, 25, 0.5, kHistoryFrames),
      Steady(road, 4, 350, Centre(road, 2) - 1.0, 25, -0.5, kHistoryFrames),
      // 0.2 m/s from the centre: 0.6 m in 3 s, stays in the lane.
      Steady(road, 5, 300, Centre(road, 2), 25, 0.2, kHistoryFrames),
      Steady(road, 6, 250, Centre(road, 2) + 1.0, 25, 0.5, 10)};
  const std::vector<BehaviorLikelihood> out = cv->Predict(road, scene);
  const std::array<std::array<double, 3>, 6> expected = {{
      {0.05, 0.9, 0.05},  // LCL
      {0.9, 0.05, 0.05},  // LK
      {0.9, 0.0, 0.1},    // leftmost lane: no LCL, LK
      {0.05, 0.05, 0.9},  // LCR
      {0.9, 0.05, 0.05},  // LK
      {0.05, 0.9, 0.05},  // LCL on a padded history
  }};
  for (std::size_t v = 0; v < out.size(); ++v) {
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(out[v].p[k], expected[v][k], 1e-12) << v << " " << k;
  }
  EXPECT_EQ(out[0].source, LikelihoodSource::kModel);
  EXPECT_EQ(out[5].source, LikelihoodSource::kPadded);
  EXPECT_THROW(MakeConstantVelocityPredictor({.horizon_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(MakeConstantVelocityPredictor({.confidence = 1.5}), std::invalid_argument);
}

// --- Offline and online features are the same: generated traffic. ---

// The scene at a sample's frame as the planner would see it: every vehicle observed for the
// whole 2 s (the dataset's neighbour candidates), in track order.
struct Frame {
  std::vector<VehicleHistory> scene;
  std::vector<std::size_t> samples;  // dataset sample indices at the frame
  std::vector<std::size_t> targets;  // their scene indices
};

Frame FrameOf(const BehaviorDataset& ds, std::int32_t frame) {
  Frame f;
  const Recording& rec = ds.recordings()[0];
  std::map<std::uint32_t, std::size_t> scene_index;
  for (std::size_t t = 0; t < rec.tracks.size(); ++t) {
    VehicleHistory h = ds.History(0, static_cast<std::int32_t>(t), frame);
    if (rec.tracks[t].At(frame) == nullptr || !h.complete()) continue;
    scene_index[static_cast<std::uint32_t>(t)] = f.scene.size();
    f.scene.push_back(std::move(h));
  }
  for (std::size_t i = 0; i < ds.samples().size(); ++i) {
    const BehaviorSample& s = ds.samples()[i];
    if (s.recording != 0 || s.frame != frame) continue;
    f.samples.push_back(i);
    f.targets.push_back(scene_index.at(s.track));
  }
  return f;
}

std::vector<std::int32_t> BusiestFrames(const BehaviorDataset& ds, std::size_t count) {
  std::map<std::int32_t, int> per_frame;
  for (const BehaviorSample& s : ds.samples()) ++per_frame[s.frame];
  std::vector<std::pair<int, std::int32_t>> order;
  for (const auto& [frame, n] : per_frame) order.push_back({-n, frame});
  std::sort(order.begin(), order.end());
  std::vector<std::int32_t> out;
  for (std::size_t k = 0; k < order.size() && out.size() < count; k += 7) {
    out.push_back(order[k].second);
  }
  return out;
}

TEST(SceneBatchTest, SceneBatchIsTheDatasetBatch) {
  const BehaviorDataset& ds = GeneratedDataset();
  ASSERT_GT(ds.samples().size(), 1000u);
  const FeatureNormalization norm = Model("vbin").normalization;
  auto vbin = Model("vbin").net;
  auto vlstm = Model("vlstm").net;
  int virtual_slots = 0, grid_cells = 0;
  for (const std::int32_t frame : BusiestFrames(ds, 4)) {
    const Frame f = FrameOf(ds, frame);
    ASSERT_GE(f.samples.size(), 10u) << frame;
    for (const bool with_grid : {false, true}) {
      BehaviorBatch offline, online;
      ds.Gather(f.samples, norm, offline, with_grid);
      BuildSceneBatch(ds.recordings()[0].road, f.scene, f.targets, norm, with_grid, online);
      EXPECT_TRUE(Same(online.maneuver, offline.maneuver)) << frame;
      EXPECT_EQ(online.target_row, offline.target_row);
      EXPECT_EQ(online.neighbor_row, offline.neighbor_row);
      EXPECT_EQ(online.grid_row, offline.grid_row);
      EXPECT_TRUE(Same(online.connection, offline.connection));
      EXPECT_TRUE(Same(online.areas, offline.areas));
      EXPECT_EQ(online.area_valid, offline.area_valid);
      for (BehaviorNet<float>* net : {vbin.get(), vlstm.get()}) {
        nn::Matrix<float> a, b;
        net->Forward(offline, a);
        net->Forward(online, b);
        EXPECT_TRUE(Same(a, b)) << net->kind() << " at frame " << frame;
      }
      for (const std::size_t i : f.samples) {
        for (const std::int32_t n : ds.samples()[i].neighbor) virtual_slots += n < 0 ? 1 : 0;
      }
      for (const int g : offline.grid_row) grid_cells += g >= 0 ? 1 : 0;
    }
  }
  // The comparison covered virtual neighbours and grid occupants.
  EXPECT_GT(virtual_slots, 0);
  EXPECT_GT(grid_cells, 0);
}

// The mean rule (an ablation) blanks exactly the virtual slots: their maneuver rows and the
// target's connection features towards them become the training means (zero), everything about
// the real vehicles and SIMP's insertion areas stays as under the protocol's rule.
TEST(SceneBatchTest, MeanRuleBlanksTheVirtualSlotsAndNothingElse) {
  const Road road = ThreeLanes();
  const std::vector<VehicleHistory> scene = BusyScene(road, kHistoryFrames);
  const std::array<int, kNeighbors> chosen = SelectNeighbors(scene, 0, road);
  FeatureNormalization norm = Model("vbin").normalization;
  ASSERT_EQ(norm.virtual_neighbors, VirtualNeighbors::kShiftedTarget);
  const std::vector<std::size_t> targets = {0};
  BehaviorBatch protocol, mean;
  BuildSceneBatch(road, scene, targets, norm, false, protocol);
  norm.virtual_neighbors = VirtualNeighbors::kMean;
  BuildSceneBatch(road, scene, targets, norm, false, mean);
  ASSERT_TRUE(Same(protocol.areas, mean.areas));
  ASSERT_EQ(protocol.neighbor_row, mean.neighbor_row);
  int virtual_slots = 0;
  for (int k = 0; k < kNeighbors; ++k) {
    const int row = mean.neighbor_row[static_cast<std::size_t>(k)];
    const bool is_virtual = chosen[static_cast<std::size_t>(k)] < 0;
    virtual_slots += is_virtual ? 1 : 0;
    if (is_virtual) {
      EXPECT_TRUE(mean.maneuver.row(row).isZero(0)) << ToString(static_cast<NeighborSlot>(k));
      EXPECT_TRUE(mean.connection.row(k).isZero(0));
      EXPECT_FALSE(protocol.maneuver.row(row).isZero(0));
    } else {
      EXPECT_EQ(mean.maneuver.row(row), protocol.maneuver.row(row));
      EXPECT_EQ(mean.connection.row(k), protocol.connection.row(k));
    }
  }
  // The scene has a front, a rear and one vehicle either side: the other four slots are empty.
  EXPECT_EQ(virtual_slots, 4);
  EXPECT_EQ(mean.maneuver.row(mean.target_row[0]), protocol.maneuver.row(protocol.target_row[0]));
}

TEST(SceneBatchTest, PredictGivesTheEvaluatedProbabilities) {
  const BehaviorDataset& ds = GeneratedDataset();
  const Road& road = ds.recordings()[0].road;
  for (const std::string kind : {"vbin", "vlstm"}) {
    const BehaviorModel model = Model(kind);
    auto predictor = MakeNetworkPredictor(Model(kind));
    for (const std::int32_t frame : BusiestFrames(ds, 3)) {
      const Frame f = FrameOf(ds, frame);
      const std::vector<PredictionRow> rows = PredictSamples(model, ds, f.samples);
      const std::vector<BehaviorLikelihood> out = predictor->Predict(road, f.scene);
      ASSERT_EQ(out.size(), f.scene.size());
      for (std::size_t k = 0; k < f.samples.size(); ++k) {
        const BehaviorLikelihood& l = out[f.targets[k]];
        EXPECT_EQ(l.id, ds.events()[ds.samples()[f.samples[k]].event].vehicle_id);
        EXPECT_EQ(l.source, LikelihoodSource::kModel);
        // The evaluated probabilities with the changes towards missing lanes removed.
        const ObservedState& x = f.scene[f.targets[k]].last();
        std::array<double, 3> p = rows[k].p;
        if (!road.LeftOf(x.lane_id, x.s)) p[1] = 0;
        if (!road.RightOf(x.lane_id, x.s)) p[2] = 0;
        const double sum = p[0] + p[1] + p[2];
        for (int b = 0; b < 3; ++b) EXPECT_NEAR(l.p[b], p[b] / sum, 1e-5) << kind << " " << k;
      }
    }
  }
}

}  // namespace
}  // namespace mpdm
