#include "scene_batch.h"

#include <cmath>
#include <limits>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

// SIMP's insertion areas from a target and its neighbours (virtual ones included): own lane
// (front, rear); left (left-front, left), (left, left-rear); right likewise.
void AreaFeatures(const VehicleHistory& target,
                  const std::array<const VehicleHistory*, kNeighbors>& nb, std::span<float> out) {
  static constexpr std::array<std::pair<NeighborSlot, NeighborSlot>, kInsertionAreas> kAreas = {{
      {NeighborSlot::kFront, NeighborSlot::kRear},
      {NeighborSlot::kLeftFront, NeighborSlot::kLeftClosest},
      {NeighborSlot::kLeftClosest, NeighborSlot::kLeftRear},
      {NeighborSlot::kRightFront, NeighborSlot::kRightClosest},
      {NeighborSlot::kRightClosest, NeighborSlot::kRightRear},
  }};
  const ObservedState& me = target.last();
  for (int a = 0; a < kInsertionAreas; ++a) {
    const ObservedState& f = nb[static_cast<std::size_t>(kAreas[a].first)]->last();
    const ObservedState& r = nb[static_cast<std::size_t>(kAreas[a].second)]->last();
    float* o = out.data() + a * kAreaFeatures;
    o[0] = static_cast<float>(f.s - me.s);
    o[1] = static_cast<float>(f.v_long - me.v_long);
    o[2] = static_cast<float>(r.s - me.s);
    o[3] = static_cast<float>(r.v_long - me.v_long);
    // Lateral offset of the area's lane centre from the target.
    o[4] = static_cast<float>((f.d - f.d_centre) - me.d);
    o[5] = static_cast<float>(me.v_long);
    o[6] = static_cast<float>(me.v_lat);
    o[7] = static_cast<float>(me.d_centre / me.lane_width);
  }
}

template <std::size_t N>
void Normalize(float* v, const std::array<float, N>& mean, const std::array<float, N>& sd) {
  for (std::size_t k = 0; k < N; ++k) v[k] = (v[k] - mean[k]) / sd[k];
}

template <std::size_t N>
std::array<std::optional<std::size_t>, N> Keys(const std::array<int, N>& indices) {
  std::array<std::optional<std::size_t>, N> out;
  for (std::size_t k = 0; k < N; ++k) {
    if (indices[k] >= 0) out[k] = static_cast<std::size_t>(indices[k]);
  }
  return out;
}

}  // namespace

std::array<int, kGridSlots> SelectGridOccupants(std::span<const NeighborCandidate> vehicles,
                                                std::size_t target, const Road& road) {
  MPDM_CHECK_ARGUMENT(target < vehicles.size(), "target", "index out of range");
  std::array<int, kGridSlots> grid;
  grid.fill(-1);
  std::array<double, kGridSlots> best;
  best.fill(std::numeric_limits<double>::infinity());
  const NeighborCandidate& c = vehicles[target];
  // 0: no such lane (lane ids start at 1).
  const bool known = road.HasLane(c.lane_id);
  const int left = known ? road.LeftOf(c.lane_id, c.s).value_or(0) : 0;
  const int right = known ? road.RightOf(c.lane_id, c.s).value_or(0) : 0;
  for (std::size_t j = 0; j < vehicles.size(); ++j) {
    if (j == target || !vehicles[j].complete) continue;
    int lane = -1;
    if (vehicles[j].lane_id == c.lane_id) lane = 1;
    if (left != 0 && vehicles[j].lane_id == left) lane = 0;
    if (right != 0 && vehicles[j].lane_id == right) lane = 2;
    if (lane < 0) continue;
    const double ahead = vehicles[j].s - c.s;  // cell 0 is the front-most
    const double u = (kGridCells / 2.0) - ahead / kGridCellLength;
    if (u < 0 || u >= kGridCells) continue;
    const int cell = static_cast<int>(u);
    const double off = std::abs(u - (cell + 0.5));
    const auto g = static_cast<std::size_t>(lane * kGridCells + cell);
    if (off < best[g]) {
      best[g] = off;
      grid[g] = static_cast<int>(j);
    }
  }
  return grid;
}

