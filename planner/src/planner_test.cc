#include "mpdm/planner/planner.h"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "planner_test_scenes.h"

namespace mpdm {
namespace {

using testing::OnLane;
using testing::ScriptedPredictor;
using testing::StraightRoad;

class PlannerTest : public ::testing::Test {
 protected:
  PlannerTest() : road_(StraightRoad()) {}

  Decision Plan(const PlanningInput& input,
                std::map<std::int64_t, std::array<double, 3>> predicted = {},
                PlannerConfig config = {}) {
    MpdmPlanner planner(config, std::make_unique<ScriptedPredictor>(std::move(predicted)));
    planner.Init(&road_);
    return planner.RunOnce(input);
  }

  PlanningInput EgoAt(int lane, double s, double speed) const {
    PlanningInput in;
    in.stamp = 10.0;
    in.ego = OnLane(road_, 0, lane, s, speed);
    in.desired_speed = 29.0;
    return in;
  }

  static const PolicyEvaluation& Evaluation(const Decision& d, const std::string& policy) {
    for (const PolicyEvaluation& e : d.evaluations) {
      if (ToString(e.policy) == policy) return e;
    }
    throw std::runtime_error("no evaluation of " + policy);
  }

  Road road_;
};

TEST_F(PlannerTest, EmptyRoadKeepsLaneAndHoldsTheDesiredSpeed) {
  const Decision d = Plan(EgoAt(2, 500, 29.0));
  EXPECT_FALSE(d.fallback);
  EXPECT_EQ(d.policy.lateral, LateralIntent::kKeep);
  EXPECT_EQ(d.policy.speed, SpeedVariant::kKeep);
  ASSERT_EQ(d.trajectory.size(), 20u);  // 4 s at 0.2 s
  for (const TrajectoryPoint& p : d.trajectory) EXPECT_NEAR(p.speed, 29.0, 0.3);
  EXPECT_NEAR(d.trajectory.back().t, 4.0, 1e-9);
  EXPECT_EQ(d.evaluations.size(), 9u);  // the middle lane has both neighbours
}

TEST_F(PlannerTest, SlowLeaderAndFreeLeftLaneChangesLeft) {
  PlanningInput in = EgoAt(2, 500, 25.0);
  in.vehicles.push_back(OnLane(road_, 1, 2, 535, 15.0));
  in.vehicles.push_back(OnLane(road_, 3, 3, 498, 25.0));  // alongside on the right
  const Decision d = Plan(in);
  EXPECT_FALSE(d.fallback);
  EXPECT_EQ(d.policy.lateral, LateralIntent::kLeft) << ToString(d.policy);
  EXPECT_EQ(d.target_lane, 1);
  // The explanation agrees: lane keeping loses efficiency behind the slow leader.
  EXPECT_LT(Evaluation(d, "LK-keep").terms.efficiency, Evaluation(d, "LCL-keep").terms.efficiency);
}

TEST_F(PlannerTest, FastCarClosingInTheLeftLaneKeepsTheLane) {
  PlanningInput in = EgoAt(2, 500, 25.0);
  in.vehicles.push_back(OnLane(road_, 1, 2, 535, 15.0));
  in.vehicles.push_back(OnLane(road_, 2, 1, 485, 36.0));
  // The right lane is blocked too, so the only way out would be in front of the fast car.
  in.vehicles.push_back(OnLane(road_, 3, 3, 502, 25.0));
  const Decision d = Plan(in);
  EXPECT_FALSE(d.fallback);
  // Stay: whatever the policy's name, the ego does not move over while the fast car is still
  // behind it (it passes the ego after about 1.4 s) ...
  const double centre = road_.lane(2).centre_offset(500);
  for (const TrajectoryPoint& p : d.trajectory) {
    if (p.t <= 1.4) {
      EXPECT_LT(std::abs(p.y - centre), 0.9) << "t = " << p.t;
    }
  }
  // ... and keeps a safe time to collision.
  for (const PolicyEvaluation& e : d.evaluations) {
    if (e.policy == d.policy) {
      EXPECT_GT(e.min_ttc, 2.0);
    }
  }
}

TEST_F(PlannerTest, PredictedCutInSlowsDownBeforeItMoves) {
  PlanningInput in = EgoAt(2, 500, 27.0);
  // Ahead in the left lane, slower: if it cuts in, the gap is short.
  in.vehicles.push_back(OnLane(road_, 7, 1, 540, 24.0));
  in.vehicles.push_back(OnLane(road_, 8, 3, 505, 27.0));  // the right lane is not an escape
  const Decision keeps = Plan(in, {{7, {0.95, 0.04, 0.01}}});
  const Decision cuts = Plan(in, {{7, {0.05, 0.01, 0.94}}});
  EXPECT_FALSE(cuts.fallback);
  EXPECT_EQ(cuts.policy.lateral, LateralIntent::kKeep);
  // With the cut-in predicted the ego is slower 2 s ahead than without, before the other moved.
  ASSERT_EQ(keeps.trajectory.size(), cuts.trajectory.size());
  EXPECT_LT(cuts.trajectory[9].speed, keeps.trajectory[9].speed - 0.5)
      << "cut-in predicted: " << ToString(cuts.policy) << ", not: " << ToString(keeps.policy);
  EXPECT_EQ(cuts.predictions.at(0).id, 7);
  EXPECT_NEAR(cuts.predictions.at(0).p[2], 0.94, 1e-12);
}

TEST_F(PlannerTest, ExitAheadMovesRightInTime) {
  PlanningInput in = EgoAt(1, 500, 27.0);
  in.route.target_lane = 3;
  in.route.exit_s = 800.0;
  const Decision d = Plan(in);
  EXPECT_EQ(d.policy.lateral, LateralIntent::kRight) << ToString(d.policy);
  EXPECT_EQ(d.target_lane, 2);
  // Without the exit there is no reason to leave the lane.
  in.route = {};
  EXPECT_EQ(Plan(in).policy.lateral, LateralIntent::kKeep);
}

TEST(PlannerRouteTest, WithoutARouteTheEgoStaysOnTheMainline) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.length = 3000;
  spec.extra_lanes = {{LaneKind::kAuxiliary, 0.0, 900.0}, {LaneKind::kOffRamp, 900.0, 1200.0}};
  const Road road = Road::FromSpec(spec);
  MpdmPlanner planner({}, std::make_unique<ScriptedPredictor>());
  planner.Init(&road);
  // In the auxiliary lane (id 4) that turns into the off-ramp: back to the mainline.
  PlanningInput in;
  in.ego = OnLane(road, 0, 4, 600, 27.0);
  const Decision back = planner.RunOnce(in);
  EXPECT_EQ(back.policy.lateral, LateralIntent::kLeft) << ToString(back.policy);
  EXPECT_EQ(back.target_lane, 3);
  // Next to the off-ramp (id 5) in the right main lane: no candidate moves into it ...
  in.ego = OnLane(road, 0, 3, 950, 27.0);
  for (const PolicyEvaluation& e : planner.RunOnce(in).evaluations) {
    EXPECT_NE(e.target_lane, 5) << ToString(e.policy);
  }
  // ... unless the route asks for the exit.
  in.route.target_lane = 5;
  bool exit_considered = false;
  for (const PolicyEvaluation& e : planner.RunOnce(in).evaluations) {
    exit_considered = exit_considered || e.target_lane == 5;
  }
  EXPECT_TRUE(exit_considered);
}

TEST(PlannerRouteTest, NoCandidateMovesIntoAnOnRampThatEnds) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 2;
  spec.length = 3000;
  spec.extra_lanes = {{LaneKind::kOnRamp, 0.0, 700.0}};  // lane 3, ending at 700 m
  const Road road = Road::FromSpec(spec);
  MpdmPlanner planner({}, std::make_unique<ScriptedPredictor>());
  planner.Init(&road);
  // In the right main lane behind a slow leader, the left lane blocked beside: the empty on-ramp
  // on the right looks faster, but it ends 200 m ahead.
  PlanningInput in;
  in.desired_speed = 29.0;
  in.ego = OnLane(road, 0, 2, 500, 25.0);
  in.vehicles.push_back(OnLane(road, 1, 2, 530, 12.0));
  in.vehicles.push_back(OnLane(road, 2, 1, 500, 25.0));
  const Decision d = planner.RunOnce(in);
  ASSERT_FALSE(d.evaluations.empty());
  for (const PolicyEvaluation& e : d.evaluations) {
    EXPECT_NE(e.target_lane, 3) << ToString(e.policy);
  }
  EXPECT_NE(d.target_lane, 3);
  // From the on-ramp itself, merging onto the mainline is of course a candidate.
  in.ego = OnLane(road, 0, 3, 500, 25.0);
  in.vehicles.clear();
  bool merge = false;
  for (const PolicyEvaluation& e : planner.RunOnce(in).evaluations)
    merge = merge || e.target_lane == 2;
  EXPECT_TRUE(merge);
}

