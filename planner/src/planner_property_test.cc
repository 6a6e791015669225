// A property of RunOnce over random valid scenes (random roads, lanes, speeds, gaps, histories):
// it never throws and the decision's trajectory never leaves the road. A valid scene is what the
// tracker lets through: finite states, speeds >= 0, vehicles on lanes, no two overlapping.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "mpdm/common/road.h"
#include "mpdm/planner/planner.h"
#include "mpdm/prediction/behavior_predictor.h"

namespace mpdm {
namespace {

// A vehicle at (s, lane centre) with a 2 s constant-speed history along the lane.
TrackedVehicle AlongLane(const Road& road, std::int64_t id, int lane, double s, double speed) {
  TrackedVehicle v;
  v.id = id;
  for (int k = 19; k >= 0; --k) {
    const double sk = s - speed * 0.1 * k;
    const Eigen::Vector2d p = road.reference().ToCartesian({sk, road.lane(lane).centre_offset(sk)});
    v.history.push_back({.x = p.x(),
                         .y = p.y(),
                         .heading = road.reference().HeadingAt(sk),
                         .speed = speed,
                         .accel = 0,
                         .curvature = road.reference().CurvatureAt(sk)});
  }
  return v;
}

struct RandomScene {
  Road road;
  PlanningInput input;
};

RandomScene MakeRandomScene(std::mt19937& rng) {
  const auto uniform = [&](double a, double b) {
    return std::uniform_real_distribution(a, b)(rng);
  };
  SyntheticRoadSpec spec;
  spec.main_lanes = std::uniform_int_distribution(2, 5)(rng);
  spec.length = 1500.0;
  spec.lane_width = uniform(3.0, 4.0);
  spec.curvature = uniform(-1.5e-3, 1.5e-3);  // radius >= 670 m
  RandomScene scene{.road = Road::FromSpec(spec), .input = {}};
  const auto lane = [&] { return std::uniform_int_distribution(1, spec.main_lanes)(rng); };
  struct Slot {
    int lane;
    double s;
  };
  std::vector<Slot> taken;
  const auto free = [&](int l, double s) {
    for (const Slot& t : taken) {
      if (t.lane == l && std::abs(t.s - s) < 8.0) return false;  // 4.5 m cars, a 3.5 m gap
    }
    return true;
  };
  const int ego_lane = lane();
  const double ego_s = uniform(300.0, 600.0);
  taken.push_back({ego_lane, ego_s});
  scene.input.ego = AlongLane(scene.road, 0, ego_lane, ego_s, uniform(5.0, 35.0));
  const int n = std::uniform_int_distribution(0, 16)(rng);
  for (int i = 0; i < n; ++i) {
    const int l = lane();
    const double s = ego_s + uniform(-120.0, 150.0);
    if (!free(l, s)) continue;
    taken.push_back({l, s});
    scene.input.vehicles.push_back(AlongLane(scene.road, i + 1, l, s, uniform(0.0, 40.0)));
  }
  scene.input.stamp = 10.0;
  scene.input.desired_speed = uniform(20.0, 35.0);
  if (std::bernoulli_distribution(0.3)(rng)) {
    scene.input.route.target_lane = lane();
    scene.input.route.exit_s = ego_s + uniform(200.0, 800.0);
  }
  return scene;
}

TEST(PlannerPropertyTest, RandomValidScenesNeverThrowAndTheTrajectoryStaysOnTheRoad) {
  MpdmPlanner planner(PlannerConfig{}, MakeConstantVelocityPredictor());
  std::mt19937 rng(20261217);
#ifdef NDEBUG
  constexpr int kScenes = 300;
#else
  constexpr int kScenes = 60;  // the sanitizer build (Debug) plans about 20 times slower
#endif
  for (int i = 0; i < kScenes; ++i) {
    const RandomScene scene = MakeRandomScene(rng);
    // The check below can fail: a point a lane beyond the leftmost lane's edge is off the road.
    const double s = 400.0;
    const double off = scene.road.lanes().front().LeftEdge(s) + scene.road.lanes().front().width(s);
    ASSERT_FALSE(scene.road.Locate(scene.road.reference().ToCartesian({s, off})).has_value());
    planner.Init(&scene.road);
    Decision d;
    ASSERT_NO_THROW(d = planner.RunOnce(scene.input)) << "scene " << i;
    ASSERT_FALSE(d.trajectory.empty()) << "scene " << i;
    for (const TrajectoryPoint& p : d.trajectory) {
      ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.speed))
          << "scene " << i << " t " << p.t;
      EXPECT_GE(p.speed, 0.0) << "scene " << i << " t " << p.t;
      const auto on = scene.road.Locate(Eigen::Vector2d(p.x, p.y));
      ASSERT_TRUE(on.has_value()) << "scene " << i << ": the trajectory leaves the road at t "
                                  << p.t << " (" << p.x << ", " << p.y << "), policy "
                                  << ToString(d.policy);
    }
  }
}

}  // namespace
}  // namespace mpdm
