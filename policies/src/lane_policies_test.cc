#include "mpdm/policies/lane_policies.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Road StraightRoad(int lanes = 5, double length = 3000.0,
                  std::vector<SyntheticRoadSpec::ExtraLane> extra = {}) {
  SyntheticRoadSpec spec;
  spec.main_lanes = lanes;
  spec.length = length;
  spec.extra_lanes = std::move(extra);
  return Road::FromSpec(spec);
}

// A car on `lane`'s centre (plus `offset` to the left) at s, aligned with the straight road.
World::Vehicle Car(std::int64_t id, const Road& road, int lane, double s, double speed,
                   double offset = 0.0) {
  World::Vehicle v;
  v.id = id;
  v.state.x = s;
  v.state.y = road.lane(lane).centre_offset(s) + offset;
  v.state.speed = speed;
  return v;
}

PolicyParams WithDesiredSpeed(double v0) {
  PolicyParams p;
  p.idm.v0 = v0;
  return p;
}

LaneChangePolicy& AsLaneChange(Simulator& sim, std::size_t i) {
  return dynamic_cast<LaneChangePolicy&>(sim.driver(i));
}

// Scripted: straight ahead, holding speed until `t_start`, then accelerating at `accel`.
class ScriptedDriver : public Driver {
 public:
  ScriptedDriver(double t_start, double accel) : t_start_(t_start), accel_(accel) {}
  Control Act(const World&, std::size_t, double t) override {
    return {t >= t_start_ ? accel_ : 0.0, 0.0};
  }
  std::unique_ptr<Driver> Clone() const override { return std::make_unique<ScriptedDriver>(*this); }
  std::string name() const override { return "scripted"; }

 private:
  double t_start_, accel_;
};

TEST(LanePoliciesTest, NamesAndStrings) {
  EXPECT_STREQ(ToString(LateralIntent::kKeep), "keep");
  EXPECT_STREQ(ToString(LateralIntent::kLeft), "left");
  EXPECT_STREQ(ToString(LateralIntent::kRight), "right");
  EXPECT_STREQ(ToString(SpeedVariant::kKeep), "keep");
  EXPECT_STREQ(ToString(SpeedVariant::kAccelerate), "accelerate");
  EXPECT_STREQ(ToString(SpeedVariant::kDecelerate), "decelerate");
  const PolicyParams p;
  EXPECT_EQ(MakePolicy(LateralIntent::kKeep, SpeedVariant::kKeep, p)->name(), "LK-keep");
  EXPECT_EQ(MakePolicy(LateralIntent::kLeft, SpeedVariant::kAccelerate, p)->name(),
            "LCL-accelerate");
  EXPECT_EQ(MakePolicy(LateralIntent::kRight, SpeedVariant::kDecelerate, p)->name(),
            "LCR-decelerate");
  EXPECT_NE(dynamic_cast<LaneChangePolicy*>(
                MakePolicy(LateralIntent::kRight, SpeedVariant::kKeep, p).get()),
            nullptr);
  EXPECT_EQ(MakePolicy(LateralIntent::kLeft, SpeedVariant::kKeep, p)->Clone()->name(), "LCL-keep");
}

void ExpectNames(const std::string& field, const std::function<void()>& f) {
  try {
    f();
    ADD_FAILURE() << field << " was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind(field + ":", 0), 0u) << e.what();
  }
}