TEST_F(PlannerTest, BlockedAheadInEveryLaneTakesTheLeastBadCandidateBraking) {
  PlanningInput in = EgoAt(2, 500, 30.0);
  for (int lane = 1; lane <= 3; ++lane) in.vehicles.push_back(OnLane(road_, lane, lane, 512, 0.0));
  const Decision d = Plan(in);
  // Every candidate runs into a stopped vehicle: the ego's fault everywhere. The least bad is the
  // one that hits latest, braking in lane.
  EXPECT_TRUE(d.no_safe_policy);
  EXPECT_FALSE(d.fallback);
  EXPECT_EQ(ToString(d.policy), "LK-decelerate");
  for (const PolicyEvaluation& e : d.evaluations) {
    EXPECT_FALSE(e.safe) << ToString(e.policy);
    EXPECT_DOUBLE_EQ(e.at_fault_collision_probability, 1.0) << ToString(e.policy);
    EXPECT_LE(e.at_fault_contact_s, Evaluation(d, "LK-decelerate").at_fault_contact_s)
        << ToString(e.policy);
  }
}

// The highD case of issue 16: a vehicle closing fast from behind collides with the ego in every
// rollout, so no candidate used to be safe and the planner braked in lane, the worst answer. Being
// run into is not the ego's doing: the candidates stay safe, and the best of them by score
// (speeding up, away from the closing vehicle) is taken.
TEST_F(PlannerTest, AVehicleClosingFromBehindDoesNotMakeTheEgoBrake) {
  const Road one_lane = StraightRoad(1);
  PlanningInput in;
  in.stamp = 10.0;
  in.ego = OnLane(one_lane, 0, 1, 500, 20.0);
  in.desired_speed = 29.0;
  // 10.5 m gap, closing at 14 m/s: it runs into the ego whatever the ego does within 4 s.
  in.vehicles.push_back(OnLane(one_lane, 1, 1, 485, 34.0));
  MpdmPlanner planner(
      {}, std::make_unique<ScriptedPredictor>(std::map<std::int64_t, std::array<double, 3>>{}));
  planner.Init(&one_lane);
  const Decision d = planner.RunOnce(in);
  ASSERT_EQ(d.evaluations.size(), 3u);  // LK x keep, accelerate, decelerate
  for (const PolicyEvaluation& e : d.evaluations) {
    EXPECT_GT(e.collision_probability, 0.0) << ToString(e.policy);  // it does hit the ego ...
    EXPECT_EQ(e.at_fault_collision_probability, 0.0) << ToString(e.policy);  // ... from behind
    EXPECT_TRUE(e.safe) << ToString(e.policy);
  }
  EXPECT_FALSE(d.fallback);
  EXPECT_FALSE(d.no_safe_policy);
  EXPECT_EQ(ToString(d.policy), "LK-accelerate");
}

