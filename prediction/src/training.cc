#include "mpdm/prediction/training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include <nlohmann/json.hpp>

#include "mpdm/common/error.h"
#include "mpdm/common/worker_pool.h"
#include "mpdm/prediction/safetensors.h"

namespace mpdm {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

nlohmann::json NormalizationJson(const FeatureNormalization& n) {
  return {{"maneuver_mean", n.maneuver_mean},
          {"maneuver_std", n.maneuver_std},
          {"connection_mean", n.connection_mean},
          {"connection_std", n.connection_std},
          {"area_mean", n.area_mean},
          {"area_std", n.area_std},
          {"virtual_neighbors", ToString(n.virtual_neighbors)}};
}

FeatureNormalization NormalizationFromJson(const nlohmann::json& j) {
  FeatureNormalization n;
  j.at("maneuver_mean").get_to(n.maneuver_mean);
  j.at("maneuver_std").get_to(n.maneuver_std);
  j.at("connection_mean").get_to(n.connection_mean);
  j.at("connection_std").get_to(n.connection_std);
  j.at("area_mean").get_to(n.area_mean);
  j.at("area_std").get_to(n.area_std);
  // Absent in files written before the rule could be chosen: they used the protocol's.
  if (j.contains("virtual_neighbors")) {
    n.virtual_neighbors = ParseVirtualNeighbors(j.at("virtual_neighbors").get<std::string>());
  }
  return n;
}

// Digest of every parameter's values in order: a flipped bit anywhere in the tensors is caught.
std::string ParametersDigest(const nn::ParameterSet<float>& params) {
  Sha256 h;
  for (int i = 0; i < params.size(); ++i) {
    const auto& v = params[i].value;
    h.Update(params[i].name);
    h.Update(v.data(), static_cast<std::size_t>(v.size()) * sizeof(float));
  }
  return h.FinishHex();
}

// Mean NLL of the rows' true labels under the model (no temperature), in inference mode.
double EvaluateNll(BehaviorNet<float>& net, const BehaviorDataset& ds,
                   const std::vector<std::size_t>& ids, const FeatureNormalization& norm,
                   int batch_size) {
  if (ids.empty()) return std::nan("");
  net.set_training(false);
  BehaviorBatch batch;
  nn::Matrix<float> logits;
  double sum = 0;
  for (std::size_t b = 0; b < ids.size(); b += static_cast<std::size_t>(batch_size)) {
    const std::size_t n = std::min(ids.size() - b, static_cast<std::size_t>(batch_size));
    ds.Gather(std::span(ids).subspan(b, n), norm, batch, net.needs_grid());
    net.Forward(batch, logits);
    sum += static_cast<double>(nn::SoftmaxNll<float>(logits, batch.label, nullptr)) *
           static_cast<double>(n);
  }
  net.set_training(true);
  return sum / static_cast<double>(ids.size());
}

}  // namespace

void SaveBehaviorModel(const std::string& path, const BehaviorModel& model,
                       std::map<std::string, std::string> metadata) {
  MPDM_CHECK_ARGUMENT(model.net != nullptr, "model", "has no network");
  metadata["normalization"] = NormalizationJson(model.normalization).dump();
  metadata["temperature"] = nlohmann::json(model.temperature).dump();
  metadata["protocol_version"] = std::to_string(kDatasetProtocolVersion);
  metadata["parameters_sha256"] = ParametersDigest(model.net->parameters());
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  SaveBehaviorNet(path, *model.net, metadata);
}

