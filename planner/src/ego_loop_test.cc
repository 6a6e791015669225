#include "mpdm/planner/ego_loop.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "planner_test_scenes.h"

namespace mpdm {
namespace {

using ::testing::HasSubstr;
using testing::OnLane;
using testing::ScriptedPredictor;
using testing::StraightRoad;

World::Vehicle Simulated(const TrackedVehicle& v) {
  World::Vehicle w;
  w.id = v.id;
  w.shape = v.shape;
  w.state = v.now();
  return w;
}

// Steps the ego alone for `steps` x 0.1 s under `executor`; with `confirm`, the executor is given
// `policy` again before every step, as a planner confirming its decision would.
World DriveAlone(World world, DecisionExecutor& executor, const EgoPolicy& policy, int steps,
                 bool confirm) {
  for (int k = 0; k < steps; ++k) {
    if (confirm) executor.Execute(policy, false, world.vehicle(0).state.speed);
    const Control c = executor.Act(world, 0, 0.1 * k);
    World::Vehicle v = world.vehicle(0);
    v.state = StepVehicle(v.state, c, v.limits, 0.1);
    world = World(&world.road(), {v});
  }
  return world;
}

TEST(DecisionExecutorTest, AConfirmedLaneChangeKeepsItsPathAndANewOneStartsAfresh) {
  const Road road = StraightRoad();
  const World start(&road, {Simulated(OnLane(road, 1, 2, 100, 25))});
  const EgoPolicy left{LateralIntent::kLeft, SpeedVariant::kKeep};

  DecisionExecutor once(PlannerConfig{}, 25.0);
  once.Execute(left, false, 25.0);
  DecisionExecutor confirmed = once;  // the same driver, then confirmed every cycle
  const World a = DriveAlone(start, once, left, 15, /*confirm=*/false);
  const World b = DriveAlone(start, confirmed, left, 15, /*confirm=*/true);
  EXPECT_DOUBLE_EQ(a.vehicle(0).state.y, b.vehicle(0).state.y);
  EXPECT_DOUBLE_EQ(a.vehicle(0).state.x, b.vehicle(0).state.x);
  // Half-way across, moving left (y grows to the left: lane 1 is leftmost).
  EXPECT_GT(b.vehicle(0).state.y, road.lane(2).centre_offset(100) + 0.3);

  // A lane change that starts where the first one is after 1.5 s plans its own path: it steers
  // differently from the one in progress.
  DecisionExecutor fresh(PlannerConfig{}, 25.0);
  fresh.Execute(left, false, b.vehicle(0).state.speed);
  const Control kept = confirmed.Act(b, 0, 1.5);
  const Control restarted = fresh.Act(b, 0, 1.5);
  EXPECT_GT(std::abs(kept.curvature - restarted.curvature), 1e-5);
}

TEST(DecisionExecutorTest, AFallbackBrakesInLaneAndAnotherDecisionReplacesIt) {
  const Road road = StraightRoad();
  const World world(&road, {Simulated(OnLane(road, 1, 2, 100, 25))});
  PlannerConfig config;
  DecisionExecutor executor(config, 25.0);
  EXPECT_FALSE(executor.executing());
  EXPECT_THROW(executor.Act(world, 0, 0), std::logic_error);
  executor.Execute(EgoPolicy{LateralIntent::kKeep, SpeedVariant::kDecelerate}, true, 25.0);
  EXPECT_TRUE(executor.fallback());
  EXPECT_LE(executor.Act(world, 0, 0).accel, -config.fallback_decel);
  executor.Execute(EgoPolicy{}, false, 25.0);  // LK-keep at the desired speed: no braking
  EXPECT_FALSE(executor.fallback());
  EXPECT_NEAR(executor.Act(world, 0, 0).accel, 0.0, 1e-6);
}

TEST(DecisionExecutorTest, RejectsABadDesiredSpeed) {
  EXPECT_THROW(DecisionExecutor(PlannerConfig{}, 0.0), std::invalid_argument);
}

class EgoLoopTest : public ::testing::Test {
 protected:
  EgoLoopTest()
      : road_(StraightRoad()),
        loop_(std::make_unique<MpdmPlanner>(Config(), std::make_unique<ScriptedPredictor>()),
              &road_, Options()) {}
  static PlannerConfig Config() {
    PlannerConfig c;
    c.threads = 1;
    return c;
  }
  static EgoLoopOptions Options() {
    EgoLoopOptions o;
    o.desired_speed = 25.0;
    o.planning_deadline_s = 10.0;  // never cut: the tests are about the loop, not the clock
    return o;
  }
  // Frame k of a scene: the ego in lane 2 and a slower car ahead in it, both at constant speed.
  void Frame(int k) {
    const double t = 0.1 * k;
    const World world(&road_, {Simulated(OnLane(road_, 1, 2, 100 + 25 * t, 25, 1)),
                               Simulated(OnLane(road_, 2, 2, 140 + 15 * t, 15, 1))});
    loop_.tracker().ObserveFrame(world, 0, t);
  }

