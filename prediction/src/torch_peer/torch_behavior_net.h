#pragma once
// VBIN and VLSTM (models.h) written a second time with libtorch's own layers, the way a PyTorch
// user would deploy them: the peer of the speed comparison (torch_peer_benchmark.cc) and an
// independent check of this library's forward and backward passes (torch_behavior_net_test.cc).
// Built only when Debian's libtorch-dev is installed; the library itself never links libtorch.
//
// The weights are copied from a BehaviorNet<float>, whose parameter names and layouts are
// PyTorch's (nn.h): "encoder.weight_ih" is torch::nn::GRU's "weight_ih_l0", "fc0.weight" is a
// torch::nn::Linear's "weight", and so on.

#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "mpdm/prediction/batch.h"
#include "mpdm/prediction/models.h"

namespace mpdm::torch_peer {

// A batch as libtorch tensors, converted once so that timing covers the network alone:
// maneuver V x frames x features (batch first), connection (N_a N_nbr) x l, and the indices as
// int64: targets (N_a), pair_target (N_a N_nbr: the target row of each pair, repeated) and
// neighbors (N_a N_nbr), labels (N_a).
struct TorchBatch {
  torch::Tensor maneuver, connection, targets, pair_target, neighbors, labels;
};
TorchBatch ToTorch(const BehaviorBatch& batch, const BehaviorNetConfig& config);

class TorchBehaviorNet : public torch::nn::Module {
 public:
  // The same kind, sizes and weights as `net`. Throws std::invalid_argument unless its kind is
  // "vbin" or "vlstm".
  explicit TorchBehaviorNet(const BehaviorNet<float>& net);

  const std::string& kind() const { return kind_; }
  // Logits, N_a x classes.
  torch::Tensor Forward(const TorchBatch& batch);
  // The parameter of this library's name ("fc0.weight", "encoder.weight_hh", ...), for comparing
  // gradients. Throws std::invalid_argument for an unknown name.
  torch::Tensor Parameter(const std::string& mpdm_name);

 private:
  std::string kind_;
  BehaviorNetConfig config_;
  torch::nn::GRU encoder_{nullptr};
  torch::nn::Linear fc0_{nullptr}, fc1_{nullptr}, fc2_{nullptr}, fc3_{nullptr}, fc4_{nullptr},
      fc5_{nullptr};
};

}  // namespace mpdm::torch_peer
