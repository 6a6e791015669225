#pragma once
// Closed-loop multi-agent simulation: every step, each vehicle's driver looks at the same world
// snapshot and commands a control; then all vehicles move together. Deterministic: the same world,
// drivers and options give the same trajectory, bit for bit.

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "mpdm/forward_sim/world.h"

namespace mpdm {

// Anything that drives a vehicle: the closed-loop policies of policies/, a replayed recording, the
// ego's planner. Drivers may keep state (a lane change in progress) and are cloned for rollouts.
class Driver {
 public:
  virtual ~Driver() = default;
  // The control for vehicle `self` given the world at time t (s).
  virtual Control Act(const World& world, std::size_t self, double t) = 0;
  virtual std::unique_ptr<Driver> Clone() const = 0;
  virtual std::string name() const = 0;
};

// A simulation produced a non-finite state or control: what() names the vehicle id, the step and
// the driver, so the cause can be found instead of NaN spreading silently.
class SimulationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SimulationOptions {
  double dt = 0.1;  // s, > 0 (0.2 allowed for planner rollouts)
};

class Simulator {
 public:
  // One driver per vehicle, in the world's order. Preconditions: sizes match, drivers non-null,
  // dt > 0 (std::invalid_argument otherwise).
  Simulator(World world, std::vector<std::unique_ptr<Driver>> drivers,
            SimulationOptions options = {});

  void Step();
  void Run(int steps);

  double time() const { return time_; }
  long step_count() const { return steps_; }
  double dt() const { return options_.dt; }
  const World& world() const { return world_; }
  Driver& driver(std::size_t i) { return *drivers_[i]; }
  const Driver& driver(std::size_t i) const { return *drivers_[i]; }

  void AddVehicle(World::Vehicle vehicle, std::unique_ptr<Driver> driver);
  // Swaps the last vehicle into i, as World::Remove.
  void RemoveVehicle(std::size_t i);

 private:
  World world_;
  std::vector<std::unique_ptr<Driver>> drivers_;
  SimulationOptions options_;
  std::vector<VehicleState> next_;
  double time_ = 0;
  long steps_ = 0;
};

}  // namespace mpdm
