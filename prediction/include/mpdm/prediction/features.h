#pragma once
// Per-vehicle inputs of the behaviour models, exactly as ../shared/docs/behavior-evaluation.md
// fixes them (the paper's Table I):
//   local maneuver features (6 per vehicle and frame): x_lat, x_long, d_lat_clc, v_long, v_lat,
//     theta; x_lat and x_long of the last frame are subtracted from the whole history;
//   connection features (6 per target-neighbour pair, at the last frame): relative longitudinal
//     and lateral distance (neighbour minus target), v_long and v_lat of the target, v_long and
//     v_lat of the neighbour;
//   neighbours (8, chosen at the last frame): front and rear in the target's lane; in the left and
//     in the right lane the vehicle longitudinally closest to the target and the vehicles
//     immediately ahead of and behind it. A missing one is a virtual vehicle.
//
// The same code serves the dataset (recordings) and the planner (tracked vehicles), so a model
// sees identical features offline and online.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "mpdm/common/road.h"

namespace mpdm {

inline constexpr int kHistoryFrames = 20;  // t-19 .. t, 2 s at 10 Hz
inline constexpr int kManeuverFeatures = 6;
inline constexpr int kConnectionFeatures = 6;
inline constexpr int kNeighbors = 8;
inline constexpr double kVirtualDistance = 100.0;  // m, where a missing neighbour stands

enum class NeighborSlot : int {
  kFront,
  kRear,
  kLeftClosest,
  kLeftFront,
  kLeftRear,
  kRightClosest,
  kRightFront,
  kRightRear
};
const char* ToString(NeighborSlot slot);

// One observed frame of a vehicle in road coordinates (smoothed), the unit every feature is
// computed from: the road frame of common/road.h, the same the simulation's poses are.
using ObservedState = RoadFrame;

// road.FrameAt: the lane-relative fields (lane_id, d_centre, lane_width) of a state from s and d.
inline ObservedState Observe(const Road& road, double s, double d, double v_long, double v_lat,
                             double heading_rel) {
  return road.FrameAt(s, d, v_long, v_lat, heading_rel);
}

// A vehicle's recent history, oldest first, one state per 0.1 s, the last at the prediction time.
struct VehicleHistory {
  std::int64_t id = 0;
  double length = 4.5;
  std::vector<ObservedState> states;

  const ObservedState& last() const { return states.back(); }
  bool complete() const { return states.size() >= static_cast<std::size_t>(kHistoryFrames); }
};

// What neighbour selection needs of a vehicle at the prediction time.
struct NeighborCandidate {
  double s = 0;
  int lane_id = 0;
  bool complete = false;  // observed over the whole history
};

// Neighbour choice for target `target` among `vehicles` (simultaneous): indices into `vehicles`,
// -1 where the slot is empty (virtual). Only vehicles with a complete history are candidates (a
// model cannot encode what it has not observed for 2 s). Ties in distance go to the vehicle
// ahead, then to the lower index.
std::array<int, kNeighbors> SelectNeighbors(std::span<const NeighborCandidate> vehicles,
                                            std::size_t target, const Road& road);
std::array<int, kNeighbors> SelectNeighbors(std::span<const VehicleHistory> vehicles,
                                            std::size_t target, const Road& road);

// The virtual vehicle for an empty slot: the target's longitudinal motion shifted by 100 m in the
// slot's own direction (front, closest and ahead-of-closest +100 m; rear and behind-closest
// -100 m), zero lateral velocity, at the centre of the lane it stands for (a missing lane: where
// it would be, one lane width over).
VehicleHistory VirtualNeighbor(const VehicleHistory& target, NeighborSlot slot, const Road& road);

// kHistoryFrames x kManeuverFeatures, row-major, of the last kHistoryFrames states.
// Precondition: history.complete().
void ManeuverFeatures(const VehicleHistory& history, std::span<float> out);
// kConnectionFeatures of the pair at the last frame.
void ConnectionFeatures(const VehicleHistory& target, const VehicleHistory& neighbor,
                        std::span<float> out);

}  // namespace mpdm
