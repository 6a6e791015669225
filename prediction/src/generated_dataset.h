#pragma once
// Tests and benchmarks only: behaviour datasets of generated dense US-101 traffic, so that they
// need no recording on disk.

#include <cstdint>

#include "mpdm/prediction/dataset.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {

// `minutes` of traffic after a 60 s warm-up, split by `options`.
inline BehaviorDataset GenerateBehaviorDataset(double minutes, std::uint64_t seed,
                                               const DatasetOptions& options = {}) {
  GeneratorOptions g;
  g.minutes = minutes;
  g.seed = seed;
  g.warmup_s = 60.0;
  const GeneratedTraffic traffic = GenerateTraffic(MakeScenario("us101-dense"), g);
  return BehaviorDataset::Build(BuildRecordings(traffic.table), options);
}

// One minute (about 1,500 samples, every split populated), built once per test binary.
inline const BehaviorDataset& GeneratedDataset() {
  static const BehaviorDataset ds = GenerateBehaviorDataset(1.0, 11);
  return ds;
}

}  // namespace mpdm
