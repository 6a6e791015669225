#pragma once
// Live calibrated traffic: a scenario's road with its demand (arrivals at the upstream ends),
// human drivers and departures, stepped 0.1 s at a time. The traffic generator records it as an
// NGSIM table; the closed-loop evaluation puts a planner-driven ego into it (SetDriver).

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "mpdm/forward_sim/simulator.h"
#include "mpdm/traffic/driver_population.h"
#include "mpdm/traffic/generator.h"
#include "mpdm/traffic/human_driver.h"
#include "mpdm/traffic/scenario.h"

namespace mpdm {

// The random streams of a run, seeded from the scenario name and the seed: stream 1 draws the
// demand and the drivers (TrafficSimulation), stream 2 the measurement noise (the generator).
std::mt19937_64 MakeTrafficRng(const std::string& name, std::uint64_t seed, std::uint32_t stream);

class TrafficSimulation {
 public:
  // Preconditions as GenerateTraffic (InputError for a bad scenario, invalid_argument for
  // collision_check_interval < 1). Deterministic for (scenario, seed, population).
  TrafficSimulation(const ScenarioSpec& spec, std::uint64_t seed, DriverPopulation population,
                    int collision_check_interval = 1);
  ~TrafficSimulation();
  TrafficSimulation(const TrafficSimulation&) = delete;
  TrafficSimulation& operator=(const TrafficSimulation&) = delete;

  // One step of kFrameSeconds: arrivals and entries, the closed-loop step of every driver,
  // lane-change events, collisions, departures. Counts into `counters`. Throws SimulationError
  // naming the vehicle on a non-finite state.
  void Step(TrafficCounters& counters);

  const Road& road() const;
  const World& world() const;
  Simulator& simulator();
  double time() const;
  const ScenarioSpec& scenario() const;
  VehicleClass vehicle_class(std::int64_t id) const;
  long queued() const;  // demand that arrived and has not entered yet

  // Pairs of vehicle ids (smaller first) whose boxes started to overlap in the last Step.
  const std::vector<std::pair<std::int64_t, std::int64_t>>& new_collisions() const;
  // Ids that left the road in the last Step.
  const std::vector<std::int64_t>& departed() const;

  // Hands the vehicle with this id to another driver (the ego of a closed-loop run); departures
  // apply to it as to everyone. Throws std::invalid_argument for an id not on the road.
  void SetDriver(std::int64_t id, std::unique_ptr<Driver> driver);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mpdm
