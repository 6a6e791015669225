#include "torch_behavior_net.h"

#include <stdexcept>

namespace mpdm::torch_peer {

namespace {

torch::Tensor FromRows(const RowMatrixF& m) {
  return torch::from_blob(const_cast<float*>(m.data()), {m.rows(), m.cols()}, torch::kFloat)
      .clone();
}

torch::Tensor Indices(const std::vector<int>& v) {
  return torch::tensor(std::vector<std::int64_t>(v.begin(), v.end()), torch::kLong);
}

// This library's name of a torch parameter: "encoder.weight_ih_l0" -> "encoder.weight_ih".
std::string MpdmName(std::string torch_name) {
  const std::string suffix = "_l0";
  if (torch_name.size() > suffix.size() &&
      torch_name.compare(torch_name.size() - suffix.size(), suffix.size(), suffix) == 0) {
    torch_name.resize(torch_name.size() - suffix.size());
  }
  return torch_name;
}

}  // namespace

TorchBatch ToTorch(const BehaviorBatch& batch, const BehaviorNetConfig& config) {
  TorchBatch t;
  t.maneuver = FromRows(batch.maneuver)
                   .view({batch.num_vehicles(), config.frames, config.maneuver_features});
  t.connection = FromRows(batch.connection);
  t.targets = Indices(batch.target_row);
  std::vector<int> pair_target;
  pair_target.reserve(batch.neighbor_row.size());
  for (int row : batch.target_row) pair_target.insert(pair_target.end(), config.neighbors, row);
  t.pair_target = Indices(pair_target);
  t.neighbors = Indices(batch.neighbor_row);
  t.labels = Indices(batch.label);
  return t;
}

TorchBehaviorNet::TorchBehaviorNet(const BehaviorNet<float>& net)
    : kind_(net.kind()), config_(net.config()) {
  if (kind_ != "vbin" && kind_ != "vlstm") {
    throw std::invalid_argument("TorchBehaviorNet: no libtorch peer of kind \"" + kind_ +
                                "\" (vbin, vlstm)");
  }
  const BehaviorNetConfig& c = config_;
  encoder_ = register_module(
      "encoder",
      torch::nn::GRU(torch::nn::GRUOptions(c.maneuver_features, c.encoding).batch_first(true)));
  auto linear = [&](const char* name, int in, int out) {
    return register_module(name, torch::nn::Linear(in, out));
  };
  if (kind_ == "vbin") {
    fc0_ = linear("fc0", 2 * c.encoding + c.connection_features, c.piu);
    fc1_ = linear("fc1", c.neighbors * c.piu, c.niu_hidden);
    fc2_ = linear("fc2", c.niu_hidden, c.niu_hidden);
    fc3_ = linear("fc3", c.niu_hidden, c.niu_output);
    fc4_ = linear("fc4", c.niu_output + c.encoding, c.decoder_hidden);
  } else {
    fc4_ = linear("fc4", c.encoding, c.decoder_hidden);
  }
  fc5_ = linear("fc5", c.decoder_hidden, c.classes);

  torch::NoGradGuard no_grad;
  int copied = 0;
  for (auto& item : named_parameters()) {
    const nn::Parameter<float>* p = net.parameters().Find(MpdmName(item.key()));
    if (p == nullptr) {
      throw std::invalid_argument("TorchBehaviorNet: no parameter for " + item.key());
    }
    // Biases are 1 x out here, a vector in torch.
    item.value().copy_(FromRows(p->value).view(item.value().sizes()));
    ++copied;
  }
  if (copied != net.parameters().size()) {
    throw std::invalid_argument("TorchBehaviorNet: " + std::to_string(net.parameters().size()) +
                                " parameters in the net, " + std::to_string(copied) + " here");
  }
}

torch::Tensor TorchBehaviorNet::Forward(const TorchBatch& b) {
  namespace F = torch::nn::functional;
  if (kind_ == "vlstm") {
    const torch::Tensor h =
        std::get<1>(encoder_->forward(b.maneuver.index_select(0, b.targets))).squeeze(0);
    return fc5_->forward(F::relu(fc4_->forward(h)));
  }
  // Every row encoded once, pairs gathered by index: the paper's scalable deployment.
  const torch::Tensor h = std::get<1>(encoder_->forward(b.maneuver)).squeeze(0);
  const torch::Tensor piu_in = torch::cat(
      {h.index_select(0, b.pair_target), h.index_select(0, b.neighbors), b.connection}, 1);
  const torch::Tensor p = F::relu(fc0_->forward(piu_in));
  const std::int64_t targets = b.targets.size(0);
  torch::Tensor s = fc3_->forward(F::relu(
      fc2_->forward(F::relu(fc1_->forward(p.view({targets, config_.neighbors * config_.piu}))))));
  if (config_.niu_output_relu) s = F::relu(s);
  const torch::Tensor dec_in = torch::cat({s, h.index_select(0, b.targets)}, 1);
  return fc5_->forward(F::relu(fc4_->forward(dec_in)));
}

torch::Tensor TorchBehaviorNet::Parameter(const std::string& mpdm_name) {
  for (auto& item : named_parameters()) {
    if (MpdmName(item.key()) == mpdm_name) return item.value();
  }
  throw std::invalid_argument("TorchBehaviorNet: no parameter " + mpdm_name);
}

}  // namespace mpdm::torch_peer
