// SLSTM: social LSTM (Alahi et al. 2016) with a behaviour-class output, as the paper's baseline.
// The occupants' encodings in the 13 x 3 grid are the social tensor (one vehicle per cell, so the
// social-pooling sum of a cell is its occupant), flattened into one fully connected layer
// (models.h has the sizes; social_pooling.h the shared encoder and classifier).

#include <random>

#include "social_pooling.h"

namespace mpdm {

namespace {

template <typename T>
class Slstm final : public SocialPoolingNet<T> {
 public:
  Slstm(const BehaviorNetConfig& c, std::mt19937_64&& rng)
      : SocialPoolingNet<T>(c, c.social_embedding, rng),
        soc_fc_(this->params_, "soc_fc", c.lstm_encoding * kSocialHeight * kSocialWidth,
                c.social_embedding, nn::Init::kHe, rng) {}

  std::string kind() const override { return "slstm"; }

 private:
  void PoolForward(const nn::Matrix<T>& social, nn::Matrix<T>& pooled) override {
    soc_fc_.Forward(social, pooled);
    relu_.Forward(pooled, pooled);
  }
  void PoolBackward(const nn::Matrix<T>& dpooled, nn::Matrix<T>& dsocial) override {
    g_ = dpooled;
    relu_.Backward(g_, g_);
    soc_fc_.Backward(g_, &dsocial);
  }
  void SetPoolingTraining(bool training) override {
    soc_fc_.set_training(training);
    relu_.set_training(training);
  }

  nn::Linear<T> soc_fc_;
  nn::Relu<T> relu_;
  nn::Matrix<T> g_;
};

}  // namespace

template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeSlstm(const BehaviorNetConfig& config, std::uint64_t seed) {
  return std::make_unique<Slstm<T>>(config, std::mt19937_64(seed));
}

template std::unique_ptr<BehaviorNet<float>> MakeSlstm<float>(const BehaviorNetConfig&,
                                                              std::uint64_t);
template std::unique_ptr<BehaviorNet<double>> MakeSlstm<double>(const BehaviorNetConfig&,
                                                                std::uint64_t);

}  // namespace mpdm
