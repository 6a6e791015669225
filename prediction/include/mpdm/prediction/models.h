#pragma once
// The behaviour networks: VBIN (Ding, Chen & Shen, ICRA 2019), its ablation VLSTM and the paper's
// three baselines SLSTM, CLSTM and SIMP, behind one interface so that training, evaluation and
// the planner treat every model alike.
//
// VBIN (paper Table II, sizes of the default BehaviorNetConfig):
//   encoder  GRU r = 48 over the 6 maneuver features x 20 frames of every vehicle row the batch's
//            targets and neighbours reference, weights shared by all vehicles, each vehicle
//            encoded once: h_v
//   PIU      for target i and neighbour slot j: [h_i, h_j, c_ij] (48 + 48 + 6 = 102)
//            -> fc0 102->64, ReLU: p_ij
//   NIU      the 8 p_ij of target i concatenated (512) -> fc1 512->400, ReLU -> fc2 400->400,
//            ReLU -> fc3 400->48, ReLU: s_i (n = 48)
//   decoder  [s_i, h_i] (96) -> fc4 96->48, ReLU -> fc5 48->3: logits (softmax outside)
// fc3 is followed by a ReLU: the paper says the PIU embeddings "are passed to three cascaded fully
// connected layers with ReLU activation", i.e. each of the three has one; s_i is then a
// non-negative social-effect code. (BehaviorNetConfig::niu_output_relu switches it off.)
//
// VLSTM (the paper's "simplified setting of our model, where we remove the interaction network"):
//   encoder  the same GRU r = 48, over the targets' rows only
//   decoder  [h_i] (48) -> fc4 48->48, ReLU -> fc5 48->3: logits
//
// Parameter names (PyTorch's conventions, see nn.h): "encoder.weight_ih", "encoder.weight_hh",
// "encoder.bias_ih", "encoder.bias_hh", "fc0.weight", "fc0.bias", ... "fc5.bias" (VLSTM: encoder,
// fc4, fc5).
//
// The baselines (paper Sec. V-B), with the sizes and parameter names of Deo & Trivedi's public
// implementation (conv-social-pooling), which the paper used for SLSTM and CLSTM. Both read the
// social-pooling grid (BehaviorBatch::grid_row, needs_grid()) and share everything but the pooling:
//   encoder  ip_emb 6->32 per frame, ReLU -> enc_lstm LSTM 64 over the 20 frames, for the target
//            and every grid occupant, each vehicle encoded once: h_v
//   dynamics dyn_emb 64->32, ReLU on the target's h_i
//   social   the 13 x 3 grid of occupants' h_v (zeros where empty), channel-major 64 x 13 x 3
//   pooling  SLSTM (Alahi et al. 2016): flattened (2496) -> soc_fc 2496->80, ReLU;
//            CLSTM (Deo & Trivedi 2018): soc_conv 3x3 64->64, ReLU -> conv_3x1 64->16, ReLU ->
//            2x1 max pooling (padding 1, as Deo's) -> 16 x 5 x 1 = 80
//   output   [pooled, dynamics] (112) -> op_lat 112->3: logits
// Deo's LeakyReLU(0.1) is a ReLU here (the only activation of nn.h besides the gates).
// SLSTM's pooled width equals CLSTM's, so the two differ only in how the grid is pooled.
//   SIMP (Hu, Zhan & Tomizuka 2018, intention part): the 5 insertion areas' features
//            (BehaviorBatch::areas, 8 each) -> area_fc1 8->64, ReLU -> area_fc2 64->64, ReLU ->
//            area_score 64->1, the same network for every area; softmax over the valid areas
//            (area_valid), and each behaviour's likelihood the sum over its areas (kAreaBehavior).
//            The logits are log of those sums (softmax of them gives them back).

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "mpdm/prediction/batch.h"
#include "mpdm/prediction/nn.h"

namespace mpdm {

// Sizes of a behaviour network. The defaults are the paper's (Table II) and the dataset's
// (features.h); smaller ones serve the gradient checks through the same code path. A batch must
// match: maneuver (frames * maneuver_features) columns, connection_features columns and
// `neighbors` slots per target.
struct BehaviorNetConfig {
  int frames = kHistoryFrames;                    // 20
  int maneuver_features = kManeuverFeatures;      // 6
  int connection_features = kConnectionFeatures;  // l = 6
  int neighbors = kNeighbors;                     // N_nbr = 8
  int encoding = 48;                              // r
  int piu = 64;                                   // d (fc0 output)
  int niu_hidden = 400;                           // fc1, fc2 outputs
  int niu_output = 48;                            // n (fc3 output)
  int decoder_hidden = 48;                        // fc4 output
  int classes = kBehaviors;                       // 3 (fc5 output)
  bool niu_output_relu = true;                    // ReLU after fc3 (see above)
  // The baselines' sizes (see above).
  int embedding = 32;           // SLSTM, CLSTM: ip_emb output
  int lstm_encoding = 64;       // SLSTM, CLSTM: enc_lstm hidden size
  int dynamics_embedding = 32;  // SLSTM, CLSTM: dyn_emb output
  int social_embedding = 80;    // SLSTM: soc_fc output
  int conv1_channels = 64;      // CLSTM: soc_conv output channels
  int conv2_channels = 16;      // CLSTM: conv_3x1 output channels
  int area_hidden = 64;         // SIMP: area_fc1, area_fc2 outputs

