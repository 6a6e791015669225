#pragma once
// Collision and safety queries on a world: oriented-box overlap (separating axis test), the
// colliding pairs of a scene, time-to-collision and gaps for rewards.

#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include "mpdm/forward_sim/world.h"

namespace mpdm {

struct OrientedBox {
  double x = 0, y = 0;  // centre
  double heading = 0;
  double length = 0, width = 0;
};

OrientedBox BoxOf(const World::Vehicle& v);
// True when the boxes intersect (touching counts). Exact for rectangles.
bool Overlap(const OrientedBox& a, const OrientedBox& b);

// Pairs (i < j) of colliding vehicles. Only vehicles sharing a lane (or astride into it) and
// close along s are tested, so the cost is O(N log N), not O(N^2).
std::vector<std::pair<int, int>> FindCollisions(const World& world);

// Who is to blame for a contact between vehicles `a` and `b` (nuPlan's at-fault classes): `a` is at
// fault when it moved sideways into `b` (lateral speed towards it above 0.2 m/s), or ran into `b`
// ahead of it (b's centre ahead of a's along the road) while `b` was not itself moving sideways
// into `a`. Being rear-ended while keeping the lane, and a vehicle cutting in that lands on a's
// front or side, are not a's fault. Used by the planner's rollouts (a collision the ego does not
// cause must not make every candidate unsafe) and by the closed-loop metrics alike.
bool AtFault(const World& world, std::size_t a, std::size_t b);

// The pairs of vehicle ids (smaller first) whose boxes started to overlap since the previous
// Update: a contact is counted once, when it begins, for a world assembled frame by frame (a
// replay, a recorded closed loop) as TrafficSimulation counts its own.
class CollisionTracker {
 public:
  const std::vector<std::pair<std::int64_t, std::int64_t>>& Update(const World& world);

 private:
  std::set<std::pair<std::int64_t, std::int64_t>> overlapping_;
  std::vector<std::pair<std::int64_t, std::int64_t>> started_;
};

// Time until vehicle i reaches its leader in its own lane (and in the lane it reaches into)
// at the current speeds: gap / closing speed; +infinity when not closing or no leader.
double TimeToCollision(const World& world, std::size_t i);

}  // namespace mpdm
