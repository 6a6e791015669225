// The libtorch peer against this library, on the bundled models: the same probabilities (the
// equivalence the speed comparison rests on) and, for a training step, the same gradients from
// libtorch's autograd as from this library's hand-written backward passes.

#include "torch_behavior_net.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "mpdm/prediction/models.h"
#include "synthetic_batch.h"

namespace mpdm::torch_peer {
namespace {

std::unique_ptr<BehaviorNet<float>> Bundled(const std::string& kind) {
  return LoadBehaviorNet(std::string(MPDM_MODELS_DIR) + "/" + kind + ".safetensors");
}

class TorchPeerTest : public ::testing::TestWithParam<std::string> {};

TEST_P(TorchPeerTest, SameProbabilitiesAsThisLibrary) {
  const auto net = Bundled(GetParam());
  net->set_training(false);
  TorchBehaviorNet peer(*net);
  torch::InferenceMode inference;
  for (int targets : {1, 8, 33, 128}) {
    SCOPED_TRACE("targets " + std::to_string(targets));
    const BehaviorBatch batch = SyntheticBehaviorBatch(targets, 7 + targets);
    nn::Matrix<float> logits, probabilities;
    net->Forward(batch, logits);
    nn::Softmax<float>(logits, probabilities);
    const torch::Tensor theirs = torch::softmax(peer.Forward(ToTorch(batch, net->config())), 1);
    ASSERT_EQ(theirs.size(0), targets);
    ASSERT_EQ(theirs.size(1), kBehaviors);
    const auto t = theirs.accessor<float, 2>();
    double max_error = 0;
    for (int a = 0; a < targets; ++a) {
      for (int k = 0; k < kBehaviors; ++k) {
        max_error = std::max(max_error, std::abs(double{probabilities(a, k)} - t[a][k]));
      }
    }
    EXPECT_LT(max_error, 1e-5);
  }
}

TEST_P(TorchPeerTest, SameGradientsAsThisLibrary) {
  const auto net = Bundled(GetParam());
  net->set_training(true);
  net->parameters().ZeroGrad();
  TorchBehaviorNet peer(*net);
  const BehaviorBatch batch = SyntheticBehaviorBatch(32, 11);

  nn::Matrix<float> logits, dlogits;
  net->Forward(batch, logits);
  const float loss = nn::SoftmaxNll<float>(logits, batch.label, &dlogits);
  net->Backward(dlogits);

  const TorchBatch tb = ToTorch(batch, net->config());
  const torch::Tensor their_loss =
      torch::nn::functional::cross_entropy(peer.Forward(tb), tb.labels);
  their_loss.backward();
  EXPECT_NEAR(loss, their_loss.item<float>(), 1e-5);

  for (int i = 0; i < net->parameters().size(); ++i) {
    const nn::Parameter<float>& p = net->parameters()[i];
    SCOPED_TRACE(p.name);
    const torch::Tensor g = peer.Parameter(p.name).grad().contiguous();
    ASSERT_EQ(g.numel(), p.grad.size());
    const Eigen::Map<const nn::Matrix<float>> theirs(g.data_ptr<float>(), p.grad.rows(),
                                                     p.grad.cols());
    const double norm = std::max<double>(theirs.norm(), 1e-12);
    EXPECT_LT((p.grad - theirs).norm() / norm, 1e-4);
  }
}

INSTANTIATE_TEST_SUITE_P(Models, TorchPeerTest, ::testing::Values("vbin", "vlstm"),
                         [](const ::testing::TestParamInfo<std::string>& p) { return p.param; });

TEST(TorchPeer, RefusesKindsWithoutAPeer) {
  const auto simp = MakeBehaviorNet<float>("simp");
  EXPECT_THROW(TorchBehaviorNet peer(*simp), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm::torch_peer