TEST(LanePoliciesTest, ValidateNamesTheField) {
  EXPECT_NO_THROW(Validate(PolicyParams{}));
  const auto check = [](const std::string& field, auto mutate) {
    PolicyParams p;
    mutate(p);
    ExpectNames(field, [&p] { Validate(p); });
    ExpectNames(field, [&p] { LaneKeepPolicy(p, SpeedVariant::kKeep); });
  };
  check("idm.v0", [](PolicyParams& p) { p.idm.v0 = -1.0; });
  check("idm.delta", [](PolicyParams& p) { p.idm.delta = std::nan(""); });
  check("pure_pursuit.min_lookahead", [](PolicyParams& p) { p.pure_pursuit.min_lookahead = 0; });
  check("path.sample_step", [](PolicyParams& p) { p.path.sample_step = -1.0; });
  check("speed_delta", [](PolicyParams& p) { p.speed_delta = -0.5; });
  check("gap_coolness", [](PolicyParams& p) { p.gap_coolness = 1.5; });
  check("safe_braking", [](PolicyParams& p) { p.safe_braking = 0.0; });
  check("abort_braking", [](PolicyParams& p) { p.abort_braking = 2.0; });  // below safe_braking
  ExpectNames("direction",
              [] { LaneChangePolicy(PolicyParams{}, LateralIntent::kKeep, SpeedVariant::kKeep); });
}

TEST(LanePoliciesTest, IdmAccelerationInLaneUsesTheLeaderInThatLane) {
  const Road road = StraightRoad();
  // Car 0 in lane 3; a slower car 30 m ahead (bumper to bumper 25.5 m) in lane 3, none in lane 2.
  const World world(&road, {Car(1, road, 3, 100.0, 25.0), Car(2, road, 3, 130.0, 20.0),
                            Car(3, road, 2, 80.0, 30.0)});
  const IdmParams p;
  EXPECT_NEAR(IdmAccelerationInLane(world, 0, 3, p), IdmAcceleration(p, 25.0, 25.5, 20.0), 1e-9);
  EXPECT_NEAR(IdmAccelerationInLane(world, 0, 2, p), IdmAcceleration(p, 25.0, kInf, 0.0), 1e-12);
  EXPECT_NEAR(IdmAccelerationInLane(world, 1, 3, p), IdmAcceleration(p, 20.0, kInf, 0.0), 1e-12);
}

TEST(LaneKeepPolicyTest, SpeedVariantsShiftTheDesiredSpeed) {
  const Road road = StraightRoad();
  const World world(&road, {Car(1, road, 3, 100.0, 30.0)});
  const PolicyParams p;  // v0 30, delta 4
  const auto accel = [&](SpeedVariant variant) {
    return LaneKeepPolicy(p, variant).Act(world, 0, 0.0).accel;
  };
  EXPECT_NEAR(accel(SpeedVariant::kKeep), 0.0, 1e-12);
  EXPECT_NEAR(accel(SpeedVariant::kAccelerate), p.idm.a * (1.0 - std::pow(30.0 / 33.0, 4)), 1e-12);
  EXPECT_NEAR(accel(SpeedVariant::kDecelerate), p.idm.a * (1.0 - std::pow(30.0 / 27.0, 4)), 1e-12);
  // Centred and aligned on a straight lane: no steering.
  EXPECT_NEAR(LaneKeepPolicy(p, SpeedVariant::kKeep).Act(world, 0, 0.0).curvature, 0.0, 1e-12);
  // The decelerate variant never asks for a negative desired speed.
  PolicyParams slow = p;
  slow.idm.v0 = 2.0;
  const World stopped(&road, {Car(1, road, 3, 100.0, 0.0)});
  EXPECT_GT(LaneKeepPolicy(slow, SpeedVariant::kDecelerate).Act(stopped, 0, 0.0).accel, 0.0);
}

TEST(LaneKeepPolicyTest, BrakesForALeaderInTheLaneItsFootprintReachesInto) {
  const Road road = StraightRoad();
  // Car 0's centre is in lane 3 but 1.3 m left of the centre: its footprint reaches lane 2, where
  // a slow car is 15 m ahead. Lane 3 itself is free.
  const World world(&road, {Car(1, road, 3, 100.0, 25.0, 1.3), Car(2, road, 2, 120.0, 10.0)});
  ASSERT_EQ(world.vehicle(0).pose.lane_id, 3);
  ASSERT_EQ(world.vehicle(0).pose.other_lane_id, 2);
  const PolicyParams p;
  const Control c = LaneKeepPolicy(p, SpeedVariant::kKeep).Act(world, 0, 0.0);
  EXPECT_NEAR(c.accel, IdmAccelerationInLane(world, 0, 2, p.idm), 1e-12);
  EXPECT_LT(c.accel, -p.idm.b);
  EXPECT_LT(c.curvature, 0.0);  // back to the right, towards the lane 3 centre
}

