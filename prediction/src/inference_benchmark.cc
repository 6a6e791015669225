// Inference time of VBIN and VLSTM (float, one thread, inference mode) for scenes of N_a = 1, 8,
// 32 and 128 prediction targets, the planner's use: every cycle predicts all tracked vehicles.
// A scene has about 3 N_a distinct vehicle rows: the targets, whose neighbours are mostly each
// other, plus untracked and virtual neighbours. Reported: time per scene and per target
// ("per_target").
//
// BM_Predict is the whole service the planner calls, BehaviorPredictor::Predict with the bundled
// models (models/*.safetensors), on a generated scene of N tracked vehicles with 2 s of history:
// checks, neighbour search, features, the batch, the network and the lane masking.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "mpdm/common/units.h"
#include "mpdm/prediction/behavior_predictor.h"
#include "mpdm/prediction/models.h"

namespace mpdm {
namespace {

// Targets are rows 0..N_a-1 along a road; each one's 8 neighbours: the 4 nearest other targets
// and 4 of the non-target rows near it (2 N_a of them), so rows are shared by several targets as
// in real traffic.
BehaviorBatch Scene(int targets, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&] { return static_cast<float>(nn::UniformDraw(rng, -1, 1)); };
  const int others = 2 * targets, vehicles = targets + others;
  BehaviorBatch b;
  b.maneuver.resize(vehicles, kHistoryFrames * kManeuverFeatures);
  for (Eigen::Index i = 0; i < b.maneuver.size(); ++i) b.maneuver.data()[i] = uniform();
  for (int a = 0; a < targets; ++a) {
    b.target_row.push_back(a);
    for (int j = 0; j < kNeighbors; ++j) {
      int row;
      if (j < 4 && targets > 1) {
        const int offset = (j / 2 + 1) * (j % 2 == 0 ? 1 : -1);  // +1, -1, +2, -2
        row = ((a + offset) % targets + targets) % targets;
        if (row == a) row = targets + (2 * a) % others;
      } else {
        row = targets + (2 * a + j) % others;
      }
      b.neighbor_row.push_back(row);
    }
    b.label.push_back(-1);
  }
  b.connection.resize(Eigen::Index{targets} * kNeighbors, kConnectionFeatures);
  for (Eigen::Index i = 0; i < b.connection.size(); ++i) b.connection.data()[i] = uniform();
  return b;
}

void BM_Inference(benchmark::State& state, const std::string& kind) {
  const int targets = static_cast<int>(state.range(0));
  Eigen::setNbThreads(1);
  auto net = MakeBehaviorNet<float>(kind, BehaviorNetConfig{}, 1);
  net->set_training(false);
  const BehaviorBatch scene = Scene(targets, 2);
  nn::Matrix<float> logits;
  net->Forward(scene, logits);  // sizes the buffers
  for (auto _ : state) {
    net->Forward(scene, logits);
    benchmark::DoNotOptimize(logits.data());
    benchmark::ClobberMemory();
  }
  state.counters["vehicles"] = scene.num_vehicles();
  state.counters["per_target"] = benchmark::Counter(
      static_cast<double>(targets),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

BENCHMARK_CAPTURE(BM_Inference, vbin, std::string("vbin"))
    ->Arg(1)
    ->Arg(8)
    ->Arg(32)
    ->Arg(128)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Inference, vlstm, std::string("vlstm"))
    ->Arg(1)
    ->Arg(8)
    ->Arg(32)
    ->Arg(128)
    ->Unit(benchmark::kMicrosecond);

// Dense traffic on a straight five-lane road: vehicles 25 m apart in each lane, 20-30 m/s, up to
// 0.3 m/s of lateral drift and 0.5 m off their lane centre, 2 s of steady history each.
struct TrafficScene {
  Road road;
  std::vector<VehicleHistory> vehicles;
};

TrafficScene MakeTrafficScene(int vehicles, std::uint64_t seed) {
  constexpr int kLanes = 5;
  constexpr double kSpacing = 25.0;
  std::mt19937_64 rng(seed);
  const auto uniform = [&](double lo, double hi) { return nn::UniformDraw(rng, lo, hi); };
  SyntheticRoadSpec spec;
  spec.main_lanes = kLanes;
  spec.length = 400.0 + kSpacing * (vehicles / kLanes + 1);
  TrafficScene scene{Road::FromSpec(spec), {}};
  for (int i = 0; i < vehicles; ++i) {
    const Lane& lane = scene.road.lane(i % kLanes + 1);
    const double s = 250.0 + kSpacing * (i / kLanes) + uniform(-5, 5);
    const double d = lane.centre_offset(s) + uniform(-0.5, 0.5);
    const double v_long = uniform(20, 30), v_lat = uniform(-0.3, 0.3);
    VehicleHistory h;
    h.id = i + 1;
    for (int k = 0; k < kHistoryFrames; ++k) {
      const double t = kFrameSeconds * (k - (kHistoryFrames - 1));
      h.states.push_back(Observe(scene.road, s + v_long * t, d + v_lat * t, v_long, v_lat, 0.0));
    }
    scene.vehicles.push_back(std::move(h));
  }
  return scene;
}

void BM_Predict(benchmark::State& state, const std::string& kind) {
  const int vehicles = static_cast<int>(state.range(0));
  Eigen::setNbThreads(1);
  const std::unique_ptr<BehaviorPredictor> predictor =
      LoadBehaviorPredictor(std::string(MPDM_MODELS_DIR) + "/" + kind + ".safetensors");
  const TrafficScene scene = MakeTrafficScene(vehicles, 3);
  predictor->Predict(scene.road, scene.vehicles);  // sizes the buffers
  for (auto _ : state) {
    std::vector<BehaviorLikelihood> out = predictor->Predict(scene.road, scene.vehicles);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.counters["per_target"] = benchmark::Counter(
      static_cast<double>(vehicles),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

BENCHMARK_CAPTURE(BM_Predict, vbin, std::string("vbin"))
    ->Arg(1)
    ->Arg(8)
    ->Arg(32)
    ->Arg(128)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Predict, vlstm, std::string("vlstm"))
    ->Arg(1)
    ->Arg(8)
    ->Arg(32)
    ->Arg(128)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
