#include "mpdm/planner/reward.h"

#include <algorithm>
#include <cmath>

#include "mpdm/common/error.h"
#include "mpdm/forward_sim/collision.h"

namespace mpdm {
namespace {

constexpr int kMaxLaneWalk = 8;

int MainLanes(const Road& road) {
  return static_cast<int>(std::count_if(road.lanes().begin(), road.lanes().end(),
                                        [](const Lane& l) { return l.kind == LaneKind::kMain; }));
}

struct Contact {
  bool any = false;
  bool at_fault = false;  // the ego caused one of them
};

// Collision test against the vehicles near the ego along s only: a rollout holds tens of
// vehicles, a full FindCollisions per step would cost more than the whole reward.
Contact EgoContact(const World& world, std::size_t ego) {
  const World::Vehicle& e = world.vehicle(ego);
  const OrientedBox box = BoxOf(e);
  Contact c;
  for (std::size_t j = 0; j < world.size(); ++j) {
    if (j == ego) continue;
    const World::Vehicle& o = world.vehicle(j);
    const double reach = 0.5 * (e.shape.length + o.shape.length) + 2.0;
    if (std::abs(o.pose.s - e.pose.s) > reach) continue;
    if (!Overlap(box, BoxOf(o))) continue;
    c.any = true;
    c.at_fault = c.at_fault || AtFault(world, ego, j);
  }
  return c;
}

double Hinge(double x) { return std::max(0.0, x); }

}  // namespace

int LaneDistance(const Road& road, int from, int to, double s) {
  if (from == to || from == 0 || to == 0) return 0;
  for (const bool left : {true, false}) {
    int lane = from;
    for (int k = 1; k <= kMaxLaneWalk; ++k) {
      const std::optional<int> next = left ? road.LeftOf(lane, s) : road.RightOf(lane, s);
      if (!next) break;
      lane = *next;
      if (lane == to) return k;
    }
  }
  return std::max(1, MainLanes(road));
}

double ConsistencyReward(const RewardWeights& w, const EgoPolicy& policy, int target_lane,
                         const std::optional<PreviousDecision>& previous) {
  if (!previous) return 0.0;
  if (previous->target_lane != target_lane) return -w.switch_target;
  if (previous->policy.speed != policy.speed) return -w.switch_speed;
  return 0.0;
}

RolloutScorer::RolloutScorer(const RewardWeights& weights, const RoutePreference& route,
                             double desired_speed, double horizon, const World& start,
                             std::size_t ego)
    : w_(weights),
      route_(route),
      desired_speed_(desired_speed),
      horizon_(horizon),
      ego_(ego),
      s_start_(start.vehicle(ego).pose.s),
      lane_(start.vehicle(ego).pose.lane_id),
      prev_accel_(start.vehicle(ego).state.accel) {
  CheckPositive(desired_speed, "RolloutScorer: desired_speed");
  CheckPositive(horizon, "RolloutScorer: horizon");
}

void RolloutScorer::Observe(const World& world, double dt) {
  const World::Vehicle& e = world.vehicle(ego_);
  const double v = e.state.speed;
  ++steps_;
  speed_dev_ += std::abs(v - desired_speed_) / desired_speed_;
  const double jerk = (e.state.accel - prev_accel_) / dt;
  prev_accel_ = e.state.accel;
  accel2_ += e.state.accel * e.state.accel;
  jerk2_ += jerk * jerk;
  const double lat = v * v * e.state.curvature;
  lat2_ += lat * lat;

  const double ttc = TimeToCollision(world, ego_);
  min_ttc_ = std::min(min_ttc_, ttc);
  ttc_ += Hinge(1.0 - ttc / w_.ttc_threshold);
  const int lane = e.pose.lane_id;
  if (lane != 0) {
    const Neighbor leader = world.Leader(ego_, lane);
    if (leader.exists()) {
      headway_ += Hinge(1.0 - std::max(leader.gap, 0.0) / std::max(v, 1.0) / w_.min_headway);
    }
    for (const int l : {lane, e.pose.other_lane_id}) {
      if (l == 0) continue;
      const Neighbor follower = world.Follower(ego_, l);
      if (!follower.exists()) continue;
      const double a = world.vehicle(static_cast<std::size_t>(follower.index)).state.accel;
      others_ += Hinge(-a - w_.hard_braking) / w_.hard_braking;
    }
    if (lane_ != 0 && lane != lane_) ++lane_changes_;
    lane_ = lane;
  }
  if (!collided_) {
    // Fault is judged at the first contact; what follows it is its consequence.
    const Contact c = EgoContact(world, ego_);
    collided_ = c.any;
    collided_at_fault_ = c.at_fault;
    if (c.at_fault) at_fault_contact_s_ = steps_ * dt;
  }
}

RewardTerms RolloutScorer::Finish(const World& world) const {
  const World::Vehicle& e = world.vehicle(ego_);
  const double n = std::max(steps_, 1);
  RewardTerms r;
  double lane_speed = 0;
  if (e.pose.lane_id != 0) {
    const Neighbor leader = world.Leader(ego_, e.pose.lane_id);
    if (leader.exists() && leader.gap < w_.lane_speed_lookahead) {
      lane_speed = Hinge(desired_speed_ - leader.speed) / desired_speed_;
    }
  }
  r.efficiency = w_.progress * (e.pose.s - s_start_) / (desired_speed_ * horizon_) -
                 w_.speed_deviation * speed_dev_ / n - w_.lane_speed * lane_speed;
  r.safety = -(collided_ ? w_.collision : 0.0) - w_.ttc * ttc_ / n - w_.headway * headway_ / n -
             w_.others_braking * others_ / n;
  r.comfort = -(w_.accel * accel2_ + w_.jerk * jerk2_ + w_.lateral_accel * lat2_) / n;
  double navigation = -w_.lane_change * lane_changes_;
  if (route_.target_lane == 0) {
    // No route: the mainline. Ending in an auxiliary lane or on a ramp costs two lanes' worth,
    // so the ego moves back before the lane turns into an exit.
    if (lane_ != 0 && !world.road().IsMain(lane_)) navigation -= 2.0 * w_.route_lane;
  } else {
    const int away = LaneDistance(world.road(), lane_, route_.target_lane, e.pose.s);
    navigation -= w_.route_lane * away;
    if (std::isfinite(route_.exit_s)) {
      const double to_exit = route_.exit_s - e.pose.s;
      if (to_exit < w_.exit_horizon) {
        navigation -= w_.exit_urgency * away * (1.0 - std::max(to_exit, 0.0) / w_.exit_horizon);
      }
    }
  }
  r.navigation = navigation;
  return r;
}

}  // namespace mpdm
