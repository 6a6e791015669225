#pragma once
// Training, model files and batch prediction of the behaviour networks (models.h) on a
// BehaviorDataset. One code path for every model kind, so that comparisons are fair.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "mpdm/prediction/dataset.h"
#include "mpdm/prediction/metrics.h"
#include "mpdm/prediction/models.h"

namespace mpdm {

// A trained model as served: the network, the normalisation it was trained with and the softmax
// temperature fitted on the validation split.
struct BehaviorModel {
  std::unique_ptr<BehaviorNet<float>> net;
  FeatureNormalization normalization = FeatureNormalization::Identity();
  double temperature = 1.0;
  std::map<std::string, std::string> metadata;  // as stored in the file
};

// The served probabilities of a batch: softmax(net(batch) / temperature), one row per target.
// The one path from logits to probabilities, for evaluation (PredictSamples) and the planner's
// predictor alike; `logits` is scratch. Precondition: model.net (std::invalid_argument).
void PredictProbabilities(const BehaviorModel& model, const BehaviorBatch& batch,
                          nn::Matrix<float>& logits, nn::Matrix<float>& probs);

// safetensors with metadata: model kind and sizes (mpdm.*), "normalization" (JSON),
// "temperature", "protocol_version", "training_data" (a digest), "command", and
// "parameters_sha256" (a digest of every tensor's values, checked on load).
void SaveBehaviorModel(const std::string& path, const BehaviorModel& model,
                       std::map<std::string, std::string> metadata = {});
// Throws FileError naming the file on a malformed file, a missing or wrong tensor, a protocol
// version other than kDatasetProtocolVersion, or a digest mismatch (a corrupt file).
BehaviorModel LoadBehaviorModel(const std::string& path);

// What a model trained on a dataset was trained on, and under which terms, for its file's
// metadata ("trained_on", "terms"): highD's licence (non-commercial research) follows every model
// fitted to it. trained_on lists the files by kind: "highD (real): 01_tracks.csv.gz ...; NGSIM
// (real, us-101): ...; generated traffic: ..." (generated = an NGSIM-format file whose location
// ends in "-sim", as traffic/ writes them).
struct TrainingDataProvenance {
  std::string trained_on;
  std::string terms;
};
TrainingDataProvenance DescribeTrainingData(const BehaviorDataset& dataset);

struct TrainOptions {
  std::string kind = "vbin";
  BehaviorNetConfig config;
  int max_epochs = 20;
  int batch_size = 128;
  double learning_rate = 1e-3;
  double clip_norm = 5.0;
  // AdamW's decoupled weight decay (0: plain Adam). A regulariser for small real data sets,
  // where VBIN's 400k weights memorise the few hundred lane changes of the training vehicles.
  double weight_decay = 0.0;
  int patience = 4;            // epochs without a better validation NLL before stopping
  int sample_stride = 1;       // use every k-th training sample of an event (consecutive frames
                               // are nearly identical; stride trades little accuracy for speed)
  bool class_weights = false;  // weight classes by inverse frequency (an ablation)
  bool normalize = true;       // false: raw features, identity statistics (an ablation)
  VirtualNeighbors virtual_neighbors = VirtualNeighbors::kShiftedTarget;  // empty slots
  std::uint64_t seed = 1;
  int threads = 2;         // replicas, each on half of every batch
  std::string checkpoint;  // file written after every epoch ("" none); resumed from if present
  // Fine-tuning: start from this model file's weights and feature normalisation instead of a
  // fresh initialisation ("" none). Its kind must be `kind`; its sizes replace `config`.
  std::string init_model;
  std::string curves_csv;  // learning curves ("" none)
};

struct EpochStats {
  int epoch = 0;
  double train_loss = 0, validation_nll = 0;
  double samples_per_second = 0, seconds = 0;
};

struct TrainResult {
  BehaviorModel model;
  std::vector<EpochStats> curve;
  int best_epoch = 0;
  double best_validation_nll = 0;
  double wall_seconds = 0;
  long train_samples = 0;
};

class WorkerPool;

// One optimisation step of TrainBehaviorModel, exposed so that benchmarks time exactly what
// training runs: the batch's weighted softmax NLL and its gradient (with 2 threads, a replica of
// the net takes the second half of the batch on a second thread, kept for the step's lifetime,
// and the gradients are summed),
// clipped to a global norm, then one Adam step (skipped when the gradient is not finite). The
// net must outlive the step and stay in training mode.
class TrainingStep {
 public:
  // Preconditions (std::invalid_argument): threads 1 or 2, clip_norm > 0.
  TrainingStep(BehaviorNet<float>& net, const nn::AdamOptions& adam, int threads, double clip_norm);
  ~TrainingStep();
  TrainingStep(const TrainingStep&) = delete;
  TrainingStep& operator=(const TrainingStep&) = delete;
  // Loss of the batch (mean weighted NLL). weights: one per target, or empty for all 1.
  // Precondition: at least `threads` targets (std::invalid_argument).
  double Run(const BehaviorBatch& batch, std::span<const float> weights = {});
  nn::Adam<float>& adam() { return adam_; }

 private:
  BehaviorNet<float>& net_;
  nn::Adam<float> adam_;
  int threads_;
  double clip_norm_;
  std::unique_ptr<BehaviorNet<float>> replica_;  // threads == 2
  std::unique_ptr<WorkerPool> pool_;             // threads == 2
  std::vector<float> ones_;
  BehaviorBatch parts_[2];
  nn::Matrix<float> logits_[2], dlogits_[2];
};

// Progress: (epoch, step, steps_per_epoch, running loss, samples per second).
using TrainProgress = std::function<void(int, int, int, double, double)>;

// Trains on the dataset's training split with early stopping on the validation split's NLL,
// then fits the temperature on the validation split. Deterministic for a given seed and thread
// count.
TrainResult TrainBehaviorModel(const BehaviorDataset& dataset, const TrainOptions& options,
                               const TrainProgress& progress = {});

// Predictions (temperature applied) for the given samples, one row each, in their order; the
// average wall time per sample is written to *seconds_per_sample when non-null.
std::vector<PredictionRow> PredictSamples(const BehaviorModel& model,
                                          const BehaviorDataset& dataset,
                                          const std::vector<std::size_t>& samples,
                                          double* seconds_per_sample = nullptr,
                                          int batch_size = 256);

}  // namespace mpdm
