#include "mpdm/prediction/features.h"

#include <cmath>
#include <limits>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

// Lane id of the neighbour lane on a side; nullopt at the road edge.
std::optional<int> SideLane(const Road& road, int lane, double s, bool left) {
  if (lane == 0 || !road.HasLane(lane)) return std::nullopt;
  return left ? road.LeftOf(lane, s) : road.RightOf(lane, s);
}

bool IsLeft(NeighborSlot slot) {
  return slot == NeighborSlot::kLeftClosest || slot == NeighborSlot::kLeftFront ||
         slot == NeighborSlot::kLeftRear;
}
bool IsRight(NeighborSlot slot) {
  return slot == NeighborSlot::kRightClosest || slot == NeighborSlot::kRightFront ||
         slot == NeighborSlot::kRightRear;
}
bool IsBehind(NeighborSlot slot) {
  return slot == NeighborSlot::kRear || slot == NeighborSlot::kLeftRear ||
         slot == NeighborSlot::kRightRear;
}

}  // namespace

const char* ToString(NeighborSlot slot) {
  switch (slot) {
    case NeighborSlot::kFront:
      return "front";
    case NeighborSlot::kRear:
      return "rear";
    case NeighborSlot::kLeftClosest:
      return "left";
    case NeighborSlot::kLeftFront:
      return "left-front";
    case NeighborSlot::kLeftRear:
      return "left-rear";
    case NeighborSlot::kRightClosest:
      return "right";
    case NeighborSlot::kRightFront:
      return "right-front";
    case NeighborSlot::kRightRear:
      return "right-rear";
  }
  return "?";
}

std::array<int, kNeighbors> SelectNeighbors(std::span<const VehicleHistory> vehicles,
                                            std::size_t target, const Road& road) {
  std::vector<NeighborCandidate> candidates;
  candidates.reserve(vehicles.size());
  for (const VehicleHistory& v : vehicles) {
    MPDM_CHECK_ARGUMENT(!v.states.empty(), "vehicles", "a history without states");
    candidates.push_back({v.last().s, v.last().lane_id, v.complete()});
  }
  return SelectNeighbors(candidates, target, road);
}

std::array<int, kNeighbors> SelectNeighbors(std::span<const NeighborCandidate> vehicles,
                                            std::size_t target, const Road& road) {
  std::array<int, kNeighbors> out;
  out.fill(-1);
  MPDM_CHECK_ARGUMENT(target < vehicles.size(), "target", "index out of range");
  const NeighborCandidate& me = vehicles[target];
  // Nearest candidate in `lane` strictly ahead of (or, when !ahead, behind) position s; a vehicle
  // level with s counts as ahead. `exclude` is skipped.
  const auto nearest = [&](int lane, double s, bool ahead, int exclude) {
    int best = -1;
    double best_gap = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < vehicles.size(); ++j) {
      if (j == target || static_cast<int>(j) == exclude || !vehicles[j].complete) continue;
      const NeighborCandidate& o = vehicles[j];
      if (o.lane_id != lane) continue;
      const double gap = o.s - s;
      if (ahead ? gap < 0 : gap >= 0) continue;
      if (std::abs(gap) < best_gap) {
        best_gap = std::abs(gap);
        best = static_cast<int>(j);
      }
    }
    return best;
  };
  if (me.lane_id == 0) return out;
  out[static_cast<int>(NeighborSlot::kFront)] = nearest(me.lane_id, me.s, true, -1);
  out[static_cast<int>(NeighborSlot::kRear)] = nearest(me.lane_id, me.s, false, -1);
  for (const bool left : {true, false}) {
    const std::optional<int> lane = SideLane(road, me.lane_id, me.s, left);
    if (!lane) continue;
    // Closest: the nearer of the nearest ahead and the nearest behind (ahead on a tie).
    const int ahead = nearest(*lane, me.s, true, -1);
    const int behind = nearest(*lane, me.s, false, -1);
    int closest = ahead;
    if (behind >= 0 &&
        (ahead < 0 || std::abs(vehicles[static_cast<std::size_t>(behind)].s - me.s) <
                          std::abs(vehicles[static_cast<std::size_t>(ahead)].s - me.s))) {
      closest = behind;
    }
    if (closest < 0) continue;
    const double cs = vehicles[static_cast<std::size_t>(closest)].s;
    const auto slot = [left](NeighborSlot l, NeighborSlot r) {
      return static_cast<int>(left ? l : r);
    };
    out[slot(NeighborSlot::kLeftClosest, NeighborSlot::kRightClosest)] = closest;
    out[slot(NeighborSlot::kLeftFront, NeighborSlot::kRightFront)] =
        nearest(*lane, cs, true, closest);
    out[slot(NeighborSlot::kLeftRear, NeighborSlot::kRightRear)] =
        nearest(*lane, cs, false, closest);
  }
  return out;
}

