#include "mpdm/policies/lane_change_path.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

// A pose on lane `lane`'s centre (plus an offset) at s, aligned with the road unless told.
RoadPose PoseOn(const Road& road, int lane, double s, double offset = 0.0, double heading = 0.0) {
  RoadPose pose;
  pose.s = s;
  pose.d = road.lane(lane).centre_offset(s) + offset;
  pose.lane_id = lane;
  pose.d_centre = offset;
  pose.heading_rel = heading;
  return pose;
}

// Turn angle at vertex k over the mean of the adjacent segments.
double TurnCurvature(const std::vector<Eigen::Vector2d>& p, std::size_t k) {
  const Eigen::Vector2d in = p[k] - p[k - 1];
  const Eigen::Vector2d out = p[k + 1] - p[k];
  const double turn = std::atan2(in.x() * out.y() - in.y() * out.x(), in.dot(out));
  return turn / (0.5 * (in.norm() + out.norm()));
}

struct Case {
  double curvature;  // of the road
  double speed;      // m/s
  int origin, target;
  double offset = 0.0, heading = 0.0;  // of the start from the origin lane's centre
};

class LaneChangePathTest : public ::testing::TestWithParam<Case> {};

TEST_P(LaneChangePathTest, FromThePoseIntoTheTargetCentreWithinTheCurvatureBound) {
  const Case c = GetParam();
  SyntheticRoadSpec spec;
  spec.length = 1000.0;
  spec.curvature = c.curvature;
  const Road road = Road::FromSpec(spec);
  const LaneChangePathParams params;
  const RoadPose pose = PoseOn(road, c.origin, 100.0, c.offset, c.heading);
  const LaneChangePath plan = PlanLaneChangePath(road, pose, c.speed, c.target, params);

  const double radius = std::max(c.speed, 1.0) * std::max(c.speed, 1.0) / params.max_lateral_accel;
  EXPECT_DOUBLE_EQ(plan.max_curvature, 1.0 / radius);
  const double shift = std::abs(road.lane(c.target).centre_offset(0.0) - pose.d);
  const double min_length =
      std::max(c.speed * params.min_duration, 2.0 * std::sqrt(radius * shift));
  EXPECT_GE(plan.s_end - pose.s, min_length);

  const Polyline& path = plan.path;
  const Eigen::Vector2d start = road.reference().ToCartesian({pose.s, pose.d});
  EXPECT_LT((path.points().front() - start).norm(), 1e-6);
  const double d_target = road.lane(c.target).centre_offset(plan.s_end);
  const Eigen::Vector2d goal = road.reference().ToCartesian({plan.s_end, d_target});
  const FrenetPoint goal_on_path = path.Project(goal);
  EXPECT_LT(std::abs(goal_on_path.d), 1e-6);
  // The settle part follows the target centre to its end.
  const FrenetPoint last = road.reference().Project(path.points().back());
  EXPECT_NEAR(last.s, plan.s_end + params.settle_length, 1e-6);
  EXPECT_NEAR(last.d, d_target, 1e-6);

  std::vector<Eigen::Vector2d> frenet;
  const double d_low = std::min(pose.d, d_target) - 1e-6;
  const double d_high = std::max(pose.d, d_target) + 1e-6;
  for (std::size_t k = 0; k < path.points().size(); ++k) {
    const FrenetPoint f = road.reference().Project(path.points()[k]);
    if (k > 0) {
      EXPECT_GT(f.s, frenet.back().x()) << "point " << k;
    }
    if (c.heading == 0.0) {  // an S-curve stays between the two centres
      EXPECT_GE(f.d, d_low) << "point " << k;
      EXPECT_LE(f.d, d_high) << "point " << k;
    }
    frenet.emplace_back(f.s, f.d);
  }
  // The bound holds for the manoeuvre itself, i.e. in the Frenet frame (on a curved road the path
  // also bends with the road). Chords of an arc sampled every h metres overestimate its curvature
  // by about (h/R)^2 / 24. On a curved road the reference is a polyline with a vertex every 2 m:
  // mapping (s, d) onto it and projecting back is exact only up to the kinks at its vertices, which
  // shows as about 1 % at a sample lying on one.
  const double h = params.sample_step;
  const double bound = plan.max_curvature * (1.0 + 0.1 * (h * h) / (radius * radius) + 1e-3 +
                                             (c.curvature != 0.0 ? 0.02 : 0.0));
  double max_kappa = 0.0;
  for (std::size_t k = 1; k + 1 < frenet.size(); ++k) {
    max_kappa = std::max(max_kappa, std::abs(TurnCurvature(frenet, k)));
    if (c.curvature == 0.0) {
      EXPECT_LE(std::abs(TurnCurvature(path.points(), k)), bound) << "point " << k;
    }
  }
  EXPECT_LE(max_kappa, bound);
  if (radius >= 4.0 * h) {  // resolved by the samples: it does turn that tightly
    EXPECT_GT(max_kappa, 0.5 * plan.max_curvature);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, LaneChangePathTest,
    ::testing::Values(Case{0.0, 30.0, 3, 2}, Case{0.0, 30.0, 3, 4}, Case{0.0, 20.0, 1, 2},
                      Case{0.0, 5.0, 4, 5}, Case{0.0, 0.3, 2, 1}, Case{1.0 / 1000.0, 25.0, 2, 3},
                      Case{-1.0 / 1000.0, 25.0, 3, 2},
                      // Starting off-centre, heading away from the target (an abort).
                      Case{0.0, 25.0, 3, 4, 0.8, 0.04}, Case{0.0, 25.0, 3, 2, -1.0, -0.03}));

TEST(LaneChangePathPreconditionTest, TargetLaneMustExistAtTheVehicle) {
  SyntheticRoadSpec spec;
  spec.main_lanes = 3;
  spec.extra_lanes = {{LaneKind::kAuxiliary, 300.0, 500.0}};
  const Road road = Road::FromSpec(spec);
  const RoadPose pose = PoseOn(road, 3, 100.0);
  for (int target : {4, 9}) {
    try {
      PlanLaneChangePath(road, pose, 20.0, target);
      ADD_FAILURE() << "lane " << target << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("target_lane:", 0), 0u) << e.what();
    }
  }
  EXPECT_NO_THROW(PlanLaneChangePath(road, PoseOn(road, 3, 350.0), 20.0, 4));
}

TEST(LaneChangePathPreconditionTest, ValidateNamesTheField) {
  const auto expect_names = [](LaneChangePathParams p, const std::string& field) {
    try {
      Validate(p);
      ADD_FAILURE() << field << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(field + ":", 0), 0u) << e.what();
    }
  };
  EXPECT_NO_THROW(Validate(LaneChangePathParams{}));
  LaneChangePathParams p;
  p.max_lateral_accel = 0.0;
  expect_names(p, "max_lateral_accel");
  p = {};
  p.min_duration = -1.0;
  expect_names(p, "min_duration");
  p = {};
  p.settle_length = std::nan("");
  expect_names(p, "settle_length");
  p = {};
  p.sample_step = 0.0;
  expect_names(p, "sample_step");
}

}  // namespace
}  // namespace mpdm
