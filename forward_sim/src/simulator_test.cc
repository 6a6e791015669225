#include "mpdm/forward_sim/simulator.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

// Counts heap allocations, to check that a steady-state Step makes none. Replacing the global
// operator new is the only way to see allocations inside the library.
namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// noinline: inlined into the library's new/delete pairs, the malloc/free inside would look
// mismatched to -Wmismatched-new-delete.
[[gnu::noinline]] void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace mpdm {
namespace {

constexpr double kLaneWidth = 3.66;

double Centre(int lane) { return -(lane - 0.5) * kLaneWidth; }

class ConstantDriver : public Driver {
 public:
  explicit ConstantDriver(Control c, std::string name = "constant")
      : control_(c), name_(std::move(name)) {}
  Control Act(const World&, std::size_t, double) override { return control_; }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<ConstantDriver>(*this); }
  std::string name() const override { return name_; }

 private:
  Control control_;
  std::string name_;
};

// Speed keeping with a crude gap rule and a pull to the lane centre: enough interaction for the
// determinism and allocation tests, no allocation per Act.
class FollowDriver : public Driver {
 public:
  Control Act(const World& world, std::size_t self, double) override {
    const World::Vehicle& v = world.vehicle(self);
    const Neighbor lead = world.Leader(self, v.pose.lane_id);
    double accel = 0.5 * (25.0 - v.pose.v_long);
    if (lead.exists() && lead.gap < 2.0 * v.pose.v_long) {
      accel =
          std::min(accel, (lead.speed - v.pose.v_long) - 0.5 * (2.0 * v.pose.v_long - lead.gap));
    }
    return {accel, -0.02 * v.pose.d_centre - 0.2 * v.pose.heading_rel};
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<FollowDriver>(*this); }
  std::string name() const override { return "follow"; }
};

// Returns a non-finite control from its `fail_at`-th call on.
class FailingDriver : public Driver {
 public:
  FailingDriver(int fail_at, Control bad) : fail_at_(fail_at), bad_(bad) {}
  Control Act(const World&, std::size_t, double) override {
    return calls_++ >= fail_at_ ? bad_ : Control{0.0, 0.0};
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<FailingDriver>(*this); }
  std::string name() const override { return "failing"; }

 private:
  int fail_at_;
  Control bad_;
  int calls_ = 0;
};

// Checks that the simulator pairs it with the same vehicle after every swap.
class IdCheckingDriver : public Driver {
 public:
  explicit IdCheckingDriver(std::int64_t id) : id_(id) {}
  Control Act(const World& world, std::size_t self, double) override {
    EXPECT_EQ(world.vehicle(self).id, id_);
    ++calls;
    return {0.0, 0.0};
  }
  std::unique_ptr<Driver> Clone() const override {
    return std::make_unique<IdCheckingDriver>(*this);
  }
  std::string name() const override { return "id-" + std::to_string(id_); }
  int calls = 0;

 private:
  std::int64_t id_;
};

Road MakeRoad() {
  SyntheticRoadSpec spec;
  spec.main_lanes = 4;
  spec.lane_width = kLaneWidth;
  spec.length = 1000.0;
  return Road::FromSpec(spec);
}

World::Vehicle At(std::int64_t id, double x, double y, double speed, double heading = 0.0) {
  World::Vehicle v;
  v.id = id;
  v.state.x = x;
  v.state.y = y;
  v.state.heading = heading;
  v.state.speed = speed;
  return v;
}

std::vector<std::unique_ptr<Driver>> Drivers(std::unique_ptr<Driver> a) {
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::move(a));
  return drivers;
}

TEST(SimulatorTest, ConstantAccelerationGivesTheAnalyticTrajectory) {
  const Road road = MakeRoad();
  World world(&road, {At(1, 5.0, Centre(2), 10.0)});
  Simulator sim(std::move(world), Drivers(std::make_unique<ConstantDriver>(Control{1.0, 0.0})));
  for (int k = 1; k <= 30; ++k) {
    sim.Step();
    const double t = 0.1 * k;
    const VehicleState& s = sim.world().vehicle(0).state;
    // Exact for constant acceleration; rounding only (~1e-14 over 30 steps).
    ASSERT_NEAR(s.x, 5.0 + 10.0 * t + 0.5 * t * t, 1e-12) << "step " << k;
    ASSERT_NEAR(s.speed, 10.0 + t, 1e-12);
    ASSERT_EQ(s.y, Centre(2));
    ASSERT_EQ(sim.time(), t);
    ASSERT_EQ(sim.step_count(), k);
  }
  EXPECT_NEAR(sim.world().vehicle(0).pose.s, 5.0 + 34.5, 1e-12);
  EXPECT_NEAR(sim.world().vehicle(0).pose.v_long, 13.0, 1e-12);
}

