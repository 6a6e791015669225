#include "mpdm/traffic/human_driver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/collision.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/lane_policies.h"

namespace mpdm {
namespace {

constexpr double kLaneWidth = 3.66;

// Two straight main lanes: lane 1 (left) and lane 2, so a change out of lane 2 can only go left.
Road TwoLaneRoad() {
  SyntheticRoadSpec spec;
  spec.location = "test";
  spec.main_lanes = 2;
  spec.length = 2000.0;
  return Road::FromSpec(spec);
}

World::Vehicle Car(std::int64_t id, int lane, double s, double speed, double length = 4.5) {
  World::Vehicle v;
  v.id = id;
  v.shape.length = length;
  v.shape.width = 1.8;
  v.state.x = s;
  v.state.y = -(lane - 0.5) * kLaneWidth;
  v.state.speed = speed;
  return v;
}

// A driver with fixed, typical parameters (no population draw), deciding from t = 0.
HumanDriverParams TestParams() {
  HumanDriverParams p;
  p.policy.idm = {.v0 = 30.0, .T = 1.2, .s0 = 2.0, .a = 1.5, .b = 2.0, .delta = 4.0};
  p.policy.min_lead_gap = 5.0;
  p.policy.min_lag_gap = 5.0;
  p.policy.safe_braking = 4.0;
  p.policy.abort_braking = 8.0;
  p.policy.gap_coolness = 0.99;  // as DrawHumanDriverParams gives every driver
  p.lane_change_duration_s = 4.0;
  p.policy.path.min_duration = 4.0;
  p.policy.path.max_lateral_accel = 4.0 * kLaneWidth / 16.0;
  p.mobil = {.politeness = 0.0, .threshold = 0.1, .bias_right = 0.0, .safe_braking = 4.0};
  p.wander_amplitude_m = 0.0;  // the tests read lateral positions
  p.decision_offset_s = 0.0;
  p.cooldown_s = 5.0;
  p.max_preparation_s = 100.0;
  return p;
}

// A vehicle keeping its lane at `speed` (its desired speed).
std::unique_ptr<Driver> Keeper(double speed) {
  PolicyParams p;
  p.idm.v0 = speed;
  return std::make_unique<LaneKeepPolicy>(p, SpeedVariant::kKeep);
}

HumanDriver& Human(Simulator& sim, std::int64_t id) {
  return static_cast<HumanDriver&>(sim.driver(static_cast<std::size_t>(sim.world().IndexOf(id))));
}

const World::Vehicle& Vehicle(const Simulator& sim, std::int64_t id) {
  return sim.world().vehicle(static_cast<std::size_t>(sim.world().IndexOf(id)));
}

TEST(HumanDriverTest, OvertakesAMuchSlowerLeaderThroughTheFreeLeftLane) {
  const Road road = TwoLaneRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<HumanDriver>(TestParams(), HumanRoute{}));
  drivers.push_back(Keeper(12.0));
  Simulator sim(World(&road, {Car(1, 2, 80.0, 25.0), Car(2, 2, 160.0, 12.0)}), std::move(drivers));

  std::vector<LaneChangeEvent> events;
  double first_offset_left = 0.0;  // lateral drift before the centre crosses
  for (int k = 0; k < 200 && Vehicle(sim, 1).pose.lane_id == 2; ++k) {
    sim.Step();
    ASSERT_TRUE(FindCollisions(sim.world()).empty()) << "t=" << sim.time();
    first_offset_left = std::max(first_offset_left, Vehicle(sim, 1).pose.d_centre);
  }
  for (int k = 0; k < 100; ++k) sim.Step();
  Human(sim, 1).TakeEvents(&events);