VehicleHistory VirtualNeighbor(const VehicleHistory& target, NeighborSlot slot, const Road& road) {
  MPDM_CHECK_ARGUMENT(!target.states.empty(), "target", "has no states");
  const ObservedState& me = target.last();
  const bool left = IsLeft(slot), right = IsRight(slot);
  // The lane the virtual vehicle stands for, fixed at the prediction time (0: none on the road).
  int lane = me.lane_id;
  int side = 0;  // lanes to the left (+1) or right (-1) where the lane is missing
  if (left || right) {
    lane = SideLane(road, me.lane_id, me.s, left).value_or(0);
    if (lane == 0) side = left ? 1 : -1;
  }
  if (lane != 0 && !road.HasLane(lane)) lane = 0;
  const double offset = IsBehind(slot) ? -kVirtualDistance : kVirtualDistance;
  VehicleHistory v;
  v.id = -1 - static_cast<int>(slot);
  v.length = target.length;
  v.states.reserve(target.states.size());
  for (const ObservedState& t : target.states) {
    ObservedState o;
    o.s = t.s + offset;
    o.v_long = t.v_long;
    if (lane != 0) {
      const Lane& l = road.lane(lane);
      o.d = l.centre_offset(o.s);
      o.lane_width = l.width(o.s);
      o.lane_id = lane;
    } else {
      // Where the missing lane would be: one lane width beside the target's lane centre.
      const double centre = t.d - t.d_centre;
      o.d = centre + side * t.lane_width;
      o.lane_width = t.lane_width;
    }
    v.states.push_back(o);
  }
  return v;
}

void ManeuverFeatures(const VehicleHistory& history, std::span<float> out) {
  MPDM_CHECK_ARGUMENT(history.complete(), "history", "needs kHistoryFrames states");
  MPDM_CHECK_ARGUMENT(out.size() == static_cast<std::size_t>(kHistoryFrames * kManeuverFeatures),
                      "out", "must hold kHistoryFrames * kManeuverFeatures values");
  const std::size_t first = history.states.size() - kHistoryFrames;
  const ObservedState& last = history.last();
  for (int k = 0; k < kHistoryFrames; ++k) {
    const ObservedState& o = history.states[first + static_cast<std::size_t>(k)];
    float* f = out.data() + k * kManeuverFeatures;
    f[0] = static_cast<float>(o.d - last.d);               // x_lat, positive left
    f[1] = static_cast<float>(o.s - last.s);               // x_long
    f[2] = static_cast<float>(o.d_centre / o.lane_width);  // d_lat_clc
    f[3] = static_cast<float>(o.v_long);
    f[4] = static_cast<float>(o.v_lat);
    f[5] = static_cast<float>(o.heading_rel);  // theta
  }
}

void ConnectionFeatures(const VehicleHistory& target, const VehicleHistory& neighbor,
                        std::span<float> out) {
  MPDM_CHECK_ARGUMENT(out.size() == static_cast<std::size_t>(kConnectionFeatures), "out",
                      "must hold kConnectionFeatures values");
  const ObservedState& i = target.last();
  const ObservedState& j = neighbor.last();
  out[0] = static_cast<float>(j.s - i.s);
  out[1] = static_cast<float>(j.d - i.d);
  out[2] = static_cast<float>(i.v_long);
  out[3] = static_cast<float>(i.v_lat);
  out[4] = static_cast<float>(j.v_long);
  out[5] = static_cast<float>(j.v_lat);
}

}  // namespace mpdm
