// Inference time of VBIN and VLSTM (float, one thread, inference mode) for scenes of N_a = 1, 8,
// 32 and 128 prediction targets, the planner's use: every cycle predicts all tracked vehicles.
// A scene has about 3 N_a distinct vehicle rows: the targets, whose neighbours are mostly each
// other, plus untracked and virtual neighbours. Reported: time per scene and per target
// ("per_target").

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>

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

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
