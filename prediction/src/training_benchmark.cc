// Training throughput of VBIN and VLSTM with 1 and 2 threads (TrainOptions::threads: replicas,
// each on half of every batch): one epoch of TrainBehaviorModel over about 2,048 training samples
// (16 steps of batch 128) of a small generated recording. The iteration time is the epoch alone
// (batch gathering, forward, backward, Adam), not the normalisation statistics computed before
// it; "samples_per_s" is what `mpdm train` reports as its speed.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <string>

#include <Eigen/Core>

#include "generated_dataset.h"
#include "mpdm/prediction/training.h"

namespace mpdm {
namespace {

constexpr std::size_t kSamplesPerEpoch = 2048;

const BehaviorDataset& SmallDataset() {
  static const BehaviorDataset ds = [] {
    DatasetOptions d;
    d.train_fraction = 1.0;  // no validation split: no validation pass or temperature fit
    d.validation_fraction = 0.0;
    return GenerateBehaviorDataset(2.0, 5, d);
  }();
  return ds;
}

void BM_Train(benchmark::State& state, const std::string& kind) {
  Eigen::setNbThreads(1);
  const BehaviorDataset& ds = SmallDataset();  // built before the timing
  TrainOptions options;
  options.kind = kind;
  options.max_epochs = 1;
  options.batch_size = 128;
  options.threads = static_cast<int>(state.range(0));
  options.sample_stride = static_cast<int>(
      std::max<std::size_t>(1, ds.SamplesOf(Split::kTrain).size() / kSamplesPerEpoch));
  double samples = 0, seconds = 0;
  for (auto _ : state) {
    const TrainResult result = TrainBehaviorModel(ds, options);
    const EpochStats& epoch = result.curve.front();
    state.SetIterationTime(epoch.seconds);
    samples += static_cast<double>(result.train_samples);
    seconds += epoch.seconds;
  }
  state.counters["samples"] = samples / static_cast<double>(state.iterations());
  state.counters["samples_per_s"] = samples / seconds;
}

BENCHMARK_CAPTURE(BM_Train, vbin, std::string("vbin"))
    ->Arg(1)
    ->Arg(2)
    ->UseManualTime()
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Train, vlstm, std::string("vlstm"))
    ->Arg(1)
    ->Arg(2)
    ->UseManualTime()
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
