// CLSTM: convolutional social pooling (Deo & Trivedi 2018), its lateral-manoeuvre classifier as
// the paper's baseline. The social tensor (encoding channels x 13 cells x 3 lanes) goes through
// a 3x3 and a 3x1 convolution and a 2x1 max pooling (models.h has the sizes; social_pooling.h the
// shared encoder and classifier).

#include <random>

#include "social_pooling.h"

namespace mpdm {

namespace {

// Deo's pooling pads the 9 rows left by the convolutions to 5 windows of 2.
constexpr int kPoolPad = 1;
constexpr int kConv1Rows = kSocialHeight - 2, kConv2Rows = kConv1Rows - 2;

int PooledRows() { return nn::MaxPool2d<double>(2, 1, kPoolPad, 0).OutHeight(kConv2Rows); }

template <typename T>
class Clstm final : public SocialPoolingNet<T> {
 public:
  Clstm(const BehaviorNetConfig& c, std::mt19937_64&& rng)
      : SocialPoolingNet<T>(c, c.conv2_channels * PooledRows(), rng),
        soc_conv_(this->params_, "soc_conv", c.lstm_encoding, c.conv1_channels, 3, 3, nn::Init::kHe,
                  rng),
        conv_3x1_(this->params_, "conv_3x1", c.conv1_channels, c.conv2_channels, 3, 1,
                  nn::Init::kHe, rng),
        pool_(2, 1, kPoolPad, 0) {}

  std::string kind() const override { return "clstm"; }

 private:
  // After the 3x3 convolution the lanes are one column: the rest works on 1-wide maps.
  void PoolForward(const nn::Matrix<T>& social, nn::Matrix<T>& pooled) override {
    soc_conv_.Forward(social, kSocialHeight, kSocialWidth, a1_);
    relu1_.Forward(a1_, a1_);
    conv_3x1_.Forward(a1_, kConv1Rows, 1, a2_);
    relu2_.Forward(a2_, a2_);
    pool_.Forward(a2_, this->config().conv2_channels, kConv2Rows, 1, pooled);
  }
  void PoolBackward(const nn::Matrix<T>& dpooled, nn::Matrix<T>& dsocial) override {
    pool_.Backward(dpooled, g2_);
    relu2_.Backward(g2_, g2_);
    conv_3x1_.Backward(g2_, &g1_);
    relu1_.Backward(g1_, g1_);
    soc_conv_.Backward(g1_, &dsocial);
  }
  void SetPoolingTraining(bool training) override {
    soc_conv_.set_training(training);
    conv_3x1_.set_training(training);
    pool_.set_training(training);
    relu1_.set_training(training);
    relu2_.set_training(training);
  }

  nn::Conv2d<T> soc_conv_, conv_3x1_;
  nn::MaxPool2d<T> pool_;
  nn::Relu<T> relu1_, relu2_;
  nn::Matrix<T> a1_, a2_, g1_, g2_;
};

}  // namespace

template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeClstm(const BehaviorNetConfig& config, std::uint64_t seed) {
  return std::make_unique<Clstm<T>>(config, std::mt19937_64(seed));
}

template std::unique_ptr<BehaviorNet<float>> MakeClstm<float>(const BehaviorNetConfig&,
                                                              std::uint64_t);
template std::unique_ptr<BehaviorNet<double>> MakeClstm<double>(const BehaviorNetConfig&,
                                                                std::uint64_t);

}  // namespace mpdm
