#pragma once
// The tensors every behaviour model consumes for a batch of N_a prediction targets. Each distinct
// vehicle of the batch (target, neighbour, grid occupant, virtual vehicle) has one row of
// maneuver features and is encoded once; targets, neighbours and grid cells refer to rows by
// index (the paper's N_a x N_nbr index tensor), so the cost per target does not grow with N_a.
//
// All features are normalised with the dataset's training statistics (FeatureNormalization).

#include <array>
#include <vector>

#include <Eigen/Core>

#include "mpdm/prediction/features.h"

namespace mpdm {

enum class Behavior : int { kLaneKeep = 0, kLeft = 1, kRight = 2 };
inline constexpr int kBehaviors = 3;
const char* ToString(Behavior b);  // "LK", "LCL", "LCR"

// Social-pooling grid of the baselines: 13 longitudinal cells of 15 ft (cell 0 the front-most,
// cell 6 holds the target) x 3 lanes (0 left, 1 own, 2 right); cell index = lane * 13 + cell.
inline constexpr int kGridCells = 13;
inline constexpr int kGridLanes = 3;
inline constexpr double kGridCellLength = 15.0 * 0.3048;  // m

// SIMP's insertion areas: the gap between the own lane's front and rear neighbours, and in each
// adjacent lane the two gaps around its closest vehicle (between its front and it, between it and
// its rear): 5 areas, each described by kAreaFeatures numbers.
inline constexpr int kInsertionAreas = 5;
inline constexpr int kAreaFeatures = 8;
// Which behaviour an insertion area stands for: LK, LCL, LCL, LCR, LCR.
inline constexpr std::array<Behavior, kInsertionAreas> kAreaBehavior = {
    Behavior::kLaneKeep, Behavior::kLeft, Behavior::kLeft, Behavior::kRight, Behavior::kRight};

using RowMatrixF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct BehaviorBatch {
  // V x (kHistoryFrames * kManeuverFeatures): frame-major history of every vehicle of the batch.
  RowMatrixF maneuver;
  // N_a: the row of each target.
  std::vector<int> target_row;
  // N_a x kNeighbors (row-major): the row of each neighbour (virtual ones have rows too).
  std::vector<int> neighbor_row;
  // (N_a * kNeighbors) x kConnectionFeatures.
  RowMatrixF connection;
  // N_a x (kGridLanes * kGridCells): the row of the real vehicle in each cell, -1 empty.
  std::vector<int> grid_row;
  // (N_a * kInsertionAreas) x kAreaFeatures and N_a x kInsertionAreas validity (0 where the
  // lane does not exist: the area cannot be chosen).
  RowMatrixF areas;
  std::vector<float> area_valid;
  // N_a labels (Behavior as int; -1 unknown, e.g. online prediction).
  std::vector<int> label;

  int num_targets() const { return static_cast<int>(target_row.size()); }
  int num_vehicles() const { return static_cast<int>(maneuver.rows()); }
};

}  // namespace mpdm
