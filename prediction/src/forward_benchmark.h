#pragma once
// What the inference benchmarks share: timing a network's forward pass on one batch, and the
// per-target time counter.

#include <benchmark/benchmark.h>

#include "mpdm/prediction/models.h"

namespace mpdm {

// "per_target": the time of one iteration divided by `targets`.
inline void CountPerTarget(benchmark::State& state, int targets) {
  state.counters["per_target"] = benchmark::Counter(
      static_cast<double>(targets),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

// Times net.Forward(batch) in inference mode; the first call, outside the timing, sizes the
// buffers as a long-running service's would be.
inline void TimeForward(benchmark::State& state, BehaviorNet<float>& net,
                        const BehaviorBatch& batch) {
  net.set_training(false);
  nn::Matrix<float> logits;
  net.Forward(batch, logits);
  for (auto _ : state) {
    net.Forward(batch, logits);
    benchmark::DoNotOptimize(logits.data());
    benchmark::ClobberMemory();
  }
  CountPerTarget(state, batch.num_targets());
}

}  // namespace mpdm
