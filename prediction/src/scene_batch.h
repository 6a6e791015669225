#pragma once
// Internal to mpdm::prediction: the one place where a BehaviorBatch is assembled from vehicle
// histories, shared by the dataset (BehaviorDataset::Gather, recordings) and the planner's
// predictor (BehaviorPredictor, a live scene), so that a model sees bit-identical features
// offline and online. Everything a sample's features depend on lives here or in features.h:
// neighbour choice (SelectNeighbors), the social-pooling grid, virtual neighbours, connection and
// insertion-area features, lane validity and normalisation.

#include <array>
#include <cstddef>
#include <map>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/prediction/batch.h"
#include "mpdm/prediction/dataset.h"
#include "mpdm/prediction/features.h"

namespace mpdm {

inline constexpr int kGridSlots = kGridLanes * kGridCells;

// The social-pooling grid of target `target` among simultaneous `vehicles`: own lane and the lanes
// either side, 13 cells of 15 ft centred on the target, one vehicle per cell (the one nearest the
// cell's centre); indices into `vehicles`, -1 empty. Like SelectNeighbors, only vehicles with a
// complete history are candidates.
std::array<int, kGridSlots> SelectGridOccupants(std::span<const NeighborCandidate> vehicles,
                                                std::size_t target, const Road& road);

// Which behaviours exist for a vehicle in `lane_id` at s: LK always, LCL (LCR) where
// Road::LeftOf (RightOf) has a lane. None but LK off the lanes (lane 0) or on an unknown lane.
std::array<bool, kBehaviors> AvailableBehaviors(const Road& road, int lane_id, double s);

// Target-level features, normalised, into row `target` of the batch's connection, areas and
// area_valid (sized by the caller): connection features of the 8 pairs, SIMP's insertion areas
// and their validity.
void TargetFeatures(const Road& road, const VehicleHistory& target,
                    const std::array<const VehicleHistory*, kNeighbors>& neighbors, int index,
                    const FeatureNormalization& norm, BehaviorBatch& batch);
// The maneuver features of every row, normalised. Precondition: every row is complete.
void ManeuverRows(std::span<const VehicleHistory> rows, const FeatureNormalization& norm,
                  BehaviorBatch& batch);

// Assembles a batch target by target. Real vehicles are named by a caller's Key (dataset:
// recording, track and frame; scene: index) and get one row each however many targets refer to
// them; every empty neighbour slot gets its own virtual row. Rows are made in the order of first
// use (target, its neighbours by slot, its grid cells), so the same calls give the same batch.
template <typename Key>
class SceneBatchBuilder {
 public:
  // Discards what `batch` held; sizes it for `num_targets` targets.
  SceneBatchBuilder(BehaviorBatch& batch, const FeatureNormalization& norm, int num_targets,
                    bool with_grid)
      : batch_(batch), norm_(norm), with_grid_(with_grid) {
    const auto na = static_cast<std::size_t>(num_targets);
    batch.target_row.assign(na, 0);
    batch.neighbor_row.assign(na * kNeighbors, 0);
    batch.grid_row.assign(na * kGridSlots, -1);
    batch.connection.resize(num_targets * kNeighbors, kConnectionFeatures);
    batch.areas.resize(num_targets * kInsertionAreas, kAreaFeatures);
    batch.area_valid.assign(na * kInsertionAreas, 1.0f);
    batch.label.assign(na, -1);
  }

  // Target number `index` (0-based, < num_targets): `neighbors` by NeighborSlot (nullopt:
  // virtual), `grid` cells (nullopt: empty; ignored without with_grid); `history_of(key)` gives
  // a real vehicle's complete history, called once per distinct key.
  template <typename HistoryOf>
  void AddTarget(int index, const Road& road, const Key& target,
                 const std::array<std::optional<Key>, kNeighbors>& neighbors,
                 const std::array<std::optional<Key>, kGridSlots>& grid, int label,
                 HistoryOf&& history_of) {
    const auto row = [&](const Key& key) {
      const auto [it, added] = row_of_.try_emplace(key, static_cast<int>(rows_.size()));
      if (added) rows_.push_back(history_of(key));
      return it->second;
    };
    const auto i = static_cast<std::size_t>(index);
    const int me = row(target);
    batch_.target_row[i] = me;
    batch_.label[i] = label;
    std::array<int, kNeighbors> nb_row{};
    for (int k = 0; k < kNeighbors; ++k) {
      const auto& key = neighbors[static_cast<std::size_t>(k)];
      if (key) {
        nb_row[static_cast<std::size_t>(k)] = row(*key);
      } else {
        nb_row[static_cast<std::size_t>(k)] = static_cast<int>(rows_.size());
        rows_.push_back(VirtualNeighbor(rows_[static_cast<std::size_t>(me)],
                                        static_cast<NeighborSlot>(k), road));
        virtual_rows_.push_back(nb_row[static_cast<std::size_t>(k)]);
      }
      batch_.neighbor_row[i * kNeighbors + static_cast<std::size_t>(k)] =
          nb_row[static_cast<std::size_t>(k)];
    }
    for (int g = 0; with_grid_ && g < kGridSlots; ++g) {
      const auto& key = grid[static_cast<std::size_t>(g)];
      if (key) batch_.grid_row[i * kGridSlots + static_cast<std::size_t>(g)] = row(*key);
    }
    // Pointers into rows_ only after the last push_back of this target.
    std::array<const VehicleHistory*, kNeighbors> nb{};
    for (int k = 0; k < kNeighbors; ++k) {
      nb[static_cast<std::size_t>(k)] = &rows_[static_cast<std::size_t>(nb_row[k])];
    }
    TargetFeatures(road, rows_[static_cast<std::size_t>(me)], nb, index, norm_, batch_);
    if (norm_.virtual_neighbors == VirtualNeighbors::kMean) {
      for (int k = 0; k < kNeighbors; ++k) {
        if (!neighbors[static_cast<std::size_t>(k)]) {
          batch_.connection.row(index * kNeighbors + k).setZero();
        }
      }
    }
  }

  // Fills the maneuver rows; the batch is complete.
  void Finish() {
    ManeuverRows(rows_, norm_, batch_);
    if (norm_.virtual_neighbors == VirtualNeighbors::kMean) {
      for (const int r : virtual_rows_) batch_.maneuver.row(r).setZero();
    }
  }

 private:
  BehaviorBatch& batch_;
  const FeatureNormalization& norm_;
  bool with_grid_;
  std::map<Key, int> row_of_;
  std::vector<VehicleHistory> rows_;
  std::vector<int> virtual_rows_;
};

// The batch of a live scene: `targets` (indices into `scene`) predicted among all of `scene`,
// which must hold only complete histories (the caller pads short ones). Neighbours and grid
// cells are chosen among the whole scene exactly as the dataset chooses them among the vehicles
// of a frame. Labels are -1.
void BuildSceneBatch(const Road& road, std::span<const VehicleHistory> scene,
                     std::span<const std::size_t> targets, const FeatureNormalization& norm,
                     bool with_grid, BehaviorBatch& batch);

}  // namespace mpdm
