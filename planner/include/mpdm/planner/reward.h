#pragma once
// The reward of one closed-loop rollout of the ego, observed step by step. Every term is
// dimensionless and weighted by RewardWeights (config.h); higher is better.
//
//   efficiency   + progress * (distance along the road / (desired speed * horizon))
//                - speed_deviation * mean |v - v_des| / v_des
//                - lane_speed * max(0, v_des - v_leader) / v_des   (the final lane's leader, when
//                  closer than lane_speed_lookahead: what the lane allows after the horizon)
//   safety       - collision                  (the ego's box overlaps another's at any step)
//                - ttc * mean max(0, 1 - TTC / ttc_threshold)         (TTC to the ego's leader)
//                - headway * mean max(0, 1 - headway / min_headway)   (time gap to the leader)
//                - others_braking * mean sum_f max(0, -a_f - hard_braking) / hard_braking
//                                             (f: the ego's followers, in each lane it occupies)
//   comfort      - accel * mean a^2 - jerk * mean jerk^2 - lateral_accel * mean (v^2 kappa)^2
//   navigation   - route_lane * lanes between the final lane and the route's target lane
//                  (no target lane: the mainline; 2 * route_lane when ending off it)
//                - exit_urgency * lanes away * (1 - distance to exit / exit_horizon), near an exit
//                - lane_change * lane changes made (centre crossings of a dividing line)
//   consistency  - switch_target when the policy heads for another lane than the previous
//                  decision did, else - switch_speed when only its speed variant differs
// Means are over the simulated steps.

#include <cstddef>
#include <limits>
#include <optional>

#include "mpdm/forward_sim/world.h"
#include "mpdm/planner/config.h"
#include "mpdm/planner/planner.h"

namespace mpdm {

// Lanes between two lanes at s, walking LeftOf/RightOf (0 when equal, or when either is 0 or the
// walk does not meet `to` within 8 lanes: then the number of main lanes, a large but finite cost).
int LaneDistance(const Road& road, int from, int to, double s);

// The consistency term of a candidate, from the previous decision (none: 0).
double ConsistencyReward(const RewardWeights& w, const EgoPolicy& policy, int target_lane,
                         const std::optional<PreviousDecision>& previous);

class RolloutScorer {
 public:
  // `ego` indexes the ego in the worlds passed to Observe/Finish. Preconditions: desired_speed
  // and horizon positive.
  RolloutScorer(const RewardWeights& weights, const RoutePreference& route, double desired_speed,
                double horizon, const World& start, std::size_t ego);

  // After every step of length dt.
  void Observe(const World& world, double dt);
  bool collided() const { return collided_; }
  // The first collision was the ego's doing (forward_sim's AtFault against any vehicle it touched).
  bool collided_at_fault() const { return collided_at_fault_; }
  // Time into the rollout of that first collision, when at fault (+infinity otherwise), s.
  double at_fault_contact_s() const { return at_fault_contact_s_; }
  double min_ttc() const { return min_ttc_; }
  int lane_changes() const { return lane_changes_; }

  // Efficiency, safety, comfort and navigation; consistency is the caller's (it depends on the
  // policy only).
  RewardTerms Finish(const World& world) const;

 private:
  const RewardWeights& w_;
  RoutePreference route_;
  double desired_speed_, horizon_;
  std::size_t ego_;
  double s_start_;
  int lane_;
  double prev_accel_;
  int steps_ = 0;
  double speed_dev_ = 0, ttc_ = 0, headway_ = 0, others_ = 0;
  double accel2_ = 0, jerk2_ = 0, lat2_ = 0;
  double min_ttc_ = std::numeric_limits<double>::infinity();
  int lane_changes_ = 0;
  bool collided_ = false;
  bool collided_at_fault_ = false;
  double at_fault_contact_s_ = std::numeric_limits<double>::infinity();
};

}  // namespace mpdm
