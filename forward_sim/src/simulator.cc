#include "mpdm/forward_sim/simulator.h"

#include <cmath>
#include <sstream>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

// `where` tells a bad control (empty) from a bad result of the vehicle model.
[[noreturn]] void Fail(const World& world, std::size_t i, long step, double t, const Driver& driver,
                       const char* what, double value, const char* where = "") {
  std::ostringstream out;
  out << "vehicle " << world.vehicle(i).id << " at step " << step << " (t=" << t << " s, driver "
      << driver.name() << "): non-finite " << what << " (" << value << ")" << where;
  throw SimulationError(out.str());
}

// The first non-finite field of a state (and its value), or nullptr.
const char* NonFiniteField(const VehicleState& s, double* value) {
  const std::pair<const char*, double> fields[] = {
      {"x", s.x},         {"y", s.y},         {"heading", s.heading},
      {"speed", s.speed}, {"accel", s.accel}, {"curvature", s.curvature}};
  for (const auto& [name, v] : fields) {
    if (!std::isfinite(v)) {
      *value = v;
      return name;
    }
  }
  return nullptr;
}

}  // namespace

Simulator::Simulator(World world, std::vector<std::unique_ptr<Driver>> drivers,
                     SimulationOptions options)
    : world_(std::move(world)), drivers_(std::move(drivers)), options_(options) {
  // Rollouts construct simulators by the thousand: the messages are built only on failure.
  if (drivers_.size() != world_.size()) {
    MPDM_CHECK_ARGUMENT(false, "drivers",
                        "has " + std::to_string(drivers_.size()) + " drivers for " +
                            std::to_string(world_.size()) + " vehicles");
  }
  for (std::size_t i = 0; i < drivers_.size(); ++i) {
    if (drivers_[i] == nullptr) {
      MPDM_CHECK_ARGUMENT(false, "drivers",
                          "driver " + std::to_string(i) + " (vehicle " +
                              std::to_string(world_.vehicle(i).id) + ") is null");
    }
  }
  if (!(std::isfinite(options_.dt) && options_.dt > 0.0)) {
    MPDM_CHECK_ARGUMENT(false, "options.dt",
                        "must be positive and finite, got " + std::to_string(options_.dt));
  }
  next_.reserve(world_.size());
}

void Simulator::Step() {
  const std::size_t n = world_.size();
  next_.resize(n);
  const double dt = options_.dt;
  // The world is not touched until SetStates, so every driver sees the same snapshot even though
  // each vehicle is moved right after its driver has acted: no separate pass over stored controls.
  for (std::size_t i = 0; i < n; ++i) {
    const World::Vehicle& v = world_.vehicle(i);
    const Control c = drivers_[i]->Act(world_, i, time_);
    if (!std::isfinite(c.accel)) Fail(world_, i, steps_, time_, *drivers_[i], "accel", c.accel);
    if (!std::isfinite(c.curvature)) {
      Fail(world_, i, steps_, time_, *drivers_[i], "curvature", c.curvature);
    }
    const VehicleState s = StepVehicle(v.state, c, v.limits, dt);
    // Finite controls on a finite state can still overflow (a vehicle far out with huge limits).
    double bad = 0.0;
    if (const char* field = NonFiniteField(s, &bad)) {
      Fail(world_, i, steps_, time_, *drivers_[i], field, bad, " in the new state");
    }
    next_[i] = s;
  }
  world_.SetStates(next_);
  ++steps_;
  // A product, not a running sum: no drift over long runs.
  time_ = static_cast<double>(steps_) * dt;
}

void Simulator::Run(int steps) {
  if (steps < 0) {
    MPDM_CHECK_ARGUMENT(false, "steps", "must not be negative, got " + std::to_string(steps));
  }
  for (int k = 0; k < steps; ++k) Step();
}

void Simulator::AddVehicle(World::Vehicle vehicle, std::unique_ptr<Driver> driver) {
  if (driver == nullptr) {
    MPDM_CHECK_ARGUMENT(false, "driver", "is null for vehicle " + std::to_string(vehicle.id));
  }
  // Reserve first so that nothing can fail between adding the vehicle and its driver.
  if (drivers_.size() == drivers_.capacity()) drivers_.reserve(2 * drivers_.size() + 1);
  world_.Add(std::move(vehicle));
  drivers_.push_back(std::move(driver));
}

void Simulator::RemoveVehicle(std::size_t i) {
  if (i >= drivers_.size()) {
    throw std::out_of_range("vehicle index " + std::to_string(i) + " out of range (" +
                            std::to_string(drivers_.size()) + " vehicles)");
  }
  world_.Remove(i);
  if (i + 1 != drivers_.size()) drivers_[i] = std::move(drivers_.back());
  drivers_.pop_back();
}

}  // namespace mpdm
