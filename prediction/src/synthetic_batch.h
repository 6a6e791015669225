#pragma once
// A synthetic batch with the shape of the planner's scenes, for the inference benchmarks and the
// libtorch equivalence test: N_a targets and 2 N_a other vehicle rows, every feature uniform in
// [-1, 1). Each target's 8 neighbours are the 4 nearest other targets (+1, -1, +2, -2 along the
// road) and 4 of the non-target rows near it, so rows are shared by several targets as in real
// traffic. Labels cycle through the behaviours (0, 1, 2, 0, ...) for training steps.

#include <cstdint>
#include <random>

#include "mpdm/prediction/batch.h"
#include "mpdm/prediction/nn.h"

namespace mpdm {

inline BehaviorBatch SyntheticBehaviorBatch(int targets, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&] { return static_cast<float>(nn::UniformDraw(rng, -1, 1)); };
  const int others = 2 * targets, vehicles = targets + others;
  BehaviorBatch b;
  b.maneuver.resize(vehicles, kHistoryFrames * kManeuverFeatures);
  for (Eigen::Index i = 0; i < b.maneuver.size(); ++i) b.maneuver.data()[i] = uniform();
  for (int a = 0; a < targets; ++a) {
    b.target_row.push_back(a);
    for (int j = 0; j < kNeighbors; ++j) {
      int row;
      if (j < 4 && targets > 1) {
        const int offset = (j / 2 + 1) * (j % 2 == 0 ? 1 : -1);  // +1, -1, +2, -2
        row = ((a + offset) % targets + targets) % targets;
        if (row == a) row = targets + (2 * a) % others;
      } else {
        row = targets + (2 * a + j) % others;
      }
      b.neighbor_row.push_back(row);
    }
    b.label.push_back(a % kBehaviors);
  }
  b.connection.resize(Eigen::Index{targets} * kNeighbors, kConnectionFeatures);
  for (Eigen::Index i = 0; i < b.connection.size(); ++i) b.connection.data()[i] = uniform();
  return b;
}

}  // namespace mpdm