BehaviorModel LoadBehaviorModel(const std::string& path) {
  BehaviorModel model;
  model.net = LoadBehaviorNet(path, &model.metadata);
  const auto need = [&](const char* key) -> const std::string& {
    const auto it = model.metadata.find(key);
    if (it == model.metadata.end()) {
      throw FileError(path, 0, std::string("model file lacks metadata '") + key + "'");
    }
    return it->second;
  };
  if (need("protocol_version") != std::to_string(kDatasetProtocolVersion)) {
    throw FileError(path, 0,
                    "model of dataset protocol " + need("protocol_version") + ", this build uses " +
                        std::to_string(kDatasetProtocolVersion) + ": retrain it");
  }
  if (need("parameters_sha256") != ParametersDigest(model.net->parameters())) {
    throw FileError(path, 0, "parameter digest mismatch: the file is corrupt");
  }
  try {
    model.normalization = NormalizationFromJson(nlohmann::json::parse(need("normalization")));
    model.temperature = nlohmann::json::parse(need("temperature")).get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, 0, std::string("malformed model metadata: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw FileError(path, 0, std::string("malformed model metadata: ") + e.what());
  }
  if (!(model.temperature > 0) || !std::isfinite(model.temperature)) {
    throw FileError(path, 0, "temperature must be positive");
  }
  model.net->set_training(false);
  return model;
}

TrainingDataProvenance DescribeTrainingData(const BehaviorDataset& dataset) {
  std::map<std::string, std::set<std::string>> files;  // kind -> file names
  bool highd = false;
  for (const Recording& r : dataset.recordings()) {
    const std::string name = std::filesystem::path(r.source).filename().string();
    if (r.location == "highd-sim") {
      // Generated with the population fitted to highD (in either format): highD's terms.
      highd = true;
      files["generated traffic (highD-fitted population)"].insert(name);
    } else if (r.format == RecordingFormat::kHighD) {
      highd = true;
      files["highD (real)"].insert(name);
    } else if (r.location.ends_with("-sim")) {
      files["generated traffic"].insert(name);
    } else {
      files["NGSIM (real, " + r.location + ")"].insert(name);
    }
  }
  TrainingDataProvenance out;
  for (const auto& [kind, names] : files) {
    if (!out.trained_on.empty()) out.trained_on += "; ";
    out.trained_on += kind + ":";
    for (const std::string& n : names) out.trained_on += " " + n;
  }
  out.trained_on += " (training split)";
  out.terms = highd
                  ? "trained on highD data (Krajewski et al., ITSC 2018): non-commercial research "
                    "use only; this model inherits those terms"
                  : "no third-party data terms beyond those of its training files";
  return out;
}

TrainingStep::TrainingStep(BehaviorNet<float>& net, const nn::AdamOptions& adam, int threads,
                           double clip_norm)
    : net_(net), adam_(net.parameters(), adam), threads_(threads), clip_norm_(clip_norm) {
  MPDM_CHECK_ARGUMENT(threads == 1 || threads == 2, "threads", "must be 1 or 2");
  MPDM_CHECK_ARGUMENT(clip_norm > 0, "clip_norm", "must be positive");
  if (threads == 2) {
    replica_ = net.Clone();
    pool_ = std::make_unique<WorkerPool>(2);
  }
}

TrainingStep::~TrainingStep() = default;

double TrainingStep::Run(const BehaviorBatch& batch, std::span<const float> weights) {
  const int n = batch.num_targets();
  MPDM_CHECK_ARGUMENT(n >= threads_, "batch",
                      "has " + std::to_string(n) + " targets, fewer than the " +
                          std::to_string(threads_) + " threads");
  if (weights.empty()) {
    ones_.assign(static_cast<std::size_t>(n), 1.0f);
    weights = ones_;
  }
  MPDM_CHECK_ARGUMENT(
      weights.size() == static_cast<std::size_t>(n), "weights",
      "has " + std::to_string(weights.size()) + " entries for " + std::to_string(n) + " targets");
  const double denominator = std::accumulate(weights.begin(), weights.end(), 0.0);
  const int half = n / threads_;
  double part_loss[2] = {0, 0};
  const auto run = [&](int r) {
    BehaviorNet<float>& net = r == 0 ? net_ : *replica_;
    const int first = r * half;
    const int count = r + 1 == threads_ ? n - first : half;
    const BehaviorBatch& part = threads_ == 1 ? batch : (parts_[r] = SubBatch(batch, first, count));
    net.Forward(part, logits_[r]);
    part_loss[r] = nn::SoftmaxNll<float>(
        logits_[r], part.label, &dlogits_[r],
        weights.subspan(static_cast<std::size_t>(first), static_cast<std::size_t>(count)),
        static_cast<float>(denominator));
    net.Backward(dlogits_[r]);
  };
  net_.parameters().ZeroGrad();
  if (replica_) {
    replica_->parameters().ZeroGrad();
    // Each half has its own net and buffers, so either thread may take either half.
    pool_->Run(
        2, [](std::size_t) { return true; }, [&](std::size_t r) { run(static_cast<int>(r)); });
    net_.parameters().AddGradientsFrom(replica_->parameters());
  } else {
    run(0);
  }
  if (std::isfinite(nn::ClipGradientNorm(net_.parameters(), clip_norm_))) adam_.Step();
  if (replica_) replica_->parameters().CopyValuesFrom(net_.parameters());
  return part_loss[0] + part_loss[1];
}

TrainResult TrainBehaviorModel(const BehaviorDataset& ds, const TrainOptions& options,
                               const TrainProgress& progress) {
  MPDM_CHECK_ARGUMENT(options.batch_size >= 2, "batch_size", "must be at least 2");
  MPDM_CHECK_ARGUMENT(options.max_epochs >= 1, "max_epochs", "must be at least 1");
  MPDM_CHECK_ARGUMENT(options.threads >= 1 && options.threads <= 2, "threads", "must be 1 or 2");
  MPDM_CHECK_ARGUMENT(options.sample_stride >= 1, "sample_stride", "must be at least 1");
  const Clock::time_point start = Clock::now();
  TrainResult result;
  std::vector<std::size_t> train;
  for (const std::size_t i : ds.SamplesOf(Split::kTrain)) {
    if ((ds.samples()[i].frame % options.sample_stride) == 0) train.push_back(i);
  }
  const std::vector<std::size_t> validation = ds.SamplesOf(Split::kValidation);
  if (train.empty()) throw InputError("training split is empty: no training samples");
  result.train_samples = static_cast<long>(train.size());

  BehaviorModel& model = result.model;
  model.normalization =
      options.normalize ? ds.ComputeNormalization() : FeatureNormalization::Identity();
  model.normalization.virtual_neighbors = options.virtual_neighbors;
  model.net = MakeBehaviorNet<float>(options.kind, options.config, options.seed);
  if (!options.init_model.empty()) {
    BehaviorModel init = LoadBehaviorModel(options.init_model);
    if (init.net->kind() != options.kind) {
      throw FileError(options.init_model, 0,
                      "holds a " + init.net->kind() + " model, not " + options.kind);
    }
    // The weights were fitted to the features as that model normalised them.
    model.net = std::move(init.net);
    model.net->set_training(true);
    model.normalization = init.normalization;
    model.normalization.virtual_neighbors = options.virtual_neighbors;
  }
  MPDM_CHECK_ARGUMENT(options.weight_decay >= 0 && std::isfinite(options.weight_decay),
                      "weight_decay", "must be non-negative and finite");
  TrainingStep training_step(*model.net,
                             {.lr = options.learning_rate,
                              .weight_decay = options.weight_decay,
                              .decoupled_weight_decay = true},
                             options.threads, options.clip_norm);
  nn::Adam<float>& adam = training_step.adam();

  // Inverse class frequency, normalised to mean 1 over the training samples.
  std::array<double, kBehaviors> class_weight{1, 1, 1};
  if (options.class_weights) {
    std::array<double, kBehaviors> count{};
    for (const std::size_t i : train) ++count[static_cast<std::size_t>(ds.samples()[i].label)];
    for (int k = 0; k < kBehaviors; ++k) {
      class_weight[static_cast<std::size_t>(k)] =
          count[static_cast<std::size_t>(k)] > 0
              ? static_cast<double>(train.size()) /
                    (kBehaviors * count[static_cast<std::size_t>(k)])
              : 0.0;
    }
  }

  int first_epoch = 1;
  double best = std::numeric_limits<double>::infinity();
  std::unique_ptr<BehaviorNet<float>> best_net = model.net->Clone();
  if (!options.checkpoint.empty() && std::filesystem::exists(options.checkpoint)) {
    // Resume: parameters, optimiser moments, epoch and best-so-far from the checkpoint.
    const std::map<std::string, std::string> meta =
        LoadParameters(options.checkpoint, model.net->parameters());
    LoadParameters(options.checkpoint + ".m", adam.first_moments());
    LoadParameters(options.checkpoint + ".v", adam.second_moments());
    best_net = LoadBehaviorNet(options.checkpoint + ".best");
    first_epoch = std::stoi(meta.at("epoch")) + 1;
    adam.set_steps(std::stoi(meta.at("adam_steps")));
    best = std::stod(meta.at("best_validation_nll"));
    result.best_epoch = std::stoi(meta.at("best_epoch"));
  }

  std::ofstream curves;
  if (!options.curves_csv.empty()) {
    curves.open(options.curves_csv, first_epoch > 1 ? std::ios::app : std::ios::trunc);
    if (!curves) throw FileError(options.curves_csv, 0, "cannot write");
    if (first_epoch == 1) curves << "epoch,train_loss,validation_nll,samples_per_second,seconds\n";
  }

  BehaviorBatch batch;
  std::vector<float> weights;
  const int steps =
      static_cast<int>((train.size() + static_cast<std::size_t>(options.batch_size) - 1) /
                       static_cast<std::size_t>(options.batch_size));
  int stale = 0;
  for (int epoch = first_epoch; epoch <= options.max_epochs; ++epoch) {
    const Clock::time_point epoch_start = Clock::now();
    std::mt19937_64 rng(options.seed * 1000003ull + static_cast<std::uint64_t>(epoch));
    std::shuffle(train.begin(), train.end(), rng);
    double loss_sum = 0;
    for (int step = 0; step < steps; ++step) {
      const std::size_t b =
          static_cast<std::size_t>(step) * static_cast<std::size_t>(options.batch_size);
      const std::size_t n =
          std::min(train.size() - b, static_cast<std::size_t>(options.batch_size));
      ds.Gather(std::span(train).subspan(b, n), model.normalization, batch,
                model.net->needs_grid());
      weights.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        weights[i] = static_cast<float>(class_weight[static_cast<std::size_t>(batch.label[i])]);
      }
      const double loss = training_step.Run(batch, weights);
      loss_sum += loss * static_cast<double>(n);
      if (progress) {
        const double done = static_cast<double>(b + n);
        progress(epoch, step + 1, steps, loss_sum / done,
                 done / std::max(Seconds(epoch_start), 1e-9));
      }
    }
    EpochStats st;
    st.epoch = epoch;
    st.train_loss = loss_sum / static_cast<double>(train.size());
    st.seconds = Seconds(epoch_start);
    st.samples_per_second = static_cast<double>(train.size()) / std::max(st.seconds, 1e-9);
    st.validation_nll =
        EvaluateNll(*model.net, ds, validation, model.normalization, 4 * options.batch_size);
    result.curve.push_back(st);
    if (curves.is_open()) {
      curves << st.epoch << ',' << st.train_loss << ',' << st.validation_nll << ','
             << st.samples_per_second << ',' << st.seconds << '\n'
             << std::flush;
    }
    // No validation split: keep the last epoch.
    const double score =
        std::isnan(st.validation_nll) ? -static_cast<double>(epoch) : st.validation_nll;
    if (score < best) {
      best = score;
      result.best_epoch = epoch;
      best_net->parameters().CopyValuesFrom(model.net->parameters());
      stale = 0;
    } else {
      ++stale;
    }
    if (!options.checkpoint.empty()) {
      SaveParameters(options.checkpoint, model.net->parameters(),
                     {{"epoch", std::to_string(epoch)},
                      {"adam_steps", std::to_string(adam.steps())},
                      {"best_validation_nll", nlohmann::json(best).dump()},
                      {"best_epoch", std::to_string(result.best_epoch)}});
      SaveParameters(options.checkpoint + ".m", adam.first_moments());
      SaveParameters(options.checkpoint + ".v", adam.second_moments());
      SaveBehaviorNet(options.checkpoint + ".best", *best_net);
    }
    if (stale >= options.patience) break;
  }
  model.net->parameters().CopyValuesFrom(best_net->parameters());
  result.best_validation_nll = best;
  model.net->set_training(false);

  // Calibration: the temperature that minimises the validation NLL.
  if (!validation.empty()) {
    model.temperature = 1.0;
    model.temperature = FitTemperature(PredictSamples(model, ds, validation));
  }
  result.wall_seconds = Seconds(start);
  return result;
}