  Road road_;
  EgoLoop loop_;
};

TEST_F(EgoLoopTest, PlansOnTheTrackedSceneAndPassesTheSlowCarAhead) {
  for (int k = 0; k < 20; ++k) Frame(k);
  const EgoCycle cycle = loop_.Plan(1.9);
  EXPECT_FALSE(cycle.input_rejected);
  EXPECT_FALSE(cycle.decision.fallback);
  ASSERT_EQ(cycle.decision.predictions.size(), 1u);  // of the car ahead
  EXPECT_EQ(cycle.decision.predictions[0].id, 2);
  // 25 m/s behind a 15 m/s car 24 m ahead: staying in lane costs speed, a free lane is beside.
  EXPECT_NE(cycle.decision.policy.lateral, LateralIntent::kKeep);
  ASSERT_NE(loop_.last_decision(), nullptr);
  EXPECT_EQ(loop_.last_decision()->policy, cycle.decision.policy);
}

TEST_F(EgoLoopTest, ARoadChangeStartsTheSceneAfreshOnTheNewRoad) {
  for (int k = 0; k < 20; ++k) Frame(k);
  ASSERT_FALSE(loop_.Plan(1.9).decision.fallback);
  // Lane 5 exists only on the new road: a sample on it was an unknown lane before.
  StateSample on_five{.id = 7, .stamp = 2.0, .state = {}, .shape = {}, .lane_id = 5};
  const Road wide = StraightRoad(5);
  on_five.state = OnLane(wide, 7, 5, 200, 25, 1).now();
  EXPECT_FALSE(loop_.tracker().AddVehicle(on_five, 1, 2.0));
  const long dropped = loop_.tracker().drops().total();

  loop_.ChangeRoad(&wide);
  EXPECT_FALSE(loop_.tracker().has_ego());  // the old road's histories are gone
  EXPECT_EQ(loop_.tracker().vehicle_count(), 0u);
  EXPECT_EQ(loop_.last_decision(), nullptr);
  EXPECT_EQ(loop_.tracker().drops().total(), dropped);  // the counters are kept
  for (int k = 0; k < 20; ++k) {
    const double t = 2.0 + 0.1 * k;
    const World world(&wide, {Simulated(OnLane(wide, 1, 4, 300 + 25 * (t - 2), 25, 1)),
                              Simulated(OnLane(wide, 7, 5, 310 + 25 * (t - 2), 25, 1))});
    loop_.tracker().ObserveFrame(world, 0, t);
  }
  const EgoCycle cycle = loop_.Plan(3.9);
  EXPECT_FALSE(cycle.input_rejected);
  EXPECT_FALSE(cycle.decision.fallback) << cycle.decision.fallback_reason;
  ASSERT_EQ(cycle.decision.predictions.size(), 1u);
  EXPECT_EQ(cycle.decision.predictions[0].id, 7);
  EXPECT_THROW(loop_.ChangeRoad(nullptr), std::invalid_argument);
}

TEST_F(EgoLoopTest, StaleInputsGiveTheFlaggedFallbackWithTheirReason) {
  Frame(0);
  const EgoCycle late = loop_.Plan(0.5);  // nothing heard for 0.5 s > stale_after_s
  EXPECT_TRUE(late.decision.fallback);
  EXPECT_THAT(late.decision.fallback_reason, HasSubstr("ego stale"));
  const EgoCycle told = loop_.Plan(0.0, "ego stale: EgoState deadline missed");
  EXPECT_TRUE(told.decision.fallback);
  EXPECT_EQ(told.decision.fallback_reason, "ego stale: EgoState deadline missed");
  EXPECT_FALSE(told.input_rejected);
}

TEST_F(EgoLoopTest, AnEgoOffTheRoadIsRejectedIntoAFlaggedFallback) {
  StateSample off{.id = 1, .stamp = 0, .state = {.x = 100, .y = 40, .speed = 20}, .shape = {}};
  ASSERT_TRUE(loop_.tracker().AddEgo(off, 0, 0));
  const EgoCycle cycle = loop_.Plan(0);
  EXPECT_TRUE(cycle.input_rejected);
  EXPECT_TRUE(cycle.decision.fallback);
  EXPECT_THAT(cycle.decision.fallback_reason, HasSubstr("planning input rejected"));
  EXPECT_THAT(cycle.decision.fallback_reason, HasSubstr("off the road"));
}

TEST_F(EgoLoopTest, PlanWithoutAnEgoIsALogicError) {
  EXPECT_THROW(loop_.Plan(0), std::logic_error);
}

}  // namespace
}  // namespace mpdm
