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

#include "forward_benchmark.h"
#include "mpdm/common/units.h"
#include "mpdm/prediction/behavior_predictor.h"
#include "mpdm/prediction/models.h"
#include "synthetic_batch.h"

namespace mpdm {
namespace {

// Multiply-add FLOPs (2 per multiply-add) of the matrix products of one forward pass, the
// elementwise gates and activations left out (a few per cent).
double ProductFlops(const std::string& kind, const BehaviorNetConfig& c, const BehaviorBatch& b) {
  const auto gru = [&](double rows) {
    const double g = 3.0 * c.encoding;
    return rows * 2 * (c.frames * c.maneuver_features * g + (c.frames - 1) * c.encoding * g);
  };
  const double targets = b.num_targets();
  const double decoder = 2.0 * c.decoder_hidden * c.classes;
  if (kind == "vlstm")
    return gru(targets) + targets * (2.0 * c.encoding * c.decoder_hidden + decoder);
  const double piu = 2.0 * c.neighbors * (2 * c.encoding + c.connection_features) * c.piu;
  const double niu = 2.0 * (c.neighbors * c.piu * c.niu_hidden + c.niu_hidden * c.niu_hidden +
                            c.niu_hidden * c.niu_output);
  return gru(b.num_vehicles()) +
         targets * (piu + niu + 2.0 * (c.niu_output + c.encoding) * c.decoder_hidden + decoder);
}

void BM_Inference(benchmark::State& state, const std::string& kind) {
  const int targets = static_cast<int>(state.range(0));
  Eigen::setNbThreads(1);
  auto net = MakeBehaviorNet<float>(kind, BehaviorNetConfig{}, 1);
  const BehaviorBatch scene = SyntheticBehaviorBatch(targets, 2);
  TimeForward(state, *net, scene);
  state.counters["vehicles"] = scene.num_vehicles();
  state.counters["flops"] = benchmark::Counter(ProductFlops(kind, net->config(), scene),
                                               benchmark::Counter::kIsIterationInvariantRate);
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

// What one core reaches on a large float matrix product with the same Eigen GEMM kernel as the
// networks' layers: the practical peak the forward pass's FLOP rate is measured against
// (docs/speed.md). "flops" is the rate in FLOP/s (multiply and add counted apart).
void BM_GemmPeak(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Eigen::setNbThreads(1);
  const nn::Matrix<float> a = nn::Matrix<float>::Random(n, n), b = nn::Matrix<float>::Random(n, n);
  nn::Matrix<float> c(n, n);
  for (auto _ : state) {
    c.noalias() = a * b.transpose();
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  state.counters["flops"] =
      benchmark::Counter(2.0 * n * n * n, benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_GemmPeak)->Arg(512)->Arg(1024)->Unit(benchmark::kMicrosecond);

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
  CountPerTarget(state, vehicles);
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
