// VBIN: GRU encoder, pairwise interaction units (PIU), neighbourhood interaction unit (NIU) and
// decoder (models.h has the sizes). The dataflow is the paper's "scalable deployment" one: every
// vehicle row is encoded once, the PIU input tensor N_a x N_nbr x (2r + l) is gathered from the
// encodings by index, and every dense step is one matrix product over the whole batch, so the
// cost per target does not depend on N_a.

#include <random>
#include <stdexcept>
#include <type_traits>

#include "mpdm/common/error.h"
#include "mpdm/prediction/models.h"

namespace mpdm {

namespace {

using Eigen::all;

template <typename T>
class Vbin final : public BehaviorNet<T> {
 public:
  Vbin(const BehaviorNetConfig& c, std::mt19937_64&& rng)
      : BehaviorNet<T>(c),
        encoder_(this->params_, "encoder", c.maneuver_features, c.encoding, rng),
        fc0_(this->params_, "fc0", 2 * c.encoding + c.connection_features, c.piu, nn::Init::kHe,
             rng),
        fc1_(this->params_, "fc1", c.neighbors * c.piu, c.niu_hidden, nn::Init::kHe, rng),
        fc2_(this->params_, "fc2", c.niu_hidden, c.niu_hidden, nn::Init::kHe, rng),
        fc3_(this->params_, "fc3", c.niu_hidden, c.niu_output,
             c.niu_output_relu ? nn::Init::kHe : nn::Init::kXavier, rng),
        fc4_(this->params_, "fc4", c.niu_output + c.encoding, c.decoder_hidden, nn::Init::kHe, rng),
        fc5_(this->params_, "fc5", c.decoder_hidden, c.classes, nn::Init::kXavier, rng) {}

  std::string kind() const override { return "vbin"; }
  void Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) override;
  void Backward(const nn::Matrix<T>& dlogits) override;
  void set_training(bool training) override;

 private:
  // Rows of the encodings (compacted to the referenced vehicles) for the last batch.
  void IndexRows(const BehaviorBatch& batch);

  bool training_ = true;
  bool forward_done_ = false;
  nn::Gru<T> encoder_;
  nn::Linear<T> fc0_, fc1_, fc2_, fc3_, fc4_, fc5_;
  nn::Relu<T> relu0_, relu1_, relu2_, relu3_, relu4_;

