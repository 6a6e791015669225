// VLSTM: the paper's ablation of VBIN without the interaction network. The same GRU encoder,
// over the targets' own histories only, and the decoder on [h_i]: fc4 r->decoder_hidden, ReLU,
// fc5 decoder_hidden->classes (48 -> 48 -> 3 with the default config).

#include <random>
#include <stdexcept>
#include <type_traits>

#include "mpdm/common/error.h"
#include "mpdm/prediction/models.h"

namespace mpdm {

namespace {

using Eigen::all;

template <typename T>
class Vlstm final : public BehaviorNet<T> {
 public:
  Vlstm(const BehaviorNetConfig& c, std::mt19937_64&& rng)
      : BehaviorNet<T>(c),
        encoder_(this->params_, "encoder", c.maneuver_features, c.encoding, rng),
        fc4_(this->params_, "fc4", c.encoding, c.decoder_hidden, nn::Init::kHe, rng),
        fc5_(this->params_, "fc5", c.decoder_hidden, c.classes, nn::Init::kXavier, rng) {}

  std::string kind() const override { return "vlstm"; }
  void Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) override;
  void Backward(const nn::Matrix<T>& dlogits) override;
  void set_training(bool training) override;

 private:
  bool training_ = true;
  bool forward_done_ = false;
  int targets_ = 0;
  nn::Gru<T> encoder_;
  nn::Linear<T> fc4_, fc5_;
  nn::Relu<T> relu4_;
  nn::Matrix<T> x_, h_, a4_, g4_, gh_;
};

template <typename T>
void Vlstm<T>::set_training(bool training) {
  training_ = training;
  forward_done_ = false;
  encoder_.set_training(training);
  fc4_.set_training(training);
  fc5_.set_training(training);
  relu4_.set_training(training);
}

template <typename T>
void Vlstm<T>::Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) {
  const BehaviorNetConfig& c = this->config();
  if (!this->BeginForward(batch, /*with_neighbors=*/false, logits, &targets_, &forward_done_)) {
    return;
  }
  // Only the targets are encoded: VLSTM never looks at the other vehicles. A vehicle listed
  // twice as a target is encoded twice, which gives the same result as sharing.
  if constexpr (std::is_same_v<T, float>) {
    x_ = batch.maneuver(batch.target_row, all);
  } else {
    x_ = batch.maneuver(batch.target_row, all).template cast<T>();
  }
  encoder_.Forward(x_, c.frames, h_);
  fc4_.Forward(h_, a4_);
  relu4_.Forward(a4_, a4_);
  fc5_.Forward(a4_, logits);
  forward_done_ = training_;
}

template <typename T>
void Vlstm<T>::Backward(const nn::Matrix<T>& dlogits) {
  this->CheckBackward(dlogits, targets_, training_, &forward_done_);
  if (targets_ == 0) return;
  fc5_.Backward(dlogits, &g4_);
  relu4_.Backward(g4_, g4_);
  fc4_.Backward(g4_, &gh_);
  encoder_.Backward(gh_, nullptr, nullptr);
}

}  // namespace

template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeVlstm(const BehaviorNetConfig& config, std::uint64_t seed) {
  return std::make_unique<Vlstm<T>>(config, std::mt19937_64(seed));
}

template std::unique_ptr<BehaviorNet<float>> MakeVlstm<float>(const BehaviorNetConfig&,
                                                              std::uint64_t);
template std::unique_ptr<BehaviorNet<double>> MakeVlstm<double>(const BehaviorNetConfig&,
                                                                std::uint64_t);

}  // namespace mpdm