TEST_F(PlannerTest, DeterministicForTheSameInputAndSeed) {
  PlanningInput in = EgoAt(2, 500, 25.0);
  std::map<std::int64_t, std::array<double, 3>> predicted;
  for (int i = 1; i <= 12; ++i) {
    in.vehicles.push_back(OnLane(road_, i, 1 + i % 3, 430 + 15.0 * i, 20.0 + i % 5));
    predicted[i] = {0.6, 0.2, 0.2};
  }
  const Decision a = Plan(in, predicted);
  const Decision b = Plan(in, predicted);
  EXPECT_GT(a.scenarios_sampled, 1);
  ASSERT_EQ(a.evaluations.size(), b.evaluations.size());
  EXPECT_EQ(a.policy, b.policy);
  for (std::size_t i = 0; i < a.evaluations.size(); ++i) {
    EXPECT_EQ(a.evaluations[i].score, b.evaluations[i].score);
    EXPECT_EQ(a.evaluations[i].worst, b.evaluations[i].worst);
  }
  // A single-threaded planner makes the same decision, bit for bit.
  PlannerConfig one;
  one.threads = 1;
  const Decision c = Plan(in, predicted, one);
  for (std::size_t i = 0; i < a.evaluations.size(); ++i) {
    EXPECT_EQ(a.evaluations[i].score, c.evaluations[i].score);
  }
}

