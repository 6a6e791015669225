// Traffic generation speed: one minute of recorded us101-dense traffic (after a 60 s warm-up
// that fills the road), reported as simulated seconds per wall-clock second and as vehicle
// steps (one vehicle advanced by 0.1 s, its row written) per second.
#include <benchmark/benchmark.h>

#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {
namespace {

void BM_GenerateUs101DenseMinute(benchmark::State& state) {
  const ScenarioSpec scenario = MakeScenario("us101-dense");
  GeneratorOptions options;
  options.minutes = 1.0;
  options.warmup_s = 60.0;
  options.seed = 1;
  double simulated_s = 0;
  double vehicle_steps = 0;
  for (auto _ : state) {
    const GeneratedTraffic traffic = GenerateTraffic(scenario, options);
    benchmark::DoNotOptimize(traffic.table.rows.data());
    simulated_s += traffic.simulated_s;
    vehicle_steps +=
        static_cast<double>(traffic.warmup.vehicle_steps + traffic.recorded.vehicle_steps);
  }
  state.counters["sim_s_per_s"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
  state.counters["vehicle_steps_per_s"] =
      benchmark::Counter(vehicle_steps, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_GenerateUs101DenseMinute)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