  EXPECT_EQ(Vehicle(sim, 1).pose.lane_id, 1);
  EXPECT_GT(Vehicle(sim, 1).pose.s, Vehicle(sim, 2).pose.s) << "it should have passed";
  EXPECT_GT(first_offset_left, 1.0) << "the centre drifts left before it crosses";
  ASSERT_GE(events.size(), 2u);
  EXPECT_EQ(events[0].type, LaneChangeEvent::Type::kStarted);
  EXPECT_EQ(events[0].reason, LaneChangeReason::kDiscretionary);
  EXPECT_EQ(events[0].from_lane, 2);
  EXPECT_EQ(events[0].to_lane, 1);
  EXPECT_EQ(events[1].type, LaneChangeEvent::Type::kCompleted);
  EXPECT_EQ(events[1].to_lane, 1);
}

TEST(HumanDriverTest, JustPastTheUpstreamEndTheUnseenEntryTrafficCountsAsALag) {
  // A slow driver stuck behind a crawler with the left lane empty. 400 m into the road it moves
  // over; 66 m in, the traffic about to enter that lane at 30 m/s is not on the road yet but
  // would be on it before the change is done, and the driver waits.
  const auto started_within = [](double s, double seconds) {
    const Road road = TwoLaneRoad();
    std::vector<std::unique_ptr<Driver>> drivers;
    drivers.push_back(std::make_unique<HumanDriver>(TestParams(), HumanRoute{}));
    drivers.push_back(Keeper(2.0));
    Simulator sim(World(&road, {Car(1, 2, s, 5.0), Car(2, 2, s + 15.0, 2.0)}), std::move(drivers));
    std::vector<LaneChangeEvent> events;
    for (int k = 0; k < static_cast<int>(seconds * 10); ++k) sim.Step();
    Human(sim, 1).TakeEvents(&events);
    return !events.empty() && events[0].type == LaneChangeEvent::Type::kStarted;
  };
  EXPECT_TRUE(started_within(400.0, 3.0));
  EXPECT_FALSE(started_within(66.0, 3.0));
}

TEST(HumanDriverTest, BlockedDriverWaitsDriftingThenGoesWhenTheGapOpens) {
  const Road road = TwoLaneRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<HumanDriver>(TestParams(), HumanRoute{}));
  drivers.push_back(Keeper(12.0));
  drivers.push_back(Keeper(12.0));
  // A slow leader ahead, and in the left lane a vehicle whose front is 1.5 m behind the ego's
  // rear, at the same speed: the lag gap stays below the 5 m the driver accepts.
  Simulator sim(World(&road, {Car(1, 2, 100.0, 12.0), Car(2, 2, 130.0, 12.0),
                              Car(3, 1, 100.0 - 4.5 - 1.5, 12.0)}),
                std::move(drivers));

  bool prepared = false;
  double max_drift = 0.0;
  for (int k = 0; k < 80; ++k) {
    sim.Step();
    const World::Vehicle& ego = Vehicle(sim, 1);
    ASSERT_EQ(ego.pose.lane_id, 2) << "t=" << sim.time();
    ASSERT_TRUE(FindCollisions(sim.world()).empty()) << "t=" << sim.time();
    prepared |= Human(sim, 1).phase() == HumanPhase::kPreparing;
    max_drift = std::max(max_drift, ego.pose.d_centre);
  }
  std::vector<LaneChangeEvent> events;
  Human(sim, 1).TakeEvents(&events);
  EXPECT_TRUE(prepared) << "it wants the left lane";
  EXPECT_TRUE(events.empty()) << "but does not start into a 1.5 m gap";
  // Waiting, it edges towards the dividing line without leaving its lane.
  EXPECT_GT(max_drift, 0.3);
  EXPECT_LT(max_drift, 0.5 * (kLaneWidth - 1.8));

  // The blocker leaves: the change follows within a few seconds.
  sim.RemoveVehicle(static_cast<std::size_t>(sim.world().IndexOf(3)));
  for (int k = 0; k < 100 && Vehicle(sim, 1).pose.lane_id == 2; ++k) sim.Step();
  EXPECT_EQ(Vehicle(sim, 1).pose.lane_id, 1);
  Human(sim, 1).TakeEvents(&events);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.front().type, LaneChangeEvent::Type::kStarted);
}

