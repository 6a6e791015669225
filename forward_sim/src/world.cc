#include "mpdm/forward_sim/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

// occupants_[0] would be the list of lane 0, which is not a lane ("off the lanes"); it holds every
// vehicle sorted by s instead. Keeping that order between updates is what makes Reindex O(N):
// vehicles barely move relative to each other in one step, so it is re-sorted by insertion sort in
// close to one pass and then dealt out to the lane lists, which come out sorted.
constexpr std::size_t kAllVehicles = 0;

std::string VehicleName(std::int64_t id) { return "vehicle " + std::to_string(id); }

void CheckVehicle(const World::Vehicle& v) {
  if (const std::optional<std::string> problem = StateProblem(v.state, v.shape)) {
    throw std::invalid_argument(VehicleName(v.id) + ": " + *problem);
  }
  try {
    Validate(v.limits);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(VehicleName(v.id) + ": limits." + e.what());
  }
}

// Ordering of the lane lists: by s, ties by index so that the order is a function of the current
// states alone and not of the history of the sort.
bool Before(double s_a, int a, double s_b, int b) { return s_a < s_b || (s_a == s_b && a < b); }

}  // namespace

World::World(const Road* road, std::vector<Vehicle> vehicles)
    : road_(road), vehicles_(std::move(vehicles)) {
  MPDM_CHECK_ARGUMENT(road_ != nullptr, "road", "must not be null");
  MPDM_CHECK_ARGUMENT(vehicles_.size() < static_cast<std::size_t>(std::numeric_limits<int>::max()),
                      "vehicles", "too many vehicles");
  for (const Vehicle& v : vehicles_) CheckVehicle(v);
  std::vector<std::int64_t> ids;
  ids.reserve(vehicles_.size());
  for (const Vehicle& v : vehicles_) ids.push_back(v.id);
  std::sort(ids.begin(), ids.end());
  const auto dup = std::adjacent_find(ids.begin(), ids.end());
  if (dup != ids.end()) {
    throw std::invalid_argument(VehicleName(*dup) + ": the id is used by more than one vehicle");
  }

  int max_lane = 0;
  for (const Lane& lane : road_->lanes()) max_lane = std::max(max_lane, lane.id);
  occupants_.resize(static_cast<std::size_t>(max_lane) + 1);
  std::vector<int>& all = occupants_[kAllVehicles];
  all.reserve(vehicles_.size());
  for (std::size_t i = 0; i < vehicles_.size(); ++i) all.push_back(static_cast<int>(i));
  // A projection without a hint: the default pose's s = 0 says nothing about where a vehicle is.
  for (Vehicle& v : vehicles_) UpdatePose(v, /*fresh=*/true);
  Reindex();
}