TEST(LaneKeepPolicyTest, ConvergesToTheLaneCentre) {
  const Road road = StraightRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneKeepPolicy>(PolicyParams{}, SpeedVariant::kKeep));
  Simulator sim(World(&road, {Car(1, road, 3, 100.0, 28.0, -1.2)}), std::move(drivers));
  for (int step = 0; step < 200; ++step) {
    sim.Step();
    ASSERT_EQ(sim.world().vehicle(0).pose.lane_id, 3) << "step " << step;
  }
  EXPECT_LT(std::abs(sim.world().vehicle(0).pose.d_centre), 0.05);
  EXPECT_LT(std::abs(sim.world().vehicle(0).pose.heading_rel), 0.005);
}

struct ChangeCase {
  LateralIntent direction;
  SpeedVariant variant;
  double speed;
  int origin, target;
  double road_curvature = 0.0;
};

class LaneChangeTest : public ::testing::TestWithParam<ChangeCase> {};

TEST_P(LaneChangeTest, EndsCentredInTheTargetLaneWithinTheLateralAccelerationBound) {
  const ChangeCase c = GetParam();
  SyntheticRoadSpec spec;
  spec.length = 1500.0;
  spec.curvature = c.road_curvature;
  const Road road = Road::FromSpec(spec);
  PolicyParams params;
  params.idm.v0 = c.speed;
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneChangePolicy>(params, c.direction, c.variant));
  // On the curved road too the start at s = 100 m is close enough to x = 100 m, y = d_centre.
  World::Vehicle car = Car(1, road, c.origin, 100.0, c.speed);
  const Eigen::Vector2d start = road.reference().ToCartesian({100.0, car.state.y});
  car.state.x = start.x();
  car.state.y = start.y();
  car.state.heading = road.reference().HeadingAt(100.0);
  car.state.curvature = c.road_curvature;
  Simulator sim(World(&road, {car}), std::move(drivers));
  LaneChangePolicy& policy = AsLaneChange(sim, 0);
  double worst_lateral = 0.0;
  int done_step = -1;
  for (int step = 0; step < 250 && done_step < 0; ++step) {
    sim.Step();
    const VehicleState& s = sim.world().vehicle(0).state;
    // The lateral acceleration of the manoeuvre: the lane's own bend (an arc of radius 1/k - d)
    // is the road's, not the lane change's.
    const double d = sim.world().vehicle(0).pose.d;
    const double k_lane = c.road_curvature / (1.0 - c.road_curvature * d);
    worst_lateral = std::max(worst_lateral, s.speed * s.speed * std::abs(s.curvature - k_lane));
    if (policy.phase() == LaneChangePhase::kDone) done_step = step;
  }
  ASSERT_GE(done_step, 0) << "the lane change did not finish in 25 s";
  EXPECT_EQ(policy.origin_lane(), c.origin);
  EXPECT_EQ(policy.target_lane(), c.target);
  // The tolerance covers the speed gained within one step (the speed variants accelerate).
  EXPECT_LE(worst_lateral, params.path.max_lateral_accel + 0.02);
  EXPECT_GT(worst_lateral, 0.5 * params.path.max_lateral_accel);  // the bound is used, not idle
  sim.Run(50);
  const RoadPose& pose = sim.world().vehicle(0).pose;
  EXPECT_EQ(pose.lane_id, c.target);
  EXPECT_LT(std::abs(pose.d_centre), 0.2);
  EXPECT_EQ(policy.phase(), LaneChangePhase::kDone);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, LaneChangeTest,
    ::testing::Values(ChangeCase{LateralIntent::kLeft, SpeedVariant::kKeep, 30.0, 3, 2},
                      ChangeCase{LateralIntent::kRight, SpeedVariant::kKeep, 30.0, 3, 4},
                      ChangeCase{LateralIntent::kRight, SpeedVariant::kKeep, 12.0, 1, 2},
                      ChangeCase{LateralIntent::kLeft, SpeedVariant::kKeep, 5.0, 2, 1},
                      ChangeCase{LateralIntent::kLeft, SpeedVariant::kKeep, 25.0, 3, 2, 1e-3},
                      ChangeCase{LateralIntent::kRight, SpeedVariant::kKeep, 25.0, 3, 4, -1e-3},
                      ChangeCase{LateralIntent::kLeft, SpeedVariant::kKeep, 20.0, 5, 4},
                      ChangeCase{LateralIntent::kLeft, SpeedVariant::kAccelerate, 25.0, 2, 1},
                      ChangeCase{LateralIntent::kRight, SpeedVariant::kDecelerate, 25.0, 4, 5}));