TEST(HumanDriverTest, FollowsASlowerLeaderWithoutOverBraking) {
  // A cut-in-like situation: a leader 4 m/s slower appears 15 m ahead. The driver brakes about
  // as much as the closing speed needs, not the -8 m/s^2 plain IDM would command.
  const Road road = TwoLaneRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<HumanDriver>(TestParams(), HumanRoute{}));
  drivers.push_back(Keeper(20.0));
  Simulator sim(World(&road, {Car(1, 2, 100.0, 24.0), Car(2, 2, 119.5, 20.0)}), std::move(drivers));
  double hardest = 0.0;
  for (int k = 0; k < 50; ++k) {
    sim.Step();
    hardest = std::min(hardest, Vehicle(sim, 1).state.accel);
    ASSERT_TRUE(FindCollisions(sim.world()).empty());
  }
  EXPECT_LT(hardest, -0.3);
  EXPECT_GT(hardest, -4.0);
}

TEST(HumanDriverTest, SteadyLaneOffsetsAndTruckSpeedsFollowThePopulation) {
  DriverPopulation population;
  population.lane_offset_mean_m = -0.1;
  population.lane_offset_sd_m = 0.3;
  population.truck_speed_factor = 0.7;
  population.desired_speed_factor = Distribution::Constant(1.0);
  std::mt19937_64 rng(5), plain_rng(5);
  const DriverPopulation plain;
  double sum = 0, sum2 = 0;
  constexpr int kDraws = 2000;
  for (int i = 0; i < kDraws; ++i) {
    const HumanDriverParams h =
        DrawHumanDriverParams(population, 30.0, VehicleClass::kTruck, kLaneWidth, rng);
    sum += h.lane_offset_m;
    sum2 += h.lane_offset_m * h.lane_offset_m;
    ASSERT_LE(std::fabs(h.lane_offset_m + 0.1), 0.6 + 1e-12);  // truncated at 2 sd
    ASSERT_DOUBLE_EQ(h.policy.idm.v0, 30.0 * 0.7);
    // Without a lane offset nothing is drawn for it: the drivers of older populations stay.
    const HumanDriverParams p =
        DrawHumanDriverParams(plain, 30.0, VehicleClass::kAuto, kLaneWidth, plain_rng);
    ASSERT_EQ(p.lane_offset_m, 0.0);
  }
  const double mean = sum / kDraws;
  EXPECT_NEAR(mean, -0.1, 0.02);
  // A normal truncated at 2 sd keeps 1 - 4 phi(2) / (2 Phi(2) - 1) = 77.4 % of its variance.
  EXPECT_NEAR(std::sqrt(sum2 / kDraws - mean * mean), 0.3 * std::sqrt(0.774), 0.01);
}

TEST(HumanDriverTest, DrawnParametersFollowThePopulationAndTheDuration) {
  const DriverPopulation population;
  std::mt19937_64 rng(42);
  double car_v0 = 0, truck_v0 = 0;
  constexpr int kDraws = 400;
  for (int i = 0; i < kDraws; ++i) {
    const HumanDriverParams car =
        DrawHumanDriverParams(population, 28.0, VehicleClass::kAuto, kLaneWidth, rng);
    const HumanDriverParams truck =
        DrawHumanDriverParams(population, 28.0, VehicleClass::kTruck, kLaneWidth, rng);
    EXPECT_NO_THROW(Validate(car));
    EXPECT_NO_THROW(Validate(truck));
    car_v0 += car.policy.idm.v0 / kDraws;
    truck_v0 += truck.policy.idm.v0 / kDraws;
    // The lane-change duration sets the path: min_duration = T, a_lat = 4 h / T^2.
    const double t = car.lane_change_duration_s;
    EXPECT_DOUBLE_EQ(car.policy.path.min_duration, t);
    EXPECT_NEAR(car.policy.path.max_lateral_accel, std::max(0.6, 4 * kLaneWidth / (t * t)), 1e-12);
    EXPECT_GE(car.decision_offset_s, 0.0);
    EXPECT_LT(car.decision_offset_s, car.decision_interval_s);
    EXPECT_GE(car.policy.abort_braking, car.policy.safe_braking);
  }
  EXPECT_NEAR(car_v0, 28.0, 0.6);  // desired speed factor 1.0 +- 0.1
  EXPECT_LT(truck_v0, car_v0 - 1.0);

  // Same seed, same drivers.
  std::mt19937_64 a(7), b(7);
  const HumanDriverParams pa = DrawHumanDriverParams(population, 28, VehicleClass::kAuto, 3.66, a);
  const HumanDriverParams pb = DrawHumanDriverParams(population, 28, VehicleClass::kAuto, 3.66, b);
  EXPECT_EQ(pa.policy.idm.T, pb.policy.idm.T);
  EXPECT_EQ(pa.wander_phase, pb.wander_phase);
}

