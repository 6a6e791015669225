// Throughput of closed-loop rollouts: forward_sim stepping vehicles driven by the policies.
//
//   BM_Step/N       one Simulator::Step of N vehicles on a 5-lane highway; items = vehicle-steps
//   BM_Act/N        the policies' share alone: every driver's Act on a fixed world
//   BM_Rollout/30   one MPDM-like rollout: copy the prototype world, clone the drivers, build the
//                   Simulator, 40 steps of 0.1 s (4 s); time per iteration = time per rollout
//   BM_RolloutEgoChange/30  the same with an ego candidate "LCL-keep" that finds its gap at once
//   and
//                   so plans its path inside every rollout (as a freshly made candidate policy
//                   does)
//   BM_PlanLaneChangePath  one lane change path at 30 m/s (OMPL Dubins + ~160-point polyline)

#include <algorithm>
#include <cstdint>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/lane_policies.h"

namespace mpdm {
namespace {

constexpr int kLanes = 5;
constexpr double kSpacing = 30.0;  // m between vehicles in a lane, on average
// Long enough that no vehicle leaves the road between resets of the scene.
constexpr double kRoadLength = 10000.0;
constexpr long kStepsPerScene = 1000;  // 100 s, ~3 km

const Road& Highway() {
  static const Road road = [] {
    SyntheticRoadSpec spec;
    spec.main_lanes = kLanes;
    spec.length = kRoadLength;
    return Road::FromSpec(spec);
  }();
  return road;
}

struct Scene {
  std::vector<World::Vehicle> vehicles;
  std::vector<std::unique_ptr<Driver>> drivers;
};

// `n` vehicles spread over the lanes front to back at ~30 m, faster lanes on the left, each with
// its own desired speed; every eighth vehicle changes lanes (direction away from the road edge).
Scene MakeScene(int n) {
  const Road& road = Highway();
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> jitter(-5.0, 5.0);
  std::uniform_real_distribution<double> speed_jitter(-2.0, 2.0);
  Scene scene;
  const int per_lane = (n + kLanes - 1) / kLanes;
  for (int i = 0; i < n; ++i) {
    const int lane = 1 + i % kLanes;
    const int rank = i / kLanes;
    const double lane_speed = 32.0 - 2.0 * (lane - 1);  // 32 m/s on the left .. 24 on the right
    World::Vehicle v;
    v.id = i + 1;
    const double s = 100.0 + (per_lane - rank) * kSpacing + jitter(rng);
    v.state.x = s;
    v.state.y = road.lane(lane).centre_offset(s);
    v.state.speed = lane_speed + speed_jitter(rng);
    scene.vehicles.push_back(v);

    PolicyParams params;
    params.idm.v0 = lane_speed + 1.0 + speed_jitter(rng);
    if (i % 8 == 3) {
      const LateralIntent direction = lane == 1 ? LateralIntent::kRight : LateralIntent::kLeft;
      scene.drivers.push_back(
          std::make_unique<LaneChangePolicy>(params, direction, SpeedVariant::kKeep));
    } else {
      const SpeedVariant variant = i % 5 == 0   ? SpeedVariant::kAccelerate
                                   : i % 7 == 0 ? SpeedVariant::kDecelerate
                                                : SpeedVariant::kKeep;
      scene.drivers.push_back(std::make_unique<LaneKeepPolicy>(params, variant));
    }
  }
  return scene;
}

std::vector<std::unique_ptr<Driver>> CloneAll(const std::vector<std::unique_ptr<Driver>>& in) {
  std::vector<std::unique_ptr<Driver>> out;
  out.reserve(in.size());
  for (const auto& d : in) out.push_back(d->Clone());
  return out;
}

void BM_Step(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Scene scene = MakeScene(n);
  const World prototype(&Highway(), scene.vehicles);
  auto sim = std::make_unique<Simulator>(prototype, CloneAll(scene.drivers));
  for (auto _ : state) {
    if (sim->step_count() == kStepsPerScene) {
      state.PauseTiming();
      sim = std::make_unique<Simulator>(prototype, CloneAll(scene.drivers));
      state.ResumeTiming();
    }
    sim->Step();
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_Step)->Arg(30)->Arg(60);

void BM_Act(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Scene scene = MakeScene(n);
  const World world(&Highway(), scene.vehicles);
  for (auto _ : state) {
    for (std::size_t i = 0; i < world.size(); ++i) {
      benchmark::DoNotOptimize(scene.drivers[i]->Act(world, i, 0.0));
    }
  }
  state.SetItemsProcessed(state.iterations() * n);
}
BENCHMARK(BM_Act)->Arg(30)->Arg(60);

void BM_Rollout(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  constexpr int kSteps = 40;  // 4 s at 0.1 s
  const Scene scene = MakeScene(n);
  const World prototype(&Highway(), scene.vehicles);
  for (auto _ : state) {
    Simulator sim(prototype, CloneAll(scene.drivers), SimulationOptions{0.1});
    sim.Run(kSteps);
    benchmark::DoNotOptimize(sim.world().vehicle(0).state.x);
  }
  state.SetItemsProcessed(state.iterations() * n * kSteps);
}
BENCHMARK(BM_Rollout)->Arg(30)->Unit(benchmark::kMicrosecond);

void BM_RolloutEgoChange(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  constexpr int kSteps = 40;
  Scene scene = MakeScene(n - 1);
  // The ego leads lane 3 by 80 m: lane 2 is free ahead and its first car far enough behind.
  double front = 0.0;
  for (const World::Vehicle& v : scene.vehicles) front = std::max(front, v.state.x);
  World::Vehicle ego;
  ego.id = n;
  ego.state.x = front + 80.0;
  ego.state.y = Highway().lane(3).centre_offset(ego.state.x);
  ego.state.speed = 28.0;
  scene.vehicles.push_back(ego);
  PolicyParams params;
  params.idm.v0 = 29.0;
  scene.drivers.push_back(
      std::make_unique<LaneChangePolicy>(params, LateralIntent::kLeft, SpeedVariant::kKeep));
  const World prototype(&Highway(), scene.vehicles);
  bool planned = false;
  for (auto _ : state) {
    Simulator sim(prototype, CloneAll(scene.drivers), SimulationOptions{0.1});
    sim.Run(kSteps);
    planned = dynamic_cast<const LaneChangePolicy&>(sim.driver(sim.world().size() - 1)).phase() !=
              LaneChangePhase::kWaiting;
    benchmark::DoNotOptimize(sim.world().vehicle(0).state.x);
  }
  state.SetItemsProcessed(state.iterations() * n * kSteps);
  state.counters["ego_changing"] = planned ? 1 : 0;
}
BENCHMARK(BM_RolloutEgoChange)->Arg(30)->Unit(benchmark::kMicrosecond);

void BM_PlanLaneChangePath(benchmark::State& state) {
  const Road& road = Highway();
  RoadPose pose;
  pose.s = 500.0;
  pose.d = road.lane(3).centre_offset(pose.s);
  pose.lane_id = 3;
  for (auto _ : state) {
    benchmark::DoNotOptimize(PlanLaneChangePath(road, pose, 30.0, 2));
  }
}
BENCHMARK(BM_PlanLaneChangePath)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace mpdm

BENCHMARK_MAIN();
