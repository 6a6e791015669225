#include "mpdm/policies/idm.h"

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/simulator.h"
#include "mpdm/policies/lane_policies.h"

namespace mpdm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(IdmTest, FreeRoadIsTheAccelerationTermAlone) {
  const IdmParams p;
  for (double v : {0.0, 10.0, 20.0, 29.0, 35.0}) {
    EXPECT_NEAR(IdmAcceleration(p, v, kInf, 0.0), p.a * (1.0 - std::pow(v / p.v0, p.delta)), 1e-12)
        << "v = " << v;
  }
  EXPECT_DOUBLE_EQ(IdmAcceleration(p, 0.0, kInf, 0.0), p.a);
  EXPECT_NEAR(IdmAcceleration(p, 20.0, kInf, 0.0), 0.8024691358024691, 1e-12);
  // Above the desired speed the driver slows down.
  EXPECT_LT(IdmAcceleration(p, 35.0, kInf, 0.0), 0.0);
}

TEST(IdmTest, HandComputedInteractionTerms) {
  const IdmParams p;
  // Closing in at 10 m/s: s* = 2 + 30 + 200 / (2 sqrt(1.5)) = 113.6497 m.
  EXPECT_NEAR(IdmAcceleration(p, 20.0, 50.0, 10.0), -4.364028778039176, 1e-9);
  // A leader pulling away fast: the dynamic term is negative and s* floors at s0.
  EXPECT_NEAR(IdmAcceleration(p, 10.0, 10.0, 30.0), 0.9476543209876543, 1e-12);
  // Standing at the jam distance behind a standing car: at rest and stays so.
  EXPECT_NEAR(IdmAcceleration(p, 0.0, p.s0, 0.0), 0.0, 1e-12);
}

TEST(IdmTest, EquilibriumGapGivesZeroAcceleration) {
  for (double delta : {4.0, 3.5, 2.0}) {
    IdmParams p;
    p.delta = delta;
    for (double v : {0.0, 5.0, 15.0, 25.0, 29.5}) {
      const double expected = (p.s0 + v * p.T) / std::sqrt(1.0 - std::pow(v / p.v0, delta));
      const double gap = IdmEquilibriumGap(p, v);
      EXPECT_NEAR(gap, expected, 1e-9 * expected) << "delta " << delta << " v " << v;
      EXPECT_NEAR(IdmAcceleration(p, v, gap, v), 0.0, 1e-12) << "delta " << delta << " v " << v;
    }
  }
  EXPECT_NEAR(IdmEquilibriumGap(IdmParams{}, 20.0), 35.722003561692034, 1e-9);
}

TEST(IdmTest, OverlapGivesTheStrongestBraking) {
  const IdmParams p;
  // s* >= s0 = 2 m, so (s*/0.1)^2 >= 400 and the 9 b bound applies.
  EXPECT_DOUBLE_EQ(IdmAcceleration(p, 20.0, 0.0, 20.0), -9.0 * p.b);
  EXPECT_DOUBLE_EQ(IdmAcceleration(p, 20.0, -3.0, 25.0), -9.0 * p.b);
  // A jam distance below 0.3 m shows the scaling itself: -b (0.05 / 0.1)^2 at rest.
  IdmParams small = p;
  small.s0 = 0.05;
  EXPECT_NEAR(IdmAcceleration(small, 0.0, -1.0, 0.0), -0.25 * p.b, 1e-12);
}

TEST(IdmTest, ValidateNamesTheField) {
  const auto expect_names = [](IdmParams p, const std::string& field) {
    try {
      Validate(p);
      ADD_FAILURE() << field << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(field + ":", 0), 0u) << e.what();
    }
  };
  EXPECT_NO_THROW(Validate(IdmParams{}));
  IdmParams p;
  p.v0 = 0.0;
  expect_names(p, "v0");
  p = {};
  p.T = -1.0;
  expect_names(p, "T");
  p = {};
  p.s0 = std::nan("");
  expect_names(p, "s0");
  p = {};
  p.a = kInf;
  expect_names(p, "a");
  p = {};
  p.b = 0.0;
  expect_names(p, "b");
  p = {};
  p.delta = -4.0;
  expect_names(p, "delta");
}

TEST(IdmTest, EquilibriumGapNeedsASpeedBelowTheDesiredOne) {
  const IdmParams p;
  for (double v : {-1.0, 30.0, 31.0, std::nan("")}) {
    try {
      IdmEquilibriumGap(p, v);
      ADD_FAILURE() << "v = " << v << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("v:", 0), 0u) << e.what();
    }
  }
}