TEST_F(PlannerTest, ExpiredDeadlineStillDecidesOnTheMostLikelyScenario) {
  PlanningInput in = EgoAt(2, 500, 25.0);
  std::map<std::int64_t, std::array<double, 3>> predicted;
  for (int i = 1; i <= 10; ++i) {
    in.vehicles.push_back(OnLane(road_, i, 1 + i % 3, 440 + 14.0 * i, 22.0));
    predicted[i] = {0.5, 0.25, 0.25};
  }
  MpdmPlanner planner({}, std::make_unique<ScriptedPredictor>(predicted));
  planner.Init(&road_);
  const Decision full = planner.RunOnce(in);
  const Decision cut = planner.RunOnce(in, Deadline::In(-1.0));
  EXPECT_FALSE(full.deadline_hit);
  EXPECT_GT(full.scenarios_sampled, 1);
  EXPECT_TRUE(cut.deadline_hit);
  for (const PolicyEvaluation& e : cut.evaluations) EXPECT_EQ(e.scenarios, 1);
  EXPECT_EQ(cut.rollouts, static_cast<int>(cut.evaluations.size()));
  EXPECT_EQ(cut.trajectory.size(), 20u);
}

TEST_F(PlannerTest, BadInputIsRefusedWithTheVehicleNamed) {
  MpdmPlanner planner({}, std::make_unique<ScriptedPredictor>());
  PlanningInput in = EgoAt(2, 500, 25.0);
  EXPECT_THROW(planner.RunOnce(in), std::logic_error);  // before Init
  planner.Init(&road_);

  PlanningInput nan = in;
  nan.vehicles.push_back(OnLane(road_, 5, 1, 520, 20.0));
  nan.vehicles[0].history[3].speed = std::nan("");
  try {
    planner.RunOnce(nan);
    FAIL() << "NaN accepted";
  } catch (const PlanningInputError& e) {
    EXPECT_NE(std::string(e.what()).find("vehicle 5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("speed"), std::string::npos) << e.what();
  }
  PlanningInput dup = in;
  dup.vehicles.push_back(OnLane(road_, 0, 1, 520, 20.0));
  EXPECT_THROW(planner.RunOnce(dup), PlanningInputError);
  PlanningInput off = in;
  off.ego.history.back().y = 40.0;
  EXPECT_THROW(planner.RunOnce(off), PlanningInputError);
  PlanningInput empty = in;
  empty.ego.history.clear();
  EXPECT_THROW(planner.RunOnce(empty), PlanningInputError);
  // The fallback is always available and flagged with the caller's reason.
  const Decision f = planner.Fallback(in, "ego state stale for 0.5 s");
  EXPECT_TRUE(f.fallback);
  EXPECT_EQ(f.fallback_reason, "ego state stale for 0.5 s");
  ASSERT_FALSE(f.trajectory.empty());
  EXPECT_LT(f.trajectory.back().speed, 25.0);
}

TEST_F(PlannerTest, ConstantVelocityPredictorDrivesThePlannerToo) {
  PlanningInput in = EgoAt(2, 500, 25.0);
  in.vehicles.push_back(OnLane(road_, 1, 2, 535, 15.0));
  in.vehicles.push_back(OnLane(road_, 3, 3, 498, 25.0));
  MpdmPlanner planner({}, MakeConstantVelocityPredictor());
  planner.Init(&road_);
  const Decision d = planner.RunOnce(in);
  EXPECT_EQ(d.policy.lateral, LateralIntent::kLeft);
  ASSERT_EQ(d.predictions.size(), 2u);
  EXPECT_GT(d.predictions.size(), 0u);
  EXPECT_GT(d.predictions[0].p[0], 0.5);  // a straight-driving leader keeps its lane
}

// The executed decision ramps its acceleration at config.max_jerk, but brakes hard at once.
TEST(DecisionDriverTest, JerkIsBoundedExceptForHardBraking) {
  const Road road = StraightRoad();
  const auto world_with = [&](double accel, double leader_gap) {
    World::Vehicle ego;
    ego.id = 0;
    ego.state = OnLane(road, 0, 2, 100.0, 20.0).now();
    ego.state.accel = accel;
    std::vector<World::Vehicle> v = {ego};
    if (leader_gap > 0) {
      World::Vehicle lead = ego;
      lead.id = 1;
      lead.state.x += leader_gap + 4.5;
      lead.state.speed = 0.0;  // stopped ahead
      v.push_back(lead);
    }
    return World(&road, std::move(v));
  };
  PlannerConfig config;
  config.max_jerk = 4.0;  // planner/data/planner-smooth.json (off by default)
  Decision d;
  d.policy = {LateralIntent::kKeep, SpeedVariant::kAccelerate};
  // Free road, far below the desired speed: IDM asks ~+1 m/s^2 from a standing start of accel.
  const double free =
      MakeEgoDriver(config, d.policy, 29.0, 20.0)->Act(world_with(0.0, 0), 0, 0).accel;
  ASSERT_GT(free, 0.5);
  EXPECT_NEAR(MakeDecisionDriver(config, d, 29.0, 20.0)->Act(world_with(0.0, 0), 0, 0).accel,
              config.max_jerk * 0.1, 1e-12);
  // A stopped car 30 m ahead at 20 m/s: the strong braking is not held back.
  const double brake =
      MakeEgoDriver(config, d.policy, 29.0, 20.0)->Act(world_with(0.0, 30), 0, 0).accel;
  ASSERT_LT(brake, -config.jerk_free_braking);
  EXPECT_DOUBLE_EQ(MakeDecisionDriver(config, d, 29.0, 20.0)->Act(world_with(0.0, 30), 0, 0).accel,
                   brake);
  // Unlimited when switched off.
  config.max_jerk = 0.0;
  EXPECT_DOUBLE_EQ(MakeDecisionDriver(config, d, 29.0, 20.0)->Act(world_with(0.0, 0), 0, 0).accel,
                   free);
}

TEST(EgoPolicyTest, NamesRoundTrip) {
  ASSERT_EQ(AllEgoPolicies().size(), 9u);
  for (const EgoPolicy& p : AllEgoPolicies()) EXPECT_EQ(ParseEgoPolicy(ToString(p)), p);
  EXPECT_EQ(ToString(AllEgoPolicies()[0]), "LK-keep");
  EXPECT_FALSE(ParseEgoPolicy("LCX-keep").has_value());
}

}  // namespace
}  // namespace mpdm