int World::IndexOf(std::int64_t id) const {
  for (std::size_t i = 0; i < vehicles_.size(); ++i) {
    if (vehicles_[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

void World::SetStates(const std::vector<VehicleState>& states) {
  if (states.size() != vehicles_.size()) {
    MPDM_CHECK_ARGUMENT(false, "states",
                        "has " + std::to_string(states.size()) + " states for " +
                            std::to_string(vehicles_.size()) + " vehicles");
  }
  // All or nothing: a bad state leaves the world as it was.
  for (std::size_t i = 0; i < states.size(); ++i) {
    if (!IsValidState(states[i], vehicles_[i].shape)) {
      throw std::invalid_argument(VehicleName(vehicles_[i].id) + ": " +
                                  *StateProblem(states[i], vehicles_[i].shape));
    }
  }
  for (std::size_t i = 0; i < states.size(); ++i) vehicles_[i].state = states[i];
  Update();
}

void World::SetState(std::size_t i, const VehicleState& state) {
  if (i >= vehicles_.size()) {
    throw std::out_of_range("vehicle index " + std::to_string(i) + " out of range (" +
                            std::to_string(vehicles_.size()) + " vehicles)");
  }
  // A NaN here would silently scramble the lane order; the check costs a few compares.
  if (!IsValidState(state, vehicles_[i].shape)) {
    throw std::invalid_argument(VehicleName(vehicles_[i].id) + ": " +
                                *StateProblem(state, vehicles_[i].shape));
  }
  vehicles_[i].state = state;
}

void World::Update() {
  for (Vehicle& v : vehicles_) UpdatePose(v, /*fresh=*/false);
  Reindex();
}

void World::Add(Vehicle vehicle) {
  CheckVehicle(vehicle);
  if (IndexOf(vehicle.id) >= 0) {
    throw std::invalid_argument(VehicleName(vehicle.id) +
                                ": the id is used by more than one vehicle");
  }
  MPDM_CHECK_ARGUMENT(
      vehicles_.size() + 1 < static_cast<std::size_t>(std::numeric_limits<int>::max()), "vehicles",
      "too many vehicles");
  UpdatePose(vehicle, /*fresh=*/true);
  occupants_[kAllVehicles].push_back(static_cast<int>(vehicles_.size()));
  vehicles_.push_back(std::move(vehicle));
  // Queries right after Add must not see a lane list without the new vehicle.
  Reindex();
}

void World::Remove(std::size_t i) {
  if (i >= vehicles_.size()) {
    throw std::out_of_range("vehicle index " + std::to_string(i) + " out of range (" +
                            std::to_string(vehicles_.size()) + " vehicles)");
  }
  const int removed = static_cast<int>(i);
  const int last = static_cast<int>(vehicles_.size() - 1);
  if (removed != last) vehicles_[i] = std::move(vehicles_.back());
  vehicles_.pop_back();
  std::vector<int>& all = occupants_[kAllVehicles];
  all.erase(std::find(all.begin(), all.end(), removed));
  for (int& j : all) {
    if (j == last) j = removed;
  }
  // The lane lists hold the old indices until rebuilt; a stale index could be out of range.
  Reindex();
}

void World::UpdatePose(Vehicle& v, bool fresh) const {
  RoadPose& pose = v.pose;
  // Road::FrameOf's steps, spelled out because the footprint below needs the same cos and sin of
  // the relative heading (a second sincos per vehicle-step would cost about 8 % of a world step).
  const Polyline& reference = road_->reference();
  const Eigen::Vector2d xy(v.state.x, v.state.y);
  const FrenetPoint f = fresh ? reference.Project(xy) : reference.Project(xy, pose.s);
  const double rel = WrapAngle(v.state.heading - reference.HeadingAt(f.s));
  const double c = std::cos(rel);
  const double sn = std::sin(rel);
  static_cast<RoadFrame&>(pose) =
      road_->FrameAt(f.s, f.d, v.state.speed * c, v.state.speed * sn, rel);
  const double half_extent = 0.5 * (v.shape.length * std::abs(sn) + v.shape.width * std::abs(c));
  pose.other_lane_id = 0;
  if (pose.lane_id == 0) {
    // Off the lanes (a shoulder, a gore): a lane the footprint reaches into, if any, so that a
    // vehicle half on the shoulder still blocks that lane.
    std::optional<int> reach = road_->LaneAt(pose.s, pose.d - half_extent);
    if (!reach) reach = road_->LaneAt(pose.s, pose.d + half_extent);
    if (reach) pose.other_lane_id = *reach;
    return;
  }
  if (std::abs(pose.d_centre) + half_extent > 0.5 * pose.lane_width) {
    const std::optional<int> side = pose.d_centre >= 0.0 ? road_->LeftOf(pose.lane_id, pose.s)
                                                         : road_->RightOf(pose.lane_id, pose.s);
    if (side) pose.other_lane_id = *side;
  }
}

void World::Reindex() {
  std::vector<int>& all = occupants_[kAllVehicles];
  for (std::size_t k = 1; k < all.size(); ++k) {
    const int j = all[k];
    const double s = vehicles_[static_cast<std::size_t>(j)].pose.s;
    std::size_t m = k;
    while (m > 0) {
      const int prev = all[m - 1];
      if (!Before(s, j, vehicles_[static_cast<std::size_t>(prev)].pose.s, prev)) break;
      all[m] = prev;
      --m;
    }
    all[m] = j;
  }
  // Room for every vehicle in every lane: lane changes then never reallocate in the middle of a
  // run (a copied world has only size(), not capacity(), and reserves once here).
  for (std::size_t lane = 1; lane < occupants_.size(); ++lane) {
    occupants_[lane].clear();
    if (occupants_[lane].capacity() < all.size()) occupants_[lane].reserve(all.size());
  }
  const auto in_range = [this](int lane) {
    return lane > 0 && static_cast<std::size_t>(lane) < occupants_.size();
  };
  for (const int j : all) {
    const RoadPose& pose = vehicles_[static_cast<std::size_t>(j)].pose;
    if (in_range(pose.lane_id)) occupants_[static_cast<std::size_t>(pose.lane_id)].push_back(j);
    if (pose.other_lane_id != pose.lane_id && in_range(pose.other_lane_id)) {
      occupants_[static_cast<std::size_t>(pose.other_lane_id)].push_back(j);
    }
  }
}

const std::vector<int>& World::LaneOccupants(int lane_id) const {
  if (lane_id <= 0 || static_cast<std::size_t>(lane_id) >= occupants_.size()) return empty_;
  return occupants_[static_cast<std::size_t>(lane_id)];
}

Neighbor World::Leader(std::size_t i, int lane_id) const {
  const Vehicle& v = vehicles_.at(i);
  return LeaderAt(lane_id, v.pose.s, 0.5 * v.shape.length, static_cast<int>(i));
}

Neighbor World::Follower(std::size_t i, int lane_id) const {
  const Vehicle& v = vehicles_.at(i);
  return FollowerAt(lane_id, v.pose.s, 0.5 * v.shape.length, static_cast<int>(i));
}

// The key (s, exclude) sits exactly where `exclude` sits in the list when s is its own s, so the
// vehicle itself falls on neither side; an `exclude` elsewhere is skipped explicitly.
Neighbor World::LeaderAt(int lane_id, double s, double half_length, int exclude) const {
  const std::vector<int>& list = LaneOccupants(lane_id);
  auto it = std::upper_bound(list.begin(), list.end(), s, [&](double key, int j) {
    return Before(key, exclude, vehicles_[static_cast<std::size_t>(j)].pose.s, j);
  });
  while (it != list.end() && *it == exclude) ++it;
  Neighbor n;
  if (it == list.end()) return n;
  const Vehicle& lead = vehicles_[static_cast<std::size_t>(*it)];
  n.index = *it;
  n.gap = (lead.pose.s - 0.5 * lead.shape.length) - (s + half_length);
  n.speed = lead.pose.v_long;
  return n;
}

Neighbor World::FollowerAt(int lane_id, double s, double half_length, int exclude) const {
  const std::vector<int>& list = LaneOccupants(lane_id);
  auto it = std::lower_bound(list.begin(), list.end(), s, [&](int j, double key) {
    return Before(vehicles_[static_cast<std::size_t>(j)].pose.s, j, key, exclude);
  });
  while (it != list.begin() && *(it - 1) == exclude) --it;
  Neighbor n;
  if (it == list.begin()) return n;
  const Vehicle& follow = vehicles_[static_cast<std::size_t>(*(it - 1))];
  n.index = *(it - 1);
  n.gap = (s - half_length) - (follow.pose.s + 0.5 * follow.shape.length);
  n.speed = follow.pose.v_long;
  return n;
}

}  // namespace mpdm
