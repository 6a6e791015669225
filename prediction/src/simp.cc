// SIMP: the intention part of Hu, Zhan & Tomizuka's semantic-based intention and motion
// prediction (2018). Every insertion area is scored by one shared network; the behaviour
// likelihoods are the area softmax summed per behaviour (kAreaBehavior). models.h has the sizes.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "mpdm/common/error.h"
#include "mpdm/prediction/models.h"

namespace mpdm {

namespace {

// Added to the score of an area that does not exist (no such lane). Finite rather than -inf, so
// that a lane change towards a lane the road does not know at t (a lane that opens ahead) costs a
// large but finite NLL instead of an infinite loss: its likelihood is about e^-20 of the others'.
constexpr double kMissingAreaOffset = -20.0;

template <typename T>
class Simp final : public BehaviorNet<T> {
 public:
  Simp(const BehaviorNetConfig& c, std::mt19937_64&& rng)
      : BehaviorNet<T>(c),
        area_fc1_(this->params_, "area_fc1", kAreaFeatures, c.area_hidden, nn::Init::kHe, rng),
        area_fc2_(this->params_, "area_fc2", c.area_hidden, c.area_hidden, nn::Init::kHe, rng),
        area_score_(this->params_, "area_score", c.area_hidden, 1, nn::Init::kXavier, rng) {
    MPDM_CHECK_ARGUMENT(c.classes == kBehaviors, "config.classes",
                        "SIMP's areas stand for the " + std::to_string(kBehaviors) +
                            " behaviours, got " + std::to_string(c.classes) + " classes");
  }

  std::string kind() const override { return "simp"; }
  void Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) override;
  void Backward(const nn::Matrix<T>& dlogits) override;
  void set_training(bool training) override {
    training_ = training;
    forward_done_ = false;
    for (nn::Linear<T>* fc : {&area_fc1_, &area_fc2_, &area_score_}) fc->set_training(training);
    relu1_.set_training(training);
    relu2_.set_training(training);
  }

 private:
  bool training_ = true;
  bool forward_done_ = false;
  int targets_ = 0;
  nn::Linear<T> area_fc1_, area_fc2_, area_score_;
  nn::Relu<T> relu1_, relu2_;
  nn::Matrix<T> x_, a1_, a2_, score_, g1_, g2_, gscore_;
  nn::Matrix<T> weight_;  // targets x areas: each area's share of its behaviour's likelihood
};

template <typename T>
void Simp<T>::Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) {
  const BehaviorNetConfig& c = this->config();
  const Eigen::Index rows = Eigen::Index{batch.num_targets()} * kInsertionAreas;
  MPDM_CHECK_ARGUMENT(
      batch.areas.rows() == rows && batch.areas.cols() == kAreaFeatures, "batch.areas",
      "is " + std::to_string(batch.areas.rows()) + " x " + std::to_string(batch.areas.cols()) +
          ", expected " + std::to_string(rows) + " x " + std::to_string(kAreaFeatures));
  MPDM_CHECK_ARGUMENT(
      static_cast<Eigen::Index>(batch.area_valid.size()) == rows, "batch.area_valid",
      std::to_string(batch.area_valid.size()) + " entries, expected " + std::to_string(rows));
  if (!this->BeginForward(batch, /*with_neighbors=*/false, logits, &targets_, &forward_done_))
    return;
  // All areas of all targets through the shared network in one pass.
  x_ = batch.areas.template cast<T>();
  area_fc1_.Forward(x_, a1_);
  relu1_.Forward(a1_, a1_);
  area_fc2_.Forward(a1_, a2_);
  relu2_.Forward(a2_, a2_);
  area_score_.Forward(a2_, score_);  // rows x 1, row a * areas + k

  // logit_b = log sum_{k of b} exp(s_k + m_k): softmax of the logits is the per-behaviour sum of
  // the area softmax, whose normaliser cancels.
  logits.resize(targets_, c.classes);
  weight_.resize(targets_, kInsertionAreas);
  for (int a = 0; a < targets_; ++a) {
    std::array<T, kInsertionAreas> s{};
    for (int k = 0; k < kInsertionAreas; ++k) {
      const std::size_t i = static_cast<std::size_t>(a * kInsertionAreas + k);
      s[k] = score_(static_cast<Eigen::Index>(i), 0) +
             (batch.area_valid[i] > 0 ? T(0) : static_cast<T>(kMissingAreaOffset));
    }
    for (int b = 0; b < kBehaviors; ++b) {
      T max = -std::numeric_limits<T>::infinity();
      for (int k = 0; k < kInsertionAreas; ++k)
        if (static_cast<int>(kAreaBehavior[k]) == b) max = std::max(max, s[k]);
      T sum = 0;
      for (int k = 0; k < kInsertionAreas; ++k)
        if (static_cast<int>(kAreaBehavior[k]) == b) sum += std::exp(s[k] - max);
      logits(a, b) = max + std::log(sum);
    }
    for (int k = 0; k < kInsertionAreas; ++k)
      weight_(a, k) = std::exp(s[k] - logits(a, static_cast<int>(kAreaBehavior[k])));
  }
  forward_done_ = training_;
}

template <typename T>
void Simp<T>::Backward(const nn::Matrix<T>& dlogits) {
  this->CheckBackward(dlogits, targets_, training_, &forward_done_);
  if (targets_ == 0) return;
  // d logit_b / d s_k = the area's share of its behaviour (weight_), 0 for other behaviours.
  gscore_.resize(Eigen::Index{targets_} * kInsertionAreas, 1);
  for (int a = 0; a < targets_; ++a)
    for (int k = 0; k < kInsertionAreas; ++k)
      gscore_(a * kInsertionAreas + k, 0) =
          dlogits(a, static_cast<int>(kAreaBehavior[k])) * weight_(a, k);
  area_score_.Backward(gscore_, &g2_);
  relu2_.Backward(g2_, g2_);
  area_fc2_.Backward(g2_, &g1_);
  relu1_.Backward(g1_, g1_);
  area_fc1_.Backward(g1_, nullptr);
}

}  // namespace

template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeSimp(const BehaviorNetConfig& config, std::uint64_t seed) {
  return std::make_unique<Simp<T>>(config, std::mt19937_64(seed));
}

template std::unique_ptr<BehaviorNet<float>> MakeSimp<float>(const BehaviorNetConfig&,
                                                             std::uint64_t);
template std::unique_ptr<BehaviorNet<double>> MakeSimp<double>(const BehaviorNetConfig&,
                                                               std::uint64_t);

}  // namespace mpdm
