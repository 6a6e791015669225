#include "mpdm/prediction/behavior_predictor.h"

#include <cmath>
#include <stdexcept>
#include <unordered_set>
#include <utility>

#include "mpdm/common/error.h"
#include "mpdm/common/units.h"
#include "mpdm/prediction/training.h"
#include "scene_batch.h"

namespace mpdm {
namespace {

bool Finite(const ObservedState& o) {
  return std::isfinite(o.s) && std::isfinite(o.d) && std::isfinite(o.v_long) &&
         std::isfinite(o.v_lat) && std::isfinite(o.heading_rel) && std::isfinite(o.d_centre) &&
         std::isfinite(o.lane_width);
}

// The preconditions of BehaviorPredictor::Predict, each failure naming the vehicle.
void CheckScene(const Road& road, std::span<const VehicleHistory> vehicles) {
  std::unordered_set<std::int64_t> seen;
  for (const VehicleHistory& v : vehicles) {
    const auto fail = [&v](const std::string& reason) {
      ThrowInvalidArgument("vehicles", "vehicle " + std::to_string(v.id) + " " + reason);
    };
    if (!seen.insert(v.id).second) fail("appears more than once in the scene");
    if (v.states.empty()) fail("has no states");
    for (std::size_t k = 0; k < v.states.size(); ++k) {
      const ObservedState& o = v.states[k];
      if (!Finite(o)) {
        fail("has a non-finite state " + std::to_string(k) + " (of " +
             std::to_string(v.states.size()) + ")");
      }
      if (o.lane_id != 0 && !road.HasLane(o.lane_id)) {
        fail("is on lane " + std::to_string(o.lane_id) + ", which road '" + road.location() +
             "' does not have");
      }
    }
  }
}

// The short-history rule (behavior_predictor.h).
LikelihoodSource SourceOf(const VehicleHistory& v) {
  if (v.states.size() < static_cast<std::size_t>(kMinHistoryFrames) || v.last().lane_id == 0) {
    return LikelihoodSource::kPrior;
  }
  return v.complete() ? LikelihoodSource::kModel : LikelihoodSource::kPadded;
}

// A full history: the oldest observed state run backwards at its own velocity for the missing
// frames (a vehicle seen 1 s looks to the model like one that drove steadily for the second
// before; the alternative, a virtual or absent vehicle, would hide a real one).
VehicleHistory Padded(const Road& road, const VehicleHistory& v) {
  if (v.complete()) return v;
  VehicleHistory out;
  out.id = v.id;
  out.length = v.length;
  const ObservedState& o = v.states.front();
  const int missing = kHistoryFrames - static_cast<int>(v.states.size());
  out.states.reserve(kHistoryFrames);
  for (int k = missing; k >= 1; --k) {
    const double dt = -kFrameSeconds * k;
    out.states.push_back(
        Observe(road, o.s + o.v_long * dt, o.d + o.v_lat * dt, o.v_long, o.v_lat, o.heading_rel));
  }
  out.states.insert(out.states.end(), v.states.begin(), v.states.end());
  return out;
}

// `confidence` on `behavior` (LK if it does not exist), the rest split evenly over the other
// existing behaviours (all on `behavior` when there is none).
std::array<double, kBehaviors> Concentrate(const std::array<bool, kBehaviors>& exists,
                                           Behavior behavior, double confidence) {
  auto b = static_cast<std::size_t>(behavior);
  if (!exists[b]) b = static_cast<std::size_t>(Behavior::kLaneKeep);
  int others = 0;
  for (std::size_t k = 0; k < kBehaviors; ++k) others += (k != b && exists[k]) ? 1 : 0;
  std::array<double, kBehaviors> p{};
  p[b] = others == 0 ? 1.0 : confidence;
  for (std::size_t k = 0; k < kBehaviors; ++k) {
    if (k != b && exists[k]) p[k] = (1.0 - confidence) / others;
  }
  return p;
}

std::array<bool, kBehaviors> ExistingBehaviors(const Road& road, const VehicleHistory& v) {
  return AvailableBehaviors(road, v.last().lane_id, v.last().s);
}

BehaviorLikelihood Prior(const Road& road, const VehicleHistory& v) {
  return {v.id, Concentrate(ExistingBehaviors(road, v), Behavior::kLaneKeep, kPriorLaneKeep),
          LikelihoodSource::kPrior};
}

class NetworkPredictor final : public BehaviorPredictor {
 public:
  explicit NetworkPredictor(BehaviorModel model) : model_(std::move(model)) {
    MPDM_CHECK_ARGUMENT(model_.net != nullptr, "model", "has no network");
    MPDM_CHECK_ARGUMENT(model_.temperature > 0 && std::isfinite(model_.temperature),
                        "model.temperature", "must be positive and finite");
    model_.net->set_training(false);
  }