  bool operator==(const BehaviorNetConfig&) const = default;
};

// Throws std::invalid_argument (naming the field) unless every size is positive.
void CheckConfig(const BehaviorNetConfig& config);

// JSON text of a config (for file metadata) and back. FromJson throws std::invalid_argument on
// malformed text or non-positive sizes; missing keys keep their defaults.
std::string ConfigToJson(const BehaviorNetConfig& config);
BehaviorNetConfig ConfigFromJson(std::string_view json);

// Throws std::invalid_argument (naming the field) unless the batch fits the config: maneuver
// columns, target rows in range and, if with_neighbors, neighbor_row and connection sizes and
// neighbour rows in range.
void CheckBatch(const BehaviorBatch& batch, const BehaviorNetConfig& config, bool with_neighbors);

// A behaviour network: logits of the kBehaviors classes (Behavior order) for each target of a
// batch. Implementations keep their activations in member buffers (reused between calls of the
// same sizes), so one instance serves one thread; replicas (Clone) serve others.
template <typename T>
class BehaviorNet {
 public:
  virtual ~BehaviorNet() = default;
  BehaviorNet(const BehaviorNet&) = delete;
  BehaviorNet& operator=(const BehaviorNet&) = delete;

  virtual std::string kind() const = 0;  // "vbin", "vlstm", "slstm", "clstm", "simp"
  // Whether Forward reads BehaviorBatch::grid_row: callers that gather batches
  // (BehaviorDataset::Gather's with_grid) fill the grid, and give its occupants rows, only then.
  virtual bool needs_grid() const { return false; }
  const BehaviorNetConfig& config() const { return config_; }
  nn::ParameterSet<T>& parameters() { return params_; }
  const nn::ParameterSet<T>& parameters() const { return params_; }

  // Logits (batch.num_targets() x classes); the softmax NLL of them is the training loss.
  // Throws std::invalid_argument if the batch does not match the config or an index is out of
  // range. In training mode caches what Backward needs.
  virtual void Forward(const BehaviorBatch& batch, nn::Matrix<T>& logits) = 0;
  // Gradient of the loss w.r.t. the logits of the last Forward: ACCUMULATES into parameters()'s
  // gradients. One Backward per Forward.
  virtual void Backward(const nn::Matrix<T>& dlogits) = 0;
  // Training (default) or inference mode (no caches, Backward not allowed).
  virtual void set_training(bool training) = 0;
  // A replica: same kind and config, the same parameter values, zero gradients, training mode.
  std::unique_ptr<BehaviorNet> Clone() const;

 protected:
  explicit BehaviorNet(const BehaviorNetConfig& config) : config_(config) { CheckConfig(config); }
  // The contract every Backward checks first: training mode, one Backward per Forward (it clears
  // *forward_done), dlogits of the last Forward's targets x classes.
  void CheckBackward(const nn::Matrix<T>& dlogits, int targets, bool training,
                     bool* forward_done) const;
  // The start every Forward shares: CheckBatch, *targets = the batch's, *forward_done cleared.
  // Returns false for a batch without targets, after writing its (0 x classes) logits and
  // allowing the Backward of nothing (*forward_done set): the caller returns at once.
  bool BeginForward(const BehaviorBatch& batch, bool with_neighbors, nn::Matrix<T>& logits,
                    int* targets, bool* forward_done) const;
  nn::ParameterSet<T> params_;  // the derived class registers its layers' parameters here

 private:
  BehaviorNetConfig config_;
};

// The kinds MakeBehaviorNet knows, in a fixed order.
std::vector<std::string> BehaviorNetKinds();
// A network of the given kind, initialised from `seed` (same seed, same weights).
// Throws std::invalid_argument for an unknown kind (naming the known ones) or a bad config.
template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeBehaviorNet(std::string_view kind,
                                                const BehaviorNetConfig& config = {},
                                                std::uint64_t seed = 0);

// The per-kind constructors behind MakeBehaviorNet (vbin.cc, vlstm.cc, slstm.cc, clstm.cc,
// simp.cc).
template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeVbin(const BehaviorNetConfig& config, std::uint64_t seed);
template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeVlstm(const BehaviorNetConfig& config, std::uint64_t seed);
template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeSlstm(const BehaviorNetConfig& config, std::uint64_t seed);
template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeClstm(const BehaviorNetConfig& config, std::uint64_t seed);
template <typename T>
std::unique_ptr<BehaviorNet<T>> MakeSimp(const BehaviorNetConfig& config, std::uint64_t seed);

// The targets [first, first + count) of `batch` as a batch of their own: only the vehicle rows
// they reference (target, neighbours, grid cells), renumbered in their original order, with their
// connection, area, validity and label entries. For splitting a batch between replicas.
BehaviorBatch SubBatch(const BehaviorBatch& batch, int first, int count);

// Model files (safetensors, see safetensors.h). The metadata gets "mpdm.kind" and "mpdm.config"
// (ConfigToJson) besides the caller's entries (which may not use the "mpdm." prefix).
void SaveBehaviorNet(const std::string& path, const BehaviorNet<float>& net,
                     const std::map<std::string, std::string>& metadata = {});
// Builds the network the file describes and loads its parameters; returns the whole metadata in
// *metadata if non-null. Throws FileError (naming the file and the tensor) if the file is
// malformed, lacks the mpdm keys, or a tensor is missing, unexpected or of the wrong shape.
std::unique_ptr<BehaviorNet<float>> LoadBehaviorNet(
    const std::string& path, std::map<std::string, std::string>* metadata = nullptr);
// The same from a parsed file (ParseSafetensors); `file_name` names it in errors.
struct Safetensors;
std::unique_ptr<BehaviorNet<float>> BehaviorNetFromSafetensors(const Safetensors& file,
                                                               const std::string& file_name);

extern template class BehaviorNet<float>;
extern template class BehaviorNet<double>;

}  // namespace mpdm