TEST(SimulatorTest, ConstantCurvatureGivesTheAnalyticCircle) {
  const Road road = MakeRoad();
  const double k = 0.01;  // 100 m radius; 10^2 * 0.01 = 1 m/s^2 lateral, within the limits
  World::Vehicle v = At(1, 100.0, Centre(3), 10.0);
  v.state.curvature = k;
  Simulator sim(World(&road, {v}), Drivers(std::make_unique<ConstantDriver>(Control{0.0, k})),
                SimulationOptions{0.2});
  sim.Run(50);  // 100 m of arc: 1 rad
  const VehicleState& s = sim.world().vehicle(0).state;
  EXPECT_NEAR(s.x, 100.0 + std::sin(1.0) / k, 1e-10);
  EXPECT_NEAR(s.y, Centre(3) + (1.0 - std::cos(1.0)) / k, 1e-10);
  EXPECT_NEAR(s.heading, 1.0, 1e-12);
  EXPECT_NEAR(sim.time(), 10.0, 1e-12);
}

World RandomTraffic(const Road& road, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(0.0, 400.0), dy(-0.8, 0.8), speed(15.0, 30.0);
  std::uniform_int_distribution<int> lane(1, 4);
  std::vector<World::Vehicle> vehicles;
  for (int i = 0; i < n; ++i) {
    vehicles.push_back(At(100 + i, x(rng), Centre(lane(rng)) + dy(rng), speed(rng)));
  }
  return World(&road, std::move(vehicles));
}

std::vector<std::unique_ptr<Driver>> FollowDrivers(std::size_t n) {
  std::vector<std::unique_ptr<Driver>> drivers;
  for (std::size_t i = 0; i < n; ++i) drivers.push_back(std::make_unique<FollowDriver>());
  return drivers;
}

TEST(SimulatorTest, DeterministicBitForBit) {
  const Road road = MakeRoad();
  Simulator a(RandomTraffic(road, 30, 3), FollowDrivers(30));
  Simulator b(RandomTraffic(road, 30, 3), FollowDrivers(30));
  a.Run(200);
  b.Run(200);
  ASSERT_EQ(a.world().size(), b.world().size());
  for (std::size_t i = 0; i < a.world().size(); ++i) {
    const VehicleState& sa = a.world().vehicle(i).state;
    const VehicleState& sb = b.world().vehicle(i).state;
    EXPECT_EQ(std::memcmp(&sa, &sb, sizeof(VehicleState)), 0) << "vehicle " << i;
    EXPECT_EQ(a.world().vehicle(i).pose.s, b.world().vehicle(i).pose.s);
  }
  // Something happened: the fast ones caught up with the slow ones.
  EXPECT_GT(a.world().vehicle(0).state.x, 100.0);
}

TEST(SimulatorTest, AllDriversSeeTheSameSnapshot) {
  // Each driver records where the other vehicle is: had vehicle 0 moved before vehicle 1 acted, 1
  // would see 0's new position.
  class Recorder : public Driver {
   public:
    explicit Recorder(std::vector<double>* seen) : seen_(seen) {}
    Control Act(const World& world, std::size_t self, double) override {
      seen_->push_back(world.vehicle(1 - self).state.x);
      return {0.0, 0.0};
    }
    std::unique_ptr<Driver> Clone() const override { return std::make_unique<Recorder>(*this); }
    std::string name() const override { return "recorder"; }

   private:
    std::vector<double>* seen_;
  };
  const Road road = MakeRoad();
  std::vector<double> seen;
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<Recorder>(&seen));
  drivers.push_back(std::make_unique<Recorder>(&seen));
  Simulator sim(World(&road, {At(1, 0.0, Centre(1), 10.0), At(2, 50.0, Centre(1), 10.0)}),
                std::move(drivers));
  sim.Step();
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], 50.0);  // vehicle 0 sees 1 at its start
  EXPECT_EQ(seen[1], 0.0);   // vehicle 1 sees 0 at its start, not at 1.0
  EXPECT_EQ(sim.world().vehicle(0).state.x, 1.0);
}

std::string ErrorOf(Simulator& sim, int steps) {
  try {
    sim.Run(steps);
  } catch (const SimulationError& e) {
    return e.what();
  }
  return "";
}

TEST(SimulatorTest, NonFiniteControlNamesVehicleStepAndDriver) {
  const Road road = MakeRoad();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [bad, field] :
       {std::pair{Control{nan, 0.0}, "accel"}, std::pair{Control{0.0, inf}, "curvature"},
        std::pair{Control{-inf, nan}, "accel"}}) {
    std::vector<std::unique_ptr<Driver>> drivers;
    drivers.push_back(std::make_unique<ConstantDriver>(Control{0.0, 0.0}));
    drivers.push_back(std::make_unique<FailingDriver>(3, bad));
    drivers.push_back(std::make_unique<ConstantDriver>(Control{0.0, 0.0}));
    Simulator sim(World(&road, {At(5, 0.0, Centre(1), 10.0), At(42, 20.0, Centre(1), 10.0),
                                At(7, 40.0, Centre(1), 10.0)}),
                  std::move(drivers));
    const std::string what = ErrorOf(sim, 10);
    SCOPED_TRACE(what);
    EXPECT_NE(what.find("vehicle 42 "), std::string::npos);
    EXPECT_NE(what.find("step 3 "), std::string::npos);
    EXPECT_NE(what.find("t=0.3 s"), std::string::npos);
    EXPECT_NE(what.find("driver failing"), std::string::npos);
    EXPECT_NE(what.find(std::string("non-finite ") + field), std::string::npos);
    // The failed step left the world as it was after step 3.
    EXPECT_EQ(sim.step_count(), 3);
    EXPECT_NEAR(sim.world().vehicle(0).state.x, 3.0, 1e-12);
  }
}