void PredictProbabilities(const BehaviorModel& model, const BehaviorBatch& batch,
                          nn::Matrix<float>& logits, nn::Matrix<float>& probs) {
  MPDM_CHECK_ARGUMENT(model.net != nullptr, "model", "has no network");
  model.net->Forward(batch, logits);
  logits /= static_cast<float>(model.temperature);
  nn::Softmax<float>(logits, probs);
}

std::vector<PredictionRow> PredictSamples(const BehaviorModel& model, const BehaviorDataset& ds,
                                          const std::vector<std::size_t>& ids,
                                          double* seconds_per_sample, int batch_size) {
  MPDM_CHECK_ARGUMENT(model.net != nullptr, "model", "has no network");
  std::vector<PredictionRow> rows;
  rows.reserve(ids.size());
  BehaviorBatch batch;
  nn::Matrix<float> logits, probs;
  double net_seconds = 0;
  for (std::size_t b = 0; b < ids.size(); b += static_cast<std::size_t>(batch_size)) {
    const std::size_t n = std::min(ids.size() - b, static_cast<std::size_t>(batch_size));
    ds.Gather(std::span(ids).subspan(b, n), model.normalization, batch, model.net->needs_grid());
    const Clock::time_point t0 = Clock::now();
    PredictProbabilities(model, batch, logits, probs);
    net_seconds += Seconds(t0);
    for (std::size_t i = 0; i < n; ++i) {
      const BehaviorSample& s = ds.samples()[ids[b + i]];
      const BehaviorEvent& e = ds.events()[s.event];
      PredictionRow r;
      r.recording = ds.recordings()[s.recording].source;
      r.vehicle_id = e.vehicle_id;
      r.frame = s.frame;
      r.event_id = s.event;
      r.lane_change_event = e.type == EventType::kLaneChange;
      r.ttlc = s.ttlc;
      r.label = s.label;
      for (int k = 0; k < kBehaviors; ++k) {
        r.p[static_cast<std::size_t>(k)] = probs(static_cast<Eigen::Index>(i), k);
      }
      rows.push_back(r);
    }
  }
  if (seconds_per_sample != nullptr) {
    *seconds_per_sample = ids.empty() ? 0 : net_seconds / static_cast<double>(ids.size());
  }
  return rows;
}

}  // namespace mpdm