  int targets_ = 0;
  std::vector<int> used_;      // batch rows encoded, increasing
  std::vector<int> remap_;     // batch row -> encoding row, -1 if not referenced
  std::vector<int> target_;    // N_a: encoding row of each target
  std::vector<int> pair_i_;    // N_a * N_nbr: encoding row of the target of each pair
  std::vector<int> pair_j_;    // N_a * N_nbr: encoding row of the neighbour of each pair
  nn::Matrix<T> x_;            // encoder input when it is not batch.maneuver itself
  nn::Matrix<T> h_;            // encodings, one row per used vehicle
  nn::Matrix<T> piu_in_;       // (N_a * N_nbr) x (2r + l): [h_i, h_j, c_ij]
  nn::Matrix<T> p_;            // (N_a * N_nbr) x d, viewed as N_a x (N_nbr * d) by the NIU
  nn::Matrix<T> a1_, a2_, s_;  // NIU activations
  nn::Matrix<T> dec_in_;       // N_a x (n + r): [s_i, h_i]
  nn::Matrix<T> a4_;
  // Gradient buffers.
  nn::Matrix<T> g4_, gdec_, g3_, g2_, g1_, gp_, gpiu_, gh_;
};

template <typename T>
void Vbin<T>::set_training(bool training) {
  training_ = training;
  forward_done_ = false;
  encoder_.set_training(training);
  for (nn::Linear<T>* fc : {&fc0_, &fc1_, &fc2_, &fc3_, &fc4_, &fc5_}) fc->set_training(training);
  for (nn::Relu<T>* relu : {&relu0_, &relu1_, &relu2_, &relu3_, &relu4_})
    relu->set_training(training);
}

template <typename T>
void Vbin<T>::IndexRows(const BehaviorBatch& batch) {
  const int vehicles = batch.num_vehicles();
  const int k = this->config().neighbors;
  remap_.assign(static_cast<std::size_t>(vehicles), -1);
  for (int row : batch.target_row) remap_[row] = 0;
  for (int row : batch.neighbor_row) remap_[row] = 0;
  used_.clear();
  for (int v = 0; v < vehicles; ++v) {
    if (remap_[v] < 0) continue;
    remap_[v] = static_cast<int>(used_.size());
    used_.push_back(v);
  }
  target_.resize(static_cast<std::size_t>(targets_));
  pair_i_.resize(static_cast<std::size_t>(targets_) * k);
  pair_j_.resize(pair_i_.size());
  for (int a = 0; a < targets_; ++a) {
    target_[a] = remap_[batch.target_row[a]];
    for (int j = 0; j < k; ++j) {
      pair_i_[a * k + j] = target_[a];
      pair_j_[a * k + j] = remap_[batch.neighbor_row[a * k + j]];
    }
  }
}

template <typename T>
void Vbin<T>::Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) {
  const BehaviorNetConfig& c = this->config();
  if (!this->BeginForward(batch, /*with_neighbors=*/true, logits, &targets_, &forward_done_)) {
    return;
  }
  IndexRows(batch);
  const bool all_rows = used_.size() == static_cast<std::size_t>(batch.num_vehicles());

  // Encoder: each referenced vehicle once.
  if constexpr (std::is_same_v<T, float>) {
    if (all_rows) {
      encoder_.Forward(batch.maneuver, c.frames, h_);
    } else {
      x_ = batch.maneuver(used_, all);
      encoder_.Forward(x_, c.frames, h_);
    }
  } else {
    if (all_rows) {
      x_ = batch.maneuver.cast<T>();
    } else {
      x_ = batch.maneuver(used_, all).template cast<T>();
    }
    encoder_.Forward(x_, c.frames, h_);
  }

  // PIU on all N_a x N_nbr pairs at once.
  const int r = c.encoding, l = c.connection_features;
  const Eigen::Index pairs = Eigen::Index{targets_} * c.neighbors;
  piu_in_.resize(pairs, 2 * r + l);
  piu_in_.leftCols(r) = h_(pair_i_, all);
  piu_in_.middleCols(r, r) = h_(pair_j_, all);
  piu_in_.rightCols(l) = batch.connection.template cast<T>();
  fc0_.Forward(piu_in_, p_);
  relu0_.Forward(p_, p_);

  // NIU: the target's N_nbr PIU outputs side by side are its row of p_ read as N_a x (N_nbr d).
  const Eigen::Map<const nn::Matrix<T>> niu_in(p_.data(), targets_,
                                               Eigen::Index{c.neighbors} * c.piu);
  fc1_.Forward(niu_in, a1_);
  relu1_.Forward(a1_, a1_);
  fc2_.Forward(a1_, a2_);
  relu2_.Forward(a2_, a2_);
  fc3_.Forward(a2_, s_);
  if (c.niu_output_relu) relu3_.Forward(s_, s_);

  // Decoder on [s_i, h_i].
  dec_in_.resize(targets_, c.niu_output + r);
  dec_in_.leftCols(c.niu_output) = s_;
  dec_in_.rightCols(r) = h_(target_, all);
  fc4_.Forward(dec_in_, a4_);
  relu4_.Forward(a4_, a4_);
  fc5_.Forward(a4_, logits);
  forward_done_ = training_;
}

template <typename T>
void Vbin<T>::Backward(const nn::Matrix<T>& dlogits) {
  this->CheckBackward(dlogits, targets_, training_, &forward_done_);
  const BehaviorNetConfig& c = this->config();
  if (targets_ == 0) return;
  const int r = c.encoding, k = c.neighbors;

  fc5_.Backward(dlogits, &g4_);
  relu4_.Backward(g4_, g4_);
  fc4_.Backward(g4_, &gdec_);
  g3_ = gdec_.leftCols(c.niu_output);
  if (c.niu_output_relu) relu3_.Backward(g3_, g3_);
  fc3_.Backward(g3_, &g2_);
  relu2_.Backward(g2_, g2_);
  fc2_.Backward(g2_, &g1_);
  relu1_.Backward(g1_, g1_);
  fc1_.Backward(g1_, &gp_);
  gp_.resize(Eigen::Index{targets_} * k, c.piu);  // same coefficients, read per pair
  relu0_.Backward(gp_, gp_);
  fc0_.Backward(gp_, &gpiu_);

  // Scatter-add into the encodings: a vehicle referenced by several targets (as target or as
  // neighbour) receives the sum of their contributions.
  gh_.setZero(static_cast<Eigen::Index>(used_.size()), r);
  for (int a = 0; a < targets_; ++a) gh_.row(target_[a]) += gdec_.row(a).tail(r);
  for (std::size_t p = 0; p < pair_i_.size(); ++p) {
    const Eigen::Index row = static_cast<Eigen::Index>(p);
    gh_.row(pair_i_[p]) += gpiu_.row(row).head(r);
    gh_.row(pair_j_[p]) += gpiu_.row(row).segment(r, r);
  }
  encoder_.Backward(gh_, nullptr, nullptr);
}

}  // namespace

template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeVbin(const BehaviorNetConfig& config, std::uint64_t seed) {
  return std::make_unique<Vbin<T>>(config, std::mt19937_64(seed));
}

template std::unique_ptr<BehaviorNet<float>> MakeVbin<float>(const BehaviorNetConfig&,
                                                             std::uint64_t);
template std::unique_ptr<BehaviorNet<double>> MakeVbin<double>(const BehaviorNetConfig&,
                                                               std::uint64_t);

}  // namespace mpdm