  std::string name() const override { return model_.net->kind(); }

  std::vector<BehaviorLikelihood> Predict(const Road& road,
                                          std::span<const VehicleHistory> vehicles) override {
    CheckScene(road, vehicles);
    std::vector<BehaviorLikelihood> out(vehicles.size());
    scene_.clear();
    targets_.clear();
    for (std::size_t i = 0; i < vehicles.size(); ++i) {
      const VehicleHistory& v = vehicles[i];
      scene_.push_back(Padded(road, v));
      const LikelihoodSource source = SourceOf(v);
      if (source == LikelihoodSource::kPrior) {
        out[i] = Prior(road, v);
      } else {
        out[i].id = v.id;
        out[i].source = source;
        targets_.push_back(i);
      }
    }
    if (targets_.empty()) return out;
    BuildSceneBatch(road, scene_, targets_, model_.normalization, model_.net->needs_grid(), batch_);
    // PredictSamples' path, so that the planner gets the probabilities `mpdm eval` scores.
    PredictProbabilities(model_, batch_, logits_, probs_);
    for (std::size_t k = 0; k < targets_.size(); ++k) {
      const std::size_t i = targets_[k];
      const std::array<bool, kBehaviors> exists = ExistingBehaviors(road, vehicles[i]);
      double sum = 0;
      for (std::size_t b = 0; b < kBehaviors; ++b) {
        const double p = exists[b] ? probs_(static_cast<Eigen::Index>(k), static_cast<int>(b)) : 0;
        out[i].p[b] = p;
        sum += p;
      }
      if (sum > 0) {
        for (double& p : out[i].p) p /= sum;
      } else {  // all of the (float) mass on missing lanes: P(LK) underflowed
        out[i].p = {1.0, 0.0, 0.0};
      }
    }
    return out;
  }

 private:
  BehaviorModel model_;
  // Scratch, reused between calls.
  std::vector<VehicleHistory> scene_;
  std::vector<std::size_t> targets_;
  BehaviorBatch batch_;
  nn::Matrix<float> logits_, probs_;
};

class ConstantVelocityPredictor final : public BehaviorPredictor {
 public:
  explicit ConstantVelocityPredictor(const ConstantVelocityOptions& options) : options_(options) {
    CheckPositive(options.horizon_s, "options.horizon_s");
    MPDM_CHECK_ARGUMENT(options.confidence > 0 && options.confidence <= 1, "options.confidence",
                        "must be in (0, 1]");
  }

  std::string name() const override { return "cv"; }

  std::vector<BehaviorLikelihood> Predict(const Road& road,
                                          std::span<const VehicleHistory> vehicles) override {
    CheckScene(road, vehicles);
    std::vector<BehaviorLikelihood> out;
    out.reserve(vehicles.size());
    for (const VehicleHistory& v : vehicles) {
      const LikelihoodSource source = SourceOf(v);
      if (source == LikelihoodSource::kPrior) {
        out.push_back(Prior(road, v));
        continue;
      }
      const ObservedState& x = v.last();
      const double d = x.d + x.v_lat * options_.horizon_s;
      Behavior b = Behavior::kLaneKeep;
      if (const std::optional<int> left = road.LeftOf(x.lane_id, x.s)) {
        if (d > road.DividingOffset(*left, x.lane_id, x.s)) b = Behavior::kLeft;
      }
      if (const std::optional<int> right = road.RightOf(x.lane_id, x.s)) {
        if (d < road.DividingOffset(x.lane_id, *right, x.s)) b = Behavior::kRight;
      }
      out.push_back(
          {v.id, Concentrate(ExistingBehaviors(road, v), b, options_.confidence), source});
    }
    return out;
  }

 private:
  ConstantVelocityOptions options_;
};

}  // namespace

const char* ToString(LikelihoodSource source) {
  switch (source) {
    case LikelihoodSource::kModel:
      return "model";
    case LikelihoodSource::kPadded:
      return "padded";
    case LikelihoodSource::kPrior:
      return "prior";
  }
  return "?";
}

std::unique_ptr<BehaviorPredictor> MakeNetworkPredictor(BehaviorModel model) {
  return std::make_unique<NetworkPredictor>(std::move(model));
}

std::unique_ptr<BehaviorPredictor> MakeConstantVelocityPredictor(ConstantVelocityOptions options) {
  return std::make_unique<ConstantVelocityPredictor>(options);
}

std::unique_ptr<BehaviorPredictor> LoadBehaviorPredictor(const std::string& name_or_path) {
  if (name_or_path == "cv") return MakeConstantVelocityPredictor();
  return MakeNetworkPredictor(LoadBehaviorModel(name_or_path));
}

}  // namespace mpdm
