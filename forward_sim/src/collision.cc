#include "mpdm/forward_sim/collision.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <optional>

namespace mpdm {

namespace {

// Two boxes can only touch when their centres are within the sum of their half diagonals. Along s
// that distance can stretch on a bend (by 1 / (1 - kappa d) inside it) and by the reference
// line's kinks, hence the relative and absolute slack.
constexpr double kReachStretch = 1.25;
constexpr double kReachMargin = 1.0;  // m
// Lateral slack for a footprint near a lane edge: the lane strips follow the reference polyline,
// whose direction jumps at each vertex, while the box is measured against one segment.
constexpr double kEdgeSlack = 0.1;  // m
// Slower sideways motion is lane keeping, not moving into a neighbour.
constexpr double kAtFaultLateralSpeed = 0.2;  // m/s

double HalfDiagonal(const World::Vehicle& v) {
  return 0.5 * std::hypot(v.shape.length, v.shape.width);
}

struct Axes {
  double ux, uy;  // along the heading
  double vx, vy;  // to the left of it
  double hl, hw;  // half length, half width
};

Axes AxesOf(const OrientedBox& b) {
  const double c = std::cos(b.heading);
  const double s = std::sin(b.heading);
  return {c, s, -s, c, 0.5 * b.length, 0.5 * b.width};
}

// Half the extent of a box's projection onto the unit axis (ax, ay).
double Radius(const Axes& b, double ax, double ay) {
  return b.hl * std::abs(b.ux * ax + b.uy * ay) + b.hw * std::abs(b.vx * ax + b.vy * ay);
}

bool SeparatedAlong(const Axes& a, const Axes& b, double dx, double dy, double ax, double ay) {
  return std::abs(dx * ax + dy * ay) > Radius(a, ax, ay) + Radius(b, ax, ay);
}

}  // namespace

OrientedBox BoxOf(const World::Vehicle& v) {
  return {v.state.x, v.state.y, v.state.heading, v.shape.length, v.shape.width};
}

bool Overlap(const OrientedBox& a, const OrientedBox& b) {
  const Axes pa = AxesOf(a);
  const Axes pb = AxesOf(b);
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  // Separating axis theorem: two convex polygons are disjoint exactly when the projections onto
  // one of their edge normals are; a rectangle has two distinct ones.
  return !(SeparatedAlong(pa, pb, dx, dy, pa.ux, pa.uy) ||
           SeparatedAlong(pa, pb, dx, dy, pa.vx, pa.vy) ||
           SeparatedAlong(pa, pb, dx, dy, pb.ux, pb.uy) ||
           SeparatedAlong(pa, pb, dx, dy, pb.vx, pb.vy));
}

std::vector<std::pair<int, int>> FindCollisions(const World& world) {
  std::vector<std::pair<int, int>> pairs;
  const std::size_t n = world.size();
  double max_reach = 0.0;
  for (const World::Vehicle& v : world.vehicles()) max_reach = std::max(max_reach, HalfDiagonal(v));

  const auto test = [&](int a, int b) {
    const World::Vehicle& va = world.vehicle(static_cast<std::size_t>(a));
    const World::Vehicle& vb = world.vehicle(static_cast<std::size_t>(b));
    if (Overlap(BoxOf(va), BoxOf(vb))) pairs.emplace_back(std::min(a, b), std::max(a, b));
  };

  for (const Lane& lane : world.road().lanes()) {
    const std::vector<int>& list = world.LaneOccupants(lane.id);
    for (std::size_t p = 0; p < list.size(); ++p) {
      const World::Vehicle& va = world.vehicle(static_cast<std::size_t>(list[p]));
      const double reach = kReachStretch * (HalfDiagonal(va) + max_reach) + kReachMargin;
      for (std::size_t q = p + 1; q < list.size(); ++q) {
        const double ds = world.vehicle(static_cast<std::size_t>(list[q])).pose.s - va.pose.s;
        if (ds > reach) break;
        test(list[p], list[q]);
      }
    }
  }

  // other_lane_id measures the straight box in the road's tangent frame at its centre and names one
  // side only. On a bend the lane curves away from the box, by h^2 kappa / 2 at its ends (h the
  // half length), and a long vehicle at a steep angle can reach past both edges. So every vehicle
  // near an edge is also tested against the lane beyond it; the exact test weeds out the extras.
  for (std::size_t i = 0; i < n; ++i) {
    const World::Vehicle& vi = world.vehicle(i);
    const RoadPose& p = vi.pose;
    if (p.lane_id == 0) continue;
    const double h = 0.5 * vi.shape.length;
    const double half_extent = h * std::abs(std::sin(p.heading_rel)) +
                               0.5 * vi.shape.width * std::abs(std::cos(p.heading_rel));
    // Twice the sagitta: the lane's own curvature exceeds the reference's by 1 / (1 - kappa d).
    const double slack = kEdgeSlack + h * h * std::abs(world.road().reference().CurvatureAt(p.s));
    for (const bool left : {true, false}) {
      const double reach = (left ? p.d_centre : -p.d_centre) + half_extent + slack;
      if (reach <= 0.5 * p.lane_width) continue;
      const std::optional<int> beyond =
          left ? world.road().LeftOf(p.lane_id, p.s) : world.road().RightOf(p.lane_id, p.s);
      if (!beyond || *beyond == p.other_lane_id) continue;
      const double window = kReachStretch * (HalfDiagonal(vi) + max_reach) + kReachMargin;
      for (const int j : world.LaneOccupants(*beyond)) {
        if (j == static_cast<int>(i) ||
            std::abs(world.vehicle(static_cast<std::size_t>(j)).pose.s - p.s) > window) {
          continue;
        }
        test(static_cast<int>(i), j);
      }
    }
  }

  // A vehicle off the lanes is in no lane list (unless it reaches into one): it is tested against
  // every vehicle near it along s, found in a list of all vehicles by s. Usually there is none;
  // past the end of the road there may be many.
  std::vector<int> by_s;
  for (std::size_t i = 0; i < n; ++i) {
    const World::Vehicle& vi = world.vehicle(i);
    if (vi.pose.lane_id != 0) continue;
    const auto s_of = [&world](int j) { return world.vehicle(static_cast<std::size_t>(j)).pose.s; };
    if (by_s.empty()) {
      by_s.resize(n);
      for (std::size_t j = 0; j < n; ++j) by_s[j] = static_cast<int>(j);
      std::sort(by_s.begin(), by_s.end(), [&](int a, int b) { return s_of(a) < s_of(b); });
    }
    const double reach = kReachStretch * (HalfDiagonal(vi) + max_reach) + kReachMargin;
    auto it = std::lower_bound(by_s.begin(), by_s.end(), vi.pose.s - reach,
                               [&](int j, double key) { return s_of(j) < key; });
    for (; it != by_s.end() && s_of(*it) <= vi.pose.s + reach; ++it) {
      if (*it != static_cast<int>(i)) test(static_cast<int>(i), *it);
    }
  }

  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

double TimeToCollision(const World& world, std::size_t i) {
  const World::Vehicle& v = world.vehicles().at(i);
  double ttc = std::numeric_limits<double>::infinity();
  for (const int lane : {v.pose.lane_id, v.pose.other_lane_id}) {
    if (lane == 0) continue;
    const Neighbor lead = world.Leader(i, lane);
    if (!lead.exists()) continue;
    const double closing = v.pose.v_long - lead.speed;
    if (closing <= 0.0) continue;
    // Already overlapping along s: the collision is now, not in the past.
    ttc = std::min(ttc, std::max(lead.gap, 0.0) / closing);
  }
  return ttc;
}

bool AtFault(const World& world, std::size_t a, std::size_t b) {
  const RoadPose& e = world.vehicle(a).pose;
  const RoadPose& o = world.vehicle(b).pose;
  const auto moving_into = [](const RoadPose& self, const RoadPose& other) {
    return (other.d - self.d) * self.v_lat > 0 && std::abs(self.v_lat) > kAtFaultLateralSpeed;
  };
  if (moving_into(e, o)) return true;
  // Ahead in a's path, unless it is the one moving over into a (a cut-in landing on a's front).
  return o.s > e.s && !moving_into(o, e);
}

const std::vector<std::pair<std::int64_t, std::int64_t>>& CollisionTracker::Update(
    const World& world) {
  std::set<std::pair<std::int64_t, std::int64_t>> now;
  for (const auto& [a, b] : FindCollisions(world)) {
    const std::int64_t ia = world.vehicle(static_cast<std::size_t>(a)).id;
    const std::int64_t ib = world.vehicle(static_cast<std::size_t>(b)).id;
    now.insert({std::min(ia, ib), std::max(ia, ib)});
  }
  started_.clear();
  std::set_difference(now.begin(), now.end(), overlapping_.begin(), overlapping_.end(),
                      std::back_inserter(started_));
  overlapping_ = std::move(now);
  return started_;
}

}  // namespace mpdm