TEST(LaneChangePolicyTest, WaitsForACarAlongsideToPass) {
  const Road road = StraightRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneChangePolicy>(WithDesiredSpeed(20.0), LateralIntent::kLeft,
                                                       SpeedVariant::kKeep));
  drivers.push_back(std::make_unique<LaneKeepPolicy>(WithDesiredSpeed(24.0), SpeedVariant::kKeep));
  // The blocker, alongside in lane 2, is 4 m/s faster.
  Simulator sim(World(&road, {Car(1, road, 3, 500.0, 20.0), Car(2, road, 2, 501.0, 24.0)}),
                std::move(drivers));
  LaneChangePolicy& policy = AsLaneChange(sim, 0);
  int start_step = -1;
  for (int step = 0; step < 300; ++step) {
    sim.Step();
    const World& w = sim.world();
    const double ahead = w.vehicle(1).pose.s - w.vehicle(0).pose.s;
    if (policy.phase() == LaneChangePhase::kWaiting) {
      EXPECT_EQ(w.vehicle(0).pose.lane_id, 3) << "step " << step;
      EXPECT_LT(std::abs(w.vehicle(0).pose.d_centre), 0.01) << "step " << step;
      continue;
    }
    if (start_step < 0) {
      start_step = step;
      // Started only once the blocker's rear is ahead of its front.
      EXPECT_GT(ahead, w.vehicle(0).shape.length) << "step " << step;
    }
    if (policy.phase() == LaneChangePhase::kDone) break;
  }
  ASSERT_GT(start_step, 5) << "the change never waited (or never started)";
  EXPECT_EQ(policy.phase(), LaneChangePhase::kDone);
  EXPECT_EQ(sim.world().vehicle(0).pose.lane_id, 2);
}

TEST(LaneChangePolicyTest, WaitsUntilTheGapIsAsLongAsTheDriverWants) {
  // A car in the target lane 2 m/s faster, its rear 1.5 m ahead of our front: IDM braking alone
  // would accept the gap; a driver wanting a 10 m lead gap starts only once it has opened, which
  // takes (10 - 1.5) / 2 = 4.25 s.
  const Road road = StraightRoad();
  PolicyParams params = WithDesiredSpeed(20.0);
  params.min_lead_gap = 10.0;
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(
      std::make_unique<LaneChangePolicy>(params, LateralIntent::kLeft, SpeedVariant::kKeep));
  drivers.push_back(std::make_unique<LaneKeepPolicy>(WithDesiredSpeed(22.0), SpeedVariant::kKeep));
  const double front_to_rear = 1.5 + 4.5;  // centre distance for a 1.5 m bumper gap
  Simulator sim(
      World(&road, {Car(1, road, 3, 500.0, 20.0), Car(2, road, 2, 500.0 + front_to_rear, 22.0)}),
      std::move(drivers));
  LaneChangePolicy& policy = AsLaneChange(sim, 0);
  int start_step = -1;
  for (int step = 0; step < 100 && start_step < 0; ++step) {
    sim.Step();
    if (policy.phase() != LaneChangePhase::kWaiting) start_step = step;
  }
  ASSERT_GT(start_step, 0) << "never started";
  const World& w = sim.world();
  const double gap = w.vehicle(1).pose.s - w.vehicle(0).pose.s - 4.5;
  EXPECT_GE(gap, 10.0);
  EXPECT_LT(gap, 10.5);
  EXPECT_NEAR(start_step * 0.1, 4.25, 0.3);
}

