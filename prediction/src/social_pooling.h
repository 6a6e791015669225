#pragma once
// What SLSTM and CLSTM share (models.h has the sizes): the per-frame input embedding and LSTM
// encoder of the target and its grid occupants, the target's dynamics embedding, the social
// tensor of the occupants' encodings and the classifier on [pooled, dynamics]. Only the pooling of
// the social tensor differs; the two models implement it. Private to the prediction library.

#include <random>
#include <string>
#include <vector>

#include "mpdm/prediction/models.h"

namespace mpdm {

// The social tensor's shape: channels = the encoding, height = kGridCells, width = kGridLanes,
// flattened channel-major (nn.h's NCHW), one row per target.
inline constexpr int kSocialHeight = kGridCells;
inline constexpr int kSocialWidth = kGridLanes;

template <typename T>
class SocialPoolingNet : public BehaviorNet<T> {
 public:
  bool needs_grid() const final { return true; }
  void Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) final;
  void Backward(const nn::Matrix<T>& dlogits) final;
  void set_training(bool training) final;

 protected:
  // Registers ip_emb, enc_lstm, dyn_emb and op_lat (input pooled_size + dynamics_embedding).
  SocialPoolingNet(const BehaviorNetConfig& c, int pooled_size, std::mt19937_64& rng);

  // social: targets x (lstm_encoding * kSocialHeight * kSocialWidth) -> pooled: targets x
  // pooled_size; its Backward writes the social tensor's gradient. Training mode follows
  // set_training (SetPoolingTraining).
  virtual void PoolForward(const nn::Matrix<T>& social, nn::Matrix<T>& pooled) = 0;
  virtual void PoolBackward(const nn::Matrix<T>& dpooled, nn::Matrix<T>& dsocial) = 0;
  virtual void SetPoolingTraining(bool training) = 0;

 private:
  bool training_ = true;
  bool forward_done_ = false;
  int targets_ = 0;
  int pooled_size_;
  nn::Linear<T> ip_emb_;
  nn::Lstm<T> enc_lstm_;
  nn::Linear<T> dyn_emb_, op_lat_;
  nn::Relu<T> relu_emb_, relu_dyn_;
  std::vector<int> used_;    // batch rows encoded (targets and grid occupants), increasing
  std::vector<int> target_;  // encoding row of each target
  std::vector<int> cell_;    // targets x cells: encoding row of each occupant, -1 empty
  nn::Matrix<T> x_, emb_, h_, ht_, dyn_, social_, pooled_, cat_;
  nn::Matrix<T> gcat_, gpooled_, gdyn_, gsocial_, ght_, gh_, gx_;
};

}  // namespace mpdm
