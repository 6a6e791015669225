#pragma once
// The shared scene of a forward simulation: road, vehicles, and the per-lane ordering that makes
// leader / follower queries O(log N). Everything a driver may look at is here, so that all
// drivers act on the same snapshot (closed loop: each reacts to the others' last state).

#include <cstdint>
#include <limits>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/forward_sim/vehicle.h"

namespace mpdm {

// A vehicle's place on the road (the road frame of common/road.h, which the prediction's
// features use too), kept current by World::Update.
struct RoadPose : RoadFrame {
  // A second lane the footprint reaches into (a vehicle astride a dividing line blocks both).
  int other_lane_id = 0;
};

struct Neighbor {
  int index = -1;                                        // into World's vehicles; -1: none
  double gap = std::numeric_limits<double>::infinity();  // bumper to bumper along s, m
  double speed = 0;                                      // its v_long, m/s
  bool exists() const { return index >= 0; }
};

class World {
 public:
  struct Vehicle {
    std::int64_t id = 0;
    VehicleShape shape;
    VehicleLimits limits;
    VehicleState state;
    RoadPose pose;
  };

  // `road` must outlive the world. Preconditions (std::invalid_argument naming the vehicle id):
  // unique ids, finite states, positive sizes, valid limits.
  World(const Road* road, std::vector<Vehicle> vehicles);

  const Road& road() const { return *road_; }
  std::size_t size() const { return vehicles_.size(); }
  const Vehicle& vehicle(std::size_t i) const { return vehicles_[i]; }
  const std::vector<Vehicle>& vehicles() const { return vehicles_; }
  // Index of the vehicle with this id, or -1.
  int IndexOf(std::int64_t id) const;

  // Replaces the states (same order), then refreshes poses and the lane ordering.
  void SetStates(const std::vector<VehicleState>& states);
  void SetState(std::size_t i, const VehicleState& state);  // call Update() after a batch
  void Update();
  void Add(Vehicle vehicle);   // then Update()
  void Remove(std::size_t i);  // swaps the last vehicle into i; then Update()

  // Nearest vehicle ahead of / behind vehicle i in `lane_id` (any lane, not only its own); gap
  // is between facing bumpers, negative when they overlap along s.
  Neighbor Leader(std::size_t i, int lane_id) const;
  Neighbor Follower(std::size_t i, int lane_id) const;
  // The same for a point at `s` (e.g. where a vehicle would be), ignoring vehicle `exclude`.
  Neighbor LeaderAt(int lane_id, double s, double half_length, int exclude) const;
  Neighbor FollowerAt(int lane_id, double s, double half_length, int exclude) const;

  // Vehicles occupying a lane, sorted by s (front to back ordering is by increasing s).
  const std::vector<int>& LaneOccupants(int lane_id) const;

 private:
  // Projects near the last pose, or anywhere on the road when `fresh` (a new vehicle).
  void UpdatePose(Vehicle& v, bool fresh) const;
  void Reindex();

  const Road* road_;
  std::vector<Vehicle> vehicles_;
  std::vector<std::vector<int>> occupants_;  // by lane id: vehicle indices sorted by s
  std::vector<int> empty_;
};

}  // namespace mpdm