// Holds its speed, straight ahead: the platoon's leader.
class ConstantSpeedDriver : public Driver {
 public:
  Control Act(const World&, std::size_t, double) override { return {}; }
  std::unique_ptr<Driver> Clone() const override {
    return std::make_unique<ConstantSpeedDriver>(*this);
  }
  std::string name() const override { return "constant"; }
};

TEST(IdmTest, PlatoonSettlesToTheEquilibriumGapOfTheLeadersSpeed) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 1;
  spec.length = 20000.0;
  const Road road = Road::FromSpec(spec);
  const double y = road.lane(1).centre_offset(0.0);
  constexpr double kLeaderSpeed = 20.0;

  // Front to back: a leader at 20 m/s, then followers at gaps and speeds far from equilibrium.
  const std::vector<double> gaps = {15.0, 70.0, 25.0, 50.0};
  const std::vector<double> speeds = {26.0, 12.0, 22.0, 17.0};
  std::vector<World::Vehicle> vehicles;
  std::vector<std::unique_ptr<Driver>> drivers;
  World::Vehicle lead;
  lead.id = 1;
  lead.state = {.x = 1000.0, .y = y, .heading = 0.0, .speed = kLeaderSpeed};
  vehicles.push_back(lead);
  drivers.push_back(std::make_unique<ConstantSpeedDriver>());
  const PolicyParams params;  // v0 = 30 m/s: the followers are bound by the leader
  for (std::size_t k = 0; k < gaps.size(); ++k) {
    World::Vehicle v = vehicles.back();
    v.id = static_cast<std::int64_t>(k + 2);
    v.state.x -= gaps[k] + v.shape.length;
    v.state.speed = speeds[k];
    vehicles.push_back(v);
    drivers.push_back(std::make_unique<LaneKeepPolicy>(params, SpeedVariant::kKeep));
  }
  Simulator sim(World(&road, vehicles), std::move(drivers));
  sim.Run(3000);  // 300 s

  const double expected = IdmEquilibriumGap(params.idm, kLeaderSpeed);
  for (std::size_t i = 1; i < sim.world().size(); ++i) {
    const Neighbor leader = sim.world().Leader(i, 1);
    ASSERT_TRUE(leader.exists());
    EXPECT_EQ(leader.index, static_cast<int>(i - 1));
    EXPECT_NEAR(leader.gap, expected, 0.05) << "follower " << i;
    EXPECT_NEAR(sim.world().vehicle(i).state.speed, kLeaderSpeed, 0.01) << "follower " << i;
  }
}

// Reference values from an independent transcription of Kesting, Treiber and Helbing (2010),
// eqs. 3-5, with the default IdmParams (a = 1, b = 1.5).
TEST(AccTest, CapsIdmsOverreactionToAHarmlessCutIn) {
  const IdmParams p;
  // A vehicle 1 m/s slower appears 15 m ahead of one at 25 m/s: IDM asks -10.5 m/s^2, the CAH
  // (leader keeping its speed) only -dv^2 / 2 gap = -0.03 m/s^2; the blend brakes ~a_CAH - b.
  EXPECT_NEAR(IdmAcceleration(p, 25.0, 15.0, 24.0), -10.463173265676623, 1e-9);
  EXPECT_NEAR(AccAcceleration(p, 25.0, 15.0, 24.0, 0.0), -1.6226290208412182, 1e-9);
  // A braking leader (-2 m/s^2), the CAH's first branch: v^2 a_l / (v_l^2 - 2 gap a_l).
  EXPECT_NEAR(AccAcceleration(p, 20.0, 30.0, 10.0, -2.0), -5.2204837345145805, 1e-9);
}

TEST(AccTest, IsIdmWhereIdmAsksNoMoreThanTheCahOrWithoutCoolness) {
  const IdmParams p;
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_DOUBLE_EQ(AccAcceleration(p, 20.0, 100.0, 20.0, 0.0),
                   IdmAcceleration(p, 20.0, 100.0, 20.0));
  EXPECT_DOUBLE_EQ(AccAcceleration(p, 25.0, 15.0, 24.0, 0.0, 0.0),
                   IdmAcceleration(p, 25.0, 15.0, 24.0));
  EXPECT_DOUBLE_EQ(AccAcceleration(p, 25.0, inf, 0.0, 0.0), IdmAcceleration(p, 25.0, inf, 0.0));
  EXPECT_DOUBLE_EQ(AccAcceleration(p, 25.0, 0.0, 20.0, 0.0), -9.0 * p.b);  // overlap
  // Never harder braking than IDM (b tanh(x / b) >= x for x < 0).
  for (double gap : {5.0, 10.0, 20.0, 40.0}) {
    EXPECT_GE(AccAcceleration(p, 30.0, gap, 20.0, -1.0), IdmAcceleration(p, 30.0, gap, 20.0));
  }
}

}  // namespace
}  // namespace mpdm
