// Building the behaviour dataset of a 15-minute recording (issue target: under 5 s on one core).
// The recording is generated congested US-101-like traffic, the densest of the scenarios.
#include <benchmark/benchmark.h>

#include "mpdm/prediction/dataset.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {
namespace {

const Recording& FifteenMinutes() {
  static const Recording rec = [] {
    GeneratorOptions options;
    options.minutes = 15;
    options.seed = 7;
    const GeneratedTraffic traffic = GenerateTraffic(MakeScenario("us101-congested"), options);
    return BuildRecordings(traffic.table).front();
  }();
  return rec;
}

void BM_BuildDataset(benchmark::State& state) {
  const Recording& rec = FifteenMinutes();  // generated and loaded before the timing
  std::size_t samples = 0, events = 0;
  for (auto _ : state) {
    BehaviorDataset ds = BehaviorDataset::Build({rec}, {});
    samples = ds.samples().size();
    events = ds.events().size();
    benchmark::DoNotOptimize(ds.samples().data());
  }
  std::size_t points = 0;
  for (const Track& t : rec.tracks) points += t.points.size();
  state.counters["vehicles_per_frame"] =
      static_cast<double>(points) / static_cast<double>(rec.FrameCount());
  state.counters["samples"] = static_cast<double>(samples);
  state.counters["events"] = static_cast<double>(events);
}
BENCHMARK(BM_BuildDataset)->Unit(benchmark::kMillisecond)->MinTime(3.0);

void BM_GatherBatch(benchmark::State& state) {
  static const BehaviorDataset ds = BehaviorDataset::Build({FifteenMinutes()}, {});
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < ds.samples().size() && ids.size() < 256; i += 97) ids.push_back(i);
  BehaviorBatch batch;
  const FeatureNormalization norm = FeatureNormalization::Identity();
  for (auto _ : state) {
    ds.Gather(ids, norm, batch, state.range(0) != 0);
    benchmark::DoNotOptimize(batch.maneuver.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(ids.size()));
}
BENCHMARK(BM_GatherBatch)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