TEST(HumanDriverTest, SpeedCapLowersTheDesiredSpeedOverItsApproach) {
  BottleneckSpec b{.s_begin = 500,
                   .s_end = 600,
                   .speed = 10,
                   .wave_amplitude = 4,
                   .wave_period_s = 60,
                   .approach = 100};
  const SpeedCap cap{b, 0.3};
  for (double t = 0; t < 300; t += 0.7) {
    EXPECT_GE(cap.Speed(t), 10 - 4 - 1e-9);
    EXPECT_LE(cap.Speed(t), 10 + 4 + 1e-9);
  }
  HumanDriverParams p = TestParams();
  p.desired_speed_factor = 1.1;
  const HumanDriver d(p, HumanRoute{}, cap);
  EXPECT_DOUBLE_EQ(d.DesiredSpeed(300.0, 5.0), 30.0);                    // before the approach
  EXPECT_NEAR(d.DesiredSpeed(550.0, 5.0), 1.1 * cap.Speed(5.0), 1e-12);  // inside
  const double mid = d.DesiredSpeed(450.0, 5.0);                         // half-way in
  EXPECT_GT(mid, 1.1 * cap.Speed(5.0));
  EXPECT_LT(mid, 30.0);
  EXPECT_DOUBLE_EQ(d.DesiredSpeed(620.0, 5.0), 30.0);  // past it
  EXPECT_DOUBLE_EQ(HumanDriver(p, HumanRoute{}).DesiredSpeed(550.0, 5.0), 30.0);
}

TEST(HumanDriverTest, ValidateRejectsBadParameters) {
  HumanDriverParams p = TestParams();
  p.wander_period_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Validate(p), std::invalid_argument);
  p = TestParams();
  p.decision_offset_s = p.decision_interval_s;
  EXPECT_THROW(Validate(p), std::invalid_argument);
  p = TestParams();
  p.policy.idm.T = -1;
  EXPECT_THROW(HumanDriver(p, HumanRoute{}), std::invalid_argument);
}

TEST(HumanDriverTest, CloneKeepsTheStateOfAChangeInProgress) {
  const Road road = TwoLaneRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<HumanDriver>(TestParams(), HumanRoute{}));
  drivers.push_back(Keeper(12.0));
  Simulator sim(World(&road, {Car(1, 2, 80.0, 25.0), Car(2, 2, 160.0, 12.0)}), std::move(drivers));
  while (Human(sim, 1).phase() != HumanPhase::kExecuting && sim.time() < 10) sim.Step();
  ASSERT_EQ(Human(sim, 1).phase(), HumanPhase::kExecuting);
  const std::unique_ptr<Driver> copy = Human(sim, 1).Clone();
  const World& world = sim.world();
  const auto self = static_cast<std::size_t>(world.IndexOf(1));
  const Control a = copy->Act(world, self, sim.time());
  const Control b = Human(sim, 1).Act(world, self, sim.time());
  EXPECT_EQ(a.accel, b.accel);
  EXPECT_EQ(a.curvature, b.curvature);
  EXPECT_EQ(copy->name(), "human");
}

}  // namespace
}  // namespace mpdm