TEST(SimulatorTest, NonFiniteStateNamesVehicle) {
  const Road road = MakeRoad();
  // Valid but absurd: the mean speed (v0 + v1) / 2 overflows to infinity.
  World::Vehicle v = At(9, 0.0, Centre(1), 1e308);
  v.limits.max_speed = 1e308;
  Simulator sim(World(&road, {v}), Drivers(std::make_unique<ConstantDriver>(Control{0.0, 0.0})));
  const std::string what = ErrorOf(sim, 1);
  EXPECT_NE(what.find("vehicle 9 at step 0 (t=0 s, driver constant): non-finite x"),
            std::string::npos)
      << what;
  EXPECT_NE(what.find("in the new state"), std::string::npos) << what;
}

TEST(SimulatorTest, RejectsBadSetup) {
  const Road road = MakeRoad();
  const auto world = [&road] { return World(&road, {At(1, 0.0, Centre(1), 10.0)}); };
  EXPECT_THROW(Simulator(world(), {}), std::invalid_argument);
  std::vector<std::unique_ptr<Driver>> null_driver;
  null_driver.push_back(nullptr);
  EXPECT_THROW(Simulator(world(), std::move(null_driver)), std::invalid_argument);
  for (double dt : {0.0, -0.1, std::numeric_limits<double>::quiet_NaN()}) {
    EXPECT_THROW(Simulator(world(), Drivers(std::make_unique<FollowDriver>()), {dt}),
                 std::invalid_argument);
  }
  Simulator sim(world(), Drivers(std::make_unique<FollowDriver>()));
  EXPECT_THROW(sim.Run(-1), std::invalid_argument);
  EXPECT_THROW(sim.AddVehicle(At(2, 0.0, Centre(2), 10.0), nullptr), std::invalid_argument);
  EXPECT_THROW(sim.AddVehicle(At(1, 0.0, Centre(2), 10.0), std::make_unique<FollowDriver>()),
               std::invalid_argument);  // duplicate id
  EXPECT_EQ(sim.world().size(), 1u);
  EXPECT_THROW(sim.RemoveVehicle(1), std::out_of_range);
}

TEST(SimulatorTest, AddAndRemoveKeepDriversWithTheirVehicles) {
  const Road road = MakeRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  for (std::int64_t id : {1, 2, 3}) drivers.push_back(std::make_unique<IdCheckingDriver>(id));
  Simulator sim(World(&road, {At(1, 0.0, Centre(1), 10.0), At(2, 30.0, Centre(1), 10.0),
                              At(3, 60.0, Centre(2), 10.0)}),
                std::move(drivers));
  sim.Run(3);
  sim.RemoveVehicle(0);  // 3 moves into index 0
  ASSERT_EQ(sim.world().size(), 2u);
  EXPECT_EQ(sim.world().vehicle(0).id, 3);
  EXPECT_EQ(sim.driver(0).name(), "id-3");
  EXPECT_EQ(sim.world().IndexOf(3), 0);
  EXPECT_EQ(sim.world().IndexOf(1), -1);
  sim.AddVehicle(At(4, 90.0, Centre(2), 10.0), std::make_unique<IdCheckingDriver>(4));
  EXPECT_EQ(sim.world().IndexOf(4), 2);
  EXPECT_EQ(sim.driver(2).name(), "id-4");
  // Vehicle 3 has moved 3 m to 63 m: 4 is 90 - 63 - 4.5 = 22.5 m ahead of it in lane 2.
  EXPECT_EQ(sim.world().Leader(0, 2).index, 2);
  EXPECT_NEAR(sim.world().Leader(0, 2).gap, 22.5, 1e-12);
  sim.Run(3);
  EXPECT_EQ(dynamic_cast<const IdCheckingDriver&>(sim.driver(2)).calls, 3);
  EXPECT_EQ(dynamic_cast<const IdCheckingDriver&>(sim.driver(0)).calls, 6);
  sim.RemoveVehicle(2);
  sim.RemoveVehicle(0);
  sim.RemoveVehicle(0);
  EXPECT_EQ(sim.world().size(), 0u);
  sim.Step();  // an empty world steps too
  EXPECT_EQ(sim.step_count(), 7);
}

TEST(SimulatorTest, SteadyStateStepDoesNotAllocate) {
  const Road road = MakeRoad();
  Simulator sim(RandomTraffic(road, 40, 11), FollowDrivers(40));
  sim.Run(5);
  const long before = g_allocations.load();
  sim.Run(50);
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0);
}

}  // namespace
}  // namespace mpdm