TEST(LaneChangePolicyTest, JudgesTheFollowersBrakingWithTheModelItIsGiven) {
  // A car 18 m behind in the target lane at the same speed (20 m/s, its desired speed, so only
  // the interaction term acts): plain IDM has it brake -a (s* / s)^2 = -(2 + 20 * 1.5)^2 / 18^2
  // = -3.16 m/s^2, the ACC blend with coolness 0.99 only about -1.47 (b tanh, the CAH being 0
  // with nobody accelerating). With safe_braking 2 the first refuses the gap and the second
  // takes it.
  const Road road = StraightRoad();
  const double gap = 18.0;
  PolicyParams idm_judge = WithDesiredSpeed(20.0);
  idm_judge.safe_braking = 2.0;
  const IdmParams& nominal = idm_judge.idm;
  ASSERT_LT(IdmAcceleration(nominal, 20.0, gap, 20.0), -idm_judge.safe_braking);
  ASSERT_GT(AccAcceleration(nominal, 20.0, gap, 20.0, 0.0, 0.99), -idm_judge.safe_braking);
  PolicyParams acc_judge = idm_judge;
  acc_judge.gap_coolness = 0.99;
  for (const auto& [params, expected] : {std::pair{idm_judge, LaneChangePhase::kWaiting},
                                         std::pair{acc_judge, LaneChangePhase::kChanging}}) {
    std::vector<std::unique_ptr<Driver>> drivers;
    drivers.push_back(
        std::make_unique<LaneChangePolicy>(params, LateralIntent::kLeft, SpeedVariant::kKeep));
    drivers.push_back(std::make_unique<ScriptedDriver>(100.0, 0.0));
    Simulator sim(
        World(&road, {Car(1, road, 3, 500.0, 20.0), Car(2, road, 2, 500.0 - 4.5 - gap, 20.0)}),
        std::move(drivers));
    sim.Step();
    EXPECT_EQ(AsLaneChange(sim, 0).phase(), expected) << "gap_coolness " << params.gap_coolness;
  }
}

TEST(LaneChangePolicyTest, AbortsBackToTheOriginLaneWhenTheTargetGapCloses) {
  const Road road = StraightRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneChangePolicy>(WithDesiredSpeed(20.0), LateralIntent::kLeft,
                                                       SpeedVariant::kKeep));
  // 25 m behind in the target lane at the same speed: an acceptable gap, until it floors it.
  drivers.push_back(std::make_unique<ScriptedDriver>(0.5, 3.0));
  Simulator sim(World(&road, {Car(1, road, 3, 500.0, 20.0), Car(2, road, 2, 470.5, 20.0)}),
                std::move(drivers));
  LaneChangePolicy& policy = AsLaneChange(sim, 0);
  sim.Step();
  ASSERT_EQ(policy.phase(), LaneChangePhase::kChanging);
  int abort_step = -1;
  int back_step = -1;
  for (int step = 1; step < 300 && back_step < 0; ++step) {
    sim.Step();
    const RoadPose& pose = sim.world().vehicle(0).pose;
    ASSERT_EQ(pose.lane_id, 3) << "step " << step << ": the centre crossed into the target lane";
    if (abort_step < 0 && policy.phase() == LaneChangePhase::kAborting) abort_step = step;
    if (abort_step >= 0 && policy.phase() == LaneChangePhase::kWaiting) back_step = step;
  }
  ASSERT_GT(abort_step, 0) << "never aborted";
  ASSERT_GT(back_step, abort_step) << "never returned";
  EXPECT_LT(std::abs(sim.world().vehicle(0).pose.d_centre), 0.2);
  EXPECT_EQ(policy.origin_lane(), 3);
}

