#pragma once
// Discretionary lane changes as a discrete choice. At each decision instant a driver keeps its
// lane or moves to an adjacent one; MOBIL (policies/mobil.h) gives each adjacent lane its
// incentive from the IDM accelerations of the driver and of the two followers concerned. The
// choice is a multinomial logit with keeping the lane as the reference (utility 0):
//
//   P(lane k) = exp(z_k) / (1 + sum_j exp(z_j)),
//   z_k = (self_gain_k + p others_gain_k - threshold - (left ? bias_right : -bias_right)) / scale
//
// so that MOBIL's deterministic rule (change when the incentive is positive) is the limit
// scale -> 0, and scale (m/s^2) is how far real drivers stray from it. Written as a linear
// logit z_k = w . x_k in features x_k of the option, the negative log-likelihood is convex in w:
// the fit has one optimum. Candidate models differ in their features (LaneChoiceModel) and are
// compared by their likelihood on data they were not fitted to (CrossValidateLaneChoice).

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace mpdm {

// One adjacent lane the driver could move to at a decision instant, with MOBIL's terms (m/s^2).
struct LaneChoiceOption {
  bool to_left = false;
  double self_gain = 0;    // the driver's acceleration after the change minus now
  double others_gain = 0;  // the same summed over the new and the old follower
};

// One decision instant of one driver.
struct LaneChoiceObservation {
  std::vector<LaneChoiceOption> options;  // the adjacent lanes open to it (at most one per side)
  int chosen = -1;                        // index into options of the lane it moved to; -1 kept
  bool truck = false;
  int group = 0;  // what held-out evaluation leaves out together (e.g. the recording)
};

// How many of `observations` end in a lane change.
std::size_t CountChanges(std::span<const LaneChoiceObservation> observations);

enum class LaneChoiceModel {
  kRate,         // x = (1, side): a constant rate per side, blind to the traffic
  kSelfish,      // x = (self_gain, 1, side): MOBIL with politeness 0
  kMobil,        // x = (self_gain, others_gain, 1, side)
  kMobilTrucks,  // x = (self_gain, others_gain, 1, side, truck): trucks with their own threshold
};
// side = +1 to the left, -1 to the right.

const char* Name(LaneChoiceModel model);
std::vector<double> LaneChoiceFeatures(LaneChoiceModel model, const LaneChoiceOption& option,
                                       bool truck);

// The MOBIL reading of a fitted logit (valid only when the weight of self_gain is positive).
struct MobilChoiceParams {
  double scale = 0;                  // m/s^2: 1 / w_self
  double politeness = 0;             // w_others / w_self
  double threshold = 0;              // m/s^2: -w_1 / w_self
  double bias_right = 0;             // m/s^2: -w_side / w_self
  double truck_threshold_extra = 0;  // m/s^2: -w_truck / w_self (kMobilTrucks)
};

struct LaneChoiceFit {
  LaneChoiceModel model = LaneChoiceModel::kMobil;
  std::vector<double> weights;  // one per feature
  bool has_mobil = false;       // the model has self_gain and its weight is positive
  MobilChoiceParams mobil;
  std::size_t observations = 0, changes = 0;
  double log_likelihood = 0;  // natural log, summed over the observations, at the optimum
  bool converged = false;
};

// Maximum likelihood (Ceres L-BFGS, analytic gradient). Throws std::invalid_argument when fewer
// than 10 observations or fewer than 2 changes are given, or an option holds a non-finite gain.
LaneChoiceFit FitLaneChoice(std::span<const LaneChoiceObservation> observations,
                            LaneChoiceModel model);

// Sum of ln P(what was chosen) under `fit`'s model and weights.
double LaneChoiceLogLikelihood(std::span<const LaneChoiceObservation> observations,
                               const LaneChoiceFit& fit);

struct LaneChoiceComparison {
  LaneChoiceModel model = LaneChoiceModel::kMobil;
  LaneChoiceFit fit;  // on every observation
  // Leave one group out: each group scored by the fit to the others, summed.
  double held_out_log_likelihood = 0;
  std::size_t groups = 0;
  double PerObservation() const {
    return fit.observations > 0 ? held_out_log_likelihood / static_cast<double>(fit.observations)
                                : 0.0;
  }
};

// Fits `model` to all observations and to each leave-one-group-out split. Needs at least two
// groups (std::invalid_argument), each fit's own preconditions.
LaneChoiceComparison CrossValidateLaneChoice(std::span<const LaneChoiceObservation> observations,
                                             LaneChoiceModel model);

}  // namespace mpdm
