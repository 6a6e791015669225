#pragma once
// The one interface through which the planner (and the DDS planner node) asks for behaviour
// likelihoods: a scene of tracked vehicles with their recent history on a road in, P(LK), P(LCL),
// P(LCR) for every vehicle out. Implementations: any trained behaviour network (VBIN, VLSTM and
// the baselines, one class for all, Apollo-style "one evaluator per model" through the model
// file) and a constant-velocity lane-keep predictor that needs no model.
//
// Short histories (the rule, the same for every implementation):
//   - at least kMinHistoryFrames states: the missing older frames are filled by running the
//     oldest observed state backwards at its own velocity (constant-velocity back-extrapolation),
//     and the model sees a full 2 s history; the result is flagged kPadded;
//   - fewer than kMinHistoryFrames (a vehicle just appeared) or a vehicle off the lanes: the
//     lane-keep prior (kPriorLaneKeep on LK, the rest split over the lane changes that exist),
//     flagged kPrior. Such vehicles still serve as neighbours of others (padded) when they have
//     at least one state.
//
//   Consequence for neighbours: the dataset only takes vehicles observed for the whole 2 s as
//   neighbours (features.h); online a vehicle seen for a shorter time is a padded real neighbour
//   rather than a virtual one 100 m away, because the planner must not be told that the gap a
//   vehicle just appeared in is empty. For vehicles with full histories the features are exactly
//   the dataset's (the batch is built by the code BehaviorDataset::Gather uses).
//
// Lanes that do not exist: the probability of a lane change towards a lane that Road::LeftOf /
// RightOf does not give at the vehicle's position is set to zero and the others are rescaled to
// sum 1 (nothing in a network's softmax keeps mass off them; the planner must never sample such a
// change).
// A vehicle on a lane that is not a main lane (ramp, auxiliary) still gets the network's
// prediction, although the dataset has no such targets (the network extrapolates there).
//
// Preconditions (std::invalid_argument naming the vehicle): unique ids, non-empty histories,
// finite states, lane ids 0 or lanes of the road. The scene is simultaneous: every history's
// last state is "now", one state per 0.1 s.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mpdm/common/road.h"
#include "mpdm/prediction/features.h"

namespace mpdm {

struct BehaviorModel;

inline constexpr int kMinHistoryFrames = 5;     // 0.5 s at 10 Hz
inline constexpr double kPriorLaneKeep = 0.90;  // P(LK) given no usable history

enum class LikelihoodSource : std::uint8_t { kModel = 0, kPadded = 1, kPrior = 2 };
const char* ToString(LikelihoodSource source);  // "model", "padded", "prior"

struct BehaviorLikelihood {
  std::int64_t id = 0;
  // P(LK), P(LCL), P(LCR) (index by Behavior); non-negative, sum 1, zero for a lane change
  // towards a lane that does not exist.
  std::array<double, 3> p{1.0, 0.0, 0.0};
  LikelihoodSource source = LikelihoodSource::kModel;
};

class BehaviorPredictor {
 public:
  virtual ~BehaviorPredictor() = default;
  // "vbin", "vlstm", ..., "cv".
  virtual std::string name() const = 0;
  // One likelihood per vehicle of `vehicles`, in the same order. Thread-compatible: concurrent
  // calls on one predictor are not allowed (implementations keep scratch buffers).
  virtual std::vector<BehaviorLikelihood> Predict(const Road& road,
                                                  std::span<const VehicleHistory> vehicles) = 0;
};

// A trained behaviour network (any kind MakeBehaviorNet knows) with its normalisation and
// temperature: softmax(logits / T), exactly the probabilities `mpdm eval` (PredictSamples)
// scores. Throws std::invalid_argument for a model without network or with a bad temperature.
std::unique_ptr<BehaviorPredictor> MakeNetworkPredictor(BehaviorModel model);

// Lateral constant-velocity extrapolation: a vehicle whose centre, moved at its current lateral
// velocity for `horizon_s`, crosses into the left (right) lane gets `confidence` on LCL (LCR),
// otherwise `confidence` on LK; the rest is split over the other behaviours that exist (a drift
// towards a lane that does not exist counts as LK). Throws std::invalid_argument unless
// horizon_s > 0 and 0 < confidence <= 1.
struct ConstantVelocityOptions {
  double horizon_s = 3.0;
  double confidence = 0.9;
};
std::unique_ptr<BehaviorPredictor> MakeConstantVelocityPredictor(
    ConstantVelocityOptions options = {});

// "cv" -> the constant-velocity predictor; anything else is a model file (LoadBehaviorModel:
// FileError naming the file when it is missing, corrupt or mismatched).
std::unique_ptr<BehaviorPredictor> LoadBehaviorPredictor(const std::string& name_or_path);

}  // namespace mpdm