std::array<bool, kBehaviors> AvailableBehaviors(const Road& road, int lane_id, double s) {
  const bool known = road.HasLane(lane_id);
  return {true, known && road.LeftOf(lane_id, s).has_value(),
          known && road.RightOf(lane_id, s).has_value()};
}

void TargetFeatures(const Road& road, const VehicleHistory& target,
                    const std::array<const VehicleHistory*, kNeighbors>& neighbors, int index,
                    const FeatureNormalization& norm, BehaviorBatch& batch) {
  for (int k = 0; k < kNeighbors; ++k) {
    float* c = batch.connection.row(index * kNeighbors + k).data();
    ConnectionFeatures(target, *neighbors[static_cast<std::size_t>(k)],
                       std::span<float>(c, kConnectionFeatures));
    Normalize(c, norm.connection_mean, norm.connection_std);
  }
  AreaFeatures(target, neighbors,
               std::span<float>(batch.areas.row(index * kInsertionAreas).data(),
                                kInsertionAreas * kAreaFeatures));
  for (int a = 0; a < kInsertionAreas; ++a) {
    Normalize(batch.areas.row(index * kInsertionAreas + a).data(), norm.area_mean, norm.area_std);
  }
  const ObservedState& last = target.last();
  const std::array<bool, kBehaviors> exists = AvailableBehaviors(road, last.lane_id, last.s);
  for (int a = 0; a < kInsertionAreas; ++a) {
    batch.area_valid[static_cast<std::size_t>(index * kInsertionAreas + a)] =
        exists[static_cast<std::size_t>(kAreaBehavior[static_cast<std::size_t>(a)])] ? 1.f : 0.f;
  }
}

void ManeuverRows(std::span<const VehicleHistory> rows, const FeatureNormalization& norm,
                  BehaviorBatch& batch) {
  batch.maneuver.resize(static_cast<Eigen::Index>(rows.size()), kHistoryFrames * kManeuverFeatures);
  for (std::size_t v = 0; v < rows.size(); ++v) {
    float* m = batch.maneuver.row(static_cast<Eigen::Index>(v)).data();
    ManeuverFeatures(rows[v], std::span<float>(m, kHistoryFrames * kManeuverFeatures));
    for (int f = 0; f < kHistoryFrames; ++f) {
      Normalize(m + f * kManeuverFeatures, norm.maneuver_mean, norm.maneuver_std);
    }
  }
}

void BuildSceneBatch(const Road& road, std::span<const VehicleHistory> scene,
                     std::span<const std::size_t> targets, const FeatureNormalization& norm,
                     bool with_grid, BehaviorBatch& batch) {
  std::vector<NeighborCandidate> candidates;
  candidates.reserve(scene.size());
  for (const VehicleHistory& v : scene) {
    MPDM_CHECK_ARGUMENT(v.complete(), "scene", "every history must be complete (padded)");
    candidates.push_back({v.last().s, v.last().lane_id, true});
  }
  SceneBatchBuilder<std::size_t> builder(batch, norm, static_cast<int>(targets.size()), with_grid);
  const auto history_of = [&](std::size_t k) { return scene[k]; };
  for (std::size_t i = 0; i < targets.size(); ++i) {
    const std::size_t t = targets[i];
    MPDM_CHECK_ARGUMENT(t < scene.size(), "targets", "index out of range");
    std::array<std::optional<std::size_t>, kGridSlots> grid{};
    if (with_grid) grid = Keys(SelectGridOccupants(candidates, t, road));
    builder.AddTarget(static_cast<int>(i), road, t, Keys(SelectNeighbors(candidates, t, road)),
                      grid, -1, history_of);
  }
  builder.Finish();
}

}  // namespace mpdm
