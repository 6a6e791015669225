#include "social_pooling.h"

#include <stdexcept>
#include <type_traits>

#include "mpdm/common/error.h"

namespace mpdm {

namespace {

constexpr int kCells = kGridLanes * kGridCells;

void CheckGrid(const BehaviorBatch& batch) {
  MPDM_CHECK_ARGUMENT(batch.grid_row.size() == batch.target_row.size() * kCells, "batch.grid_row",
                      std::to_string(batch.grid_row.size()) + " entries, expected " +
                          std::to_string(batch.num_targets()) + " targets x " +
                          std::to_string(kCells) + " cells (gathered without the grid?)");
  for (std::size_t i = 0; i < batch.grid_row.size(); ++i) {
    const int row = batch.grid_row[i];
    MPDM_CHECK_ARGUMENT(row >= -1 && row < batch.num_vehicles(), "batch.grid_row",
                        "entry " + std::to_string(i) + " is row " + std::to_string(row) +
                            ", the batch has " + std::to_string(batch.num_vehicles()) +
                            " vehicle rows");
  }
}

}  // namespace

template <typename T>
SocialPoolingNet<T>::SocialPoolingNet(const BehaviorNetConfig& c, int pooled_size,
                                      std::mt19937_64& rng)
    : BehaviorNet<T>(c),
      pooled_size_(pooled_size),
      ip_emb_(this->params_, "ip_emb", c.maneuver_features, c.embedding, nn::Init::kHe, rng),
      enc_lstm_(this->params_, "enc_lstm", c.embedding, c.lstm_encoding, rng),
      dyn_emb_(this->params_, "dyn_emb", c.lstm_encoding, c.dynamics_embedding, nn::Init::kHe, rng),
      op_lat_(this->params_, "op_lat", pooled_size + c.dynamics_embedding, c.classes,
              nn::Init::kXavier, rng) {}

template <typename T>
void SocialPoolingNet<T>::set_training(bool training) {
  training_ = training;
  forward_done_ = false;
  ip_emb_.set_training(training);
  enc_lstm_.set_training(training);
  dyn_emb_.set_training(training);
  op_lat_.set_training(training);
  relu_emb_.set_training(training);
  relu_dyn_.set_training(training);
  SetPoolingTraining(training);
}

template <typename T>
void SocialPoolingNet<T>::Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) {
  const BehaviorNetConfig& c = this->config();
  if (!this->BeginForward(batch, /*with_neighbors=*/false, logits, &targets_, &forward_done_))
    return;
  CheckGrid(batch);
  // Each referenced vehicle once; rows no target or cell refers to are skipped.
  std::vector<int> remap(static_cast<std::size_t>(batch.num_vehicles()), -1);
  for (int row : batch.target_row) remap[row] = 0;
  for (int row : batch.grid_row)
    if (row >= 0) remap[row] = 0;
  used_.clear();
  for (int v = 0; v < batch.num_vehicles(); ++v) {
    if (remap[v] < 0) continue;
    remap[v] = static_cast<int>(used_.size());
    used_.push_back(v);
  }
  target_.resize(static_cast<std::size_t>(targets_));
  for (int a = 0; a < targets_; ++a) target_[a] = remap[batch.target_row[a]];
  cell_.resize(batch.grid_row.size());
  for (std::size_t i = 0; i < cell_.size(); ++i)
    cell_[i] = batch.grid_row[i] >= 0 ? remap[batch.grid_row[i]] : -1;

  // Encoder: the embedding applies to every frame, i.e. to the (vehicles * frames) x features
  // view of the frame-major rows.
  const Eigen::Index vehicles = static_cast<Eigen::Index>(used_.size());
  x_ = batch.maneuver(used_, Eigen::all).template cast<T>();
  const Eigen::Map<const nn::Matrix<T>> frames(x_.data(), vehicles * c.frames, c.maneuver_features);
  ip_emb_.Forward(frames, emb_);
  relu_emb_.Forward(emb_, emb_);
  const Eigen::Map<const nn::Matrix<T>> embedded(emb_.data(), vehicles,
                                                 Eigen::Index{c.frames} * c.embedding);
  enc_lstm_.Forward(embedded, c.frames, h_);

  ht_ = h_(target_, Eigen::all);
  dyn_emb_.Forward(ht_, dyn_);
  relu_dyn_.Forward(dyn_, dyn_);

  // Social tensor, channel-major: entry (channel k, cell, lane) of target a.
  const int hs = c.lstm_encoding, plane = kSocialHeight * kSocialWidth;
  social_.setZero(targets_, Eigen::Index{hs} * plane);
  for (int a = 0; a < targets_; ++a) {
    for (int lane = 0; lane < kGridLanes; ++lane) {
      for (int cell = 0; cell < kGridCells; ++cell) {
        const int v = cell_[static_cast<std::size_t>(a * kCells + lane * kGridCells + cell)];
        if (v < 0) continue;
        for (int k = 0; k < hs; ++k) social_(a, k * plane + cell * kSocialWidth + lane) = h_(v, k);
      }
    }
  }
  PoolForward(social_, pooled_);
  cat_.resize(targets_, pooled_size_ + c.dynamics_embedding);
  cat_.leftCols(pooled_size_) = pooled_;
  cat_.rightCols(c.dynamics_embedding) = dyn_;
  op_lat_.Forward(cat_, logits);
  forward_done_ = training_;
}

template <typename T>
void SocialPoolingNet<T>::Backward(const nn::Matrix<T>& dlogits) {
  this->CheckBackward(dlogits, targets_, training_, &forward_done_);
  if (targets_ == 0) return;
  const BehaviorNetConfig& c = this->config();
  const int hs = c.lstm_encoding, plane = kSocialHeight * kSocialWidth;
  op_lat_.Backward(dlogits, &gcat_);
  gpooled_ = gcat_.leftCols(pooled_size_);
  gdyn_ = gcat_.rightCols(c.dynamics_embedding);
  PoolBackward(gpooled_, gsocial_);
  relu_dyn_.Backward(gdyn_, gdyn_);
  dyn_emb_.Backward(gdyn_, &ght_);

  // Scatter-add into the encodings: a vehicle in several targets' grids (or a target in another
  // target's grid) receives the sum of its uses.
  gh_.setZero(static_cast<Eigen::Index>(used_.size()), hs);
  for (int a = 0; a < targets_; ++a) gh_.row(target_[a]) += ght_.row(a);
  for (int a = 0; a < targets_; ++a) {
    for (int lane = 0; lane < kGridLanes; ++lane) {
      for (int cell = 0; cell < kGridCells; ++cell) {
        const int v = cell_[static_cast<std::size_t>(a * kCells + lane * kGridCells + cell)];
        if (v < 0) continue;
        for (int k = 0; k < hs; ++k)
          gh_(v, k) += gsocial_(a, k * plane + cell * kSocialWidth + lane);
      }
    }
  }
  enc_lstm_.Backward(gh_, nullptr, &gx_);
  gx_.resize(static_cast<Eigen::Index>(used_.size()) * c.frames, c.embedding);  // per frame
  relu_emb_.Backward(gx_, gx_);
  ip_emb_.Backward(gx_, nullptr);
}

template class SocialPoolingNet<float>;
template class SocialPoolingNet<double>;

}  // namespace mpdm