TEST(LaneChangePolicyTest, WithoutATargetLaneItKeepsItsLane) {
  const Road road = StraightRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneChangePolicy>(PolicyParams{}, LateralIntent::kLeft,
                                                       SpeedVariant::kKeep));
  Simulator sim(World(&road, {Car(1, road, 1, 100.0, 30.0)}), std::move(drivers));
  sim.Run(100);
  const LaneChangePolicy& policy = AsLaneChange(sim, 0);
  EXPECT_EQ(policy.phase(), LaneChangePhase::kWaiting);
  EXPECT_EQ(policy.target_lane(), 0);
  EXPECT_EQ(sim.world().vehicle(0).pose.lane_id, 1);
  EXPECT_LT(std::abs(sim.world().vehicle(0).pose.d_centre), 1e-6);
}

TEST(LaneChangePolicyTest, ChangesOnceTheTargetLaneBegins) {
  // An auxiliary lane 6 right of lane 5 from s = 300 m.
  const Road road = StraightRoad(5, 3000.0, {{LaneKind::kAuxiliary, 300.0, 1500.0}});
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneChangePolicy>(WithDesiredSpeed(20.0),
                                                       LateralIntent::kRight, SpeedVariant::kKeep));
  Simulator sim(World(&road, {Car(1, road, 5, 150.0, 20.0)}), std::move(drivers));
  LaneChangePolicy& policy = AsLaneChange(sim, 0);
  for (int step = 0; step < 400 && policy.phase() != LaneChangePhase::kDone; ++step) {
    const double s = sim.world().vehicle(0).pose.s;
    sim.Step();
    if (s < 300.0) {
      EXPECT_EQ(policy.phase(), LaneChangePhase::kWaiting) << "s = " << s;
    }
  }
  EXPECT_EQ(policy.phase(), LaneChangePhase::kDone);
  EXPECT_EQ(sim.world().vehicle(0).pose.lane_id, 6);
}

TEST(LaneChangePolicyTest, ClonesContinueTheManoeuvreIdentically) {
  const Road road = StraightRoad();
  std::vector<std::unique_ptr<Driver>> drivers;
  drivers.push_back(std::make_unique<LaneChangePolicy>(PolicyParams{}, LateralIntent::kRight,
                                                       SpeedVariant::kAccelerate));
  drivers.push_back(std::make_unique<LaneKeepPolicy>(PolicyParams{}, SpeedVariant::kKeep));
  Simulator sim(World(&road, {Car(1, road, 2, 100.0, 28.0), Car(2, road, 3, 40.0, 30.0)}),
                std::move(drivers));
  sim.Run(20);
  ASSERT_EQ(AsLaneChange(sim, 0).phase(), LaneChangePhase::kChanging);

  std::vector<std::unique_ptr<Driver>> clones;
  for (std::size_t i = 0; i < sim.world().size(); ++i) clones.push_back(sim.driver(i).Clone());
  Simulator rollout(sim.world(), std::move(clones));
  EXPECT_EQ(AsLaneChange(rollout, 0).phase(), LaneChangePhase::kChanging);
  for (int step = 0; step < 80; ++step) {
    sim.Step();
    rollout.Step();
  }
  for (std::size_t i = 0; i < sim.world().size(); ++i) {
    const VehicleState& a = sim.world().vehicle(i).state;
    const VehicleState& b = rollout.world().vehicle(i).state;
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.y, b.y);
    EXPECT_EQ(a.heading, b.heading);
    EXPECT_EQ(a.speed, b.speed);
  }
  EXPECT_EQ(AsLaneChange(rollout, 0).phase(), AsLaneChange(sim, 0).phase());
}

}  // namespace
}  // namespace mpdm
