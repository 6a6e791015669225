// Latency of one MPDM planning cycle (prediction included), on the machine's cores.
//
//   BM_Cycle/<predictor>/<vehicles>/<scenarios>/<threads>
//     vehicles   10, 30, 60 around the ego on a 5-lane road (about 25 m apart per lane)
//     scenarios  max joint neighbour scenarios (1, 4, 16); the ego in the middle lane has all 9
//                policies, so rollouts = 9 x scenarios
//     predictor  vbin (models/vbin.safetensors) or cv (constant velocity)
//   BM_CycleEdgeLane/30/16: the ego in the leftmost lane (6 policies).
//   BM_TrackerFrame/<vehicles>: the ego loop's tracker fed one whole world frame (what the
//     closed loop does every 0.1 s; a DDS source publishing a whole road is the same work), in
//     steady state, and the planner's input taken from it.

#include <random>

#include <benchmark/benchmark.h>

#include "mpdm/planner/planner.h"
#include "mpdm/planner/tracker.h"
#include "planner_test_scenes.h"

namespace mpdm {
namespace {

const Road& FiveLanes() {
  static const Road road = testing::StraightRoad(5, 4000.0);
  return road;
}

PlanningInput Scene(int vehicles, int ego_lane) {
  const Road& road = FiveLanes();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-4.0, 4.0);
  PlanningInput in;
  in.stamp = 100.0;
  in.ego = testing::OnLane(road, 0, ego_lane, 1000.0, 27.0);
  const int per_lane = (vehicles + 4) / 5;
  for (int i = 0; i < vehicles; ++i) {
    const int lane = 1 + i % 5;
    const int slot = i / 5 - per_lane / 2;
    double s = 1000.0 + 25.0 * slot + jitter(rng);
    if (lane == ego_lane && std::abs(s - 1000.0) < 12.0) s += 24.0;
    in.vehicles.push_back(
        testing::OnLane(road, i + 1, lane, s, 24.0 + lane * 0.5 + jitter(rng) / 4));
  }
  return in;
}

std::unique_ptr<BehaviorPredictor> Predictor(int kind) {
  return kind == 0 ? LoadBehaviorPredictor(MPDM_MODELS_DIR "/vbin.safetensors")
                   : MakeConstantVelocityPredictor();
}

void Run(benchmark::State& state, int ego_lane) {
  PlannerConfig config;
  config.max_scenarios = static_cast<int>(state.range(2));
  config.threads = static_cast<int>(state.range(3));
  MpdmPlanner planner(config, Predictor(static_cast<int>(state.range(0))));
  planner.Init(&FiveLanes());
  const PlanningInput in = Scene(static_cast<int>(state.range(1)), ego_lane);
  long rollouts = 0, sampled = 0;
  double prediction = 0;
  for (auto _ : state) {
    const Decision d = planner.RunOnce(in);
    rollouts += d.rollouts;
    sampled += d.scenarios_sampled;
    prediction += d.prediction_seconds;
    benchmark::DoNotOptimize(d.policy);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["rollouts"] = static_cast<double>(rollouts) / n;
  state.counters["scenarios"] = static_cast<double>(sampled) / n;
  state.counters["prediction_ms"] = 1e3 * prediction / n;
  state.SetLabel(state.range(0) == 0 ? "vbin" : "cv");
}

void BM_Cycle(benchmark::State& state) { Run(state, 3); }
void BM_CycleEdgeLane(benchmark::State& state) { Run(state, 1); }

BENCHMARK(BM_Cycle)
    ->ArgNames({"vbin0_cv1", "vehicles", "scenarios", "threads"})
    ->ArgsProduct({{0}, {10, 30, 60}, {16}, {2}})
    ->ArgsProduct({{0}, {30}, {1, 4}, {2}})
    ->ArgsProduct({{0}, {30}, {16}, {1}})
    ->ArgsProduct({{1}, {30}, {16}, {2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_CycleEdgeLane)
    ->ArgNames({"vbin0_cv1", "vehicles", "scenarios", "threads"})
    ->Args({0, 30, 16, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_TrackerFrame(benchmark::State& state) {
  const Road& road = FiveLanes();
  const PlanningInput scene = Scene(static_cast<int>(state.range(0)), 3);
  std::vector<World::Vehicle> vehicles;
  const auto add = [&](const TrackedVehicle& t) {
    World::Vehicle v;
    v.id = t.id;
    v.state = t.now();
    vehicles.push_back(v);
  };
  add(scene.ego);
  for (const TrackedVehicle& t : scene.vehicles) add(t);
  World world(&road, vehicles);
  SceneTracker tracker(&road);
  double t = 0;
  std::size_t handed = 0;
  for (auto _ : state) {
    tracker.ObserveFrame(world, 0, t);
    const PlanningInput in = tracker.Input();
    handed = in.vehicles.size();
    benchmark::DoNotOptimize(in.ego.history.data());
    t += 0.1;
  }
  state.counters["handed_to_planner"] = static_cast<double>(handed);
}

BENCHMARK(BM_TrackerFrame)->ArgName("vehicles")->Arg(30)->Arg(300)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
