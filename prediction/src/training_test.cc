#include "mpdm/prediction/training.h"

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "generated_dataset.h"
#include "mpdm/common/error.h"
#include "mpdm/prediction/safetensors.h"
#include "synthetic_batch.h"

namespace mpdm {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "training_test_" + std::to_string(::getpid()) + "_" + name;
}

// A short run: `epochs` over every `stride`-th training sample (the tests also run under the
// sanitizers, about 30 times slower).
TrainOptions Quick(const std::string& kind, int epochs, int stride) {
  TrainOptions o;
  o.kind = kind;
  o.max_epochs = epochs;
  o.sample_stride = stride;
  o.batch_size = 64;
  o.threads = 1;
  return o;
}

std::vector<std::array<double, kBehaviors>> Probabilities(const BehaviorModel& model,
                                                          const BehaviorDataset& ds, Split split) {
  std::vector<std::array<double, kBehaviors>> out;
  for (const PredictionRow& r : PredictSamples(model, ds, ds.SamplesOf(split))) {
    out.push_back(r.p);
  }
  return out;
}

// The NLL of always predicting the training split's class frequencies: what a model that ignored
// its inputs would reach at best.
double PriorNll(const BehaviorDataset& ds, Split scored) {
  std::array<double, kBehaviors> count{};
  for (const std::size_t i : ds.SamplesOf(Split::kTrain)) {
    ++count[static_cast<std::size_t>(ds.samples()[i].label)];
  }
  const double n = count[0] + count[1] + count[2];
  double nll = 0;
  const std::vector<std::size_t> samples = ds.SamplesOf(scored);
  for (const std::size_t i : samples) {
    nll -= std::log(count[static_cast<std::size_t>(ds.samples()[i].label)] / n);
  }
  return nll / static_cast<double>(samples.size());
}

TEST(TrainingTest, LearnsMoreThanTheClassPriorOnGeneratedTraffic) {
  const BehaviorDataset& ds = GeneratedDataset();
  ASSERT_GT(ds.SamplesOf(Split::kValidation).size(), 50u);
  const TrainResult r = TrainBehaviorModel(ds, Quick("vlstm", 2, 1));
  ASSERT_FALSE(r.curve.empty());
  EXPECT_EQ(r.train_samples, static_cast<long>(ds.SamplesOf(Split::kTrain).size()));
  EXPECT_GE(r.best_epoch, 1);
  EXPECT_DOUBLE_EQ(r.best_validation_nll,
                   r.curve[static_cast<std::size_t>(r.best_epoch) - 1].validation_nll);
  EXPECT_LT(r.best_validation_nll, PriorNll(ds, Split::kValidation));
  EXPECT_GT(r.model.temperature, 0.0);
  // The training loss falls from the first epoch to the last.
  EXPECT_LT(r.curve.back().train_loss, r.curve.front().train_loss);
}

TEST(TrainingTest, DeterministicForASeedAndDifferentForAnother) {
  const BehaviorDataset& ds = GeneratedDataset();
  TrainOptions o = Quick("vlstm", 1, 8);
  const auto a = Probabilities(TrainBehaviorModel(ds, o).model, ds, Split::kTest);
  const auto b = Probabilities(TrainBehaviorModel(ds, o).model, ds, Split::kTest);
  o.seed = 2;
  const auto c = Probabilities(TrainBehaviorModel(ds, o).model, ds, Split::kTest);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(TrainingTest, TheFeaturePipelineIsTheModelsAndSurvivesItsFile) {
  const BehaviorDataset& ds = GeneratedDataset();
  TrainOptions o = Quick("vbin", 1, 8);  // what is checked is the pipeline, not the fit
  const TrainResult normalised = TrainBehaviorModel(ds, o);
  EXPECT_EQ(normalised.model.normalization, ds.ComputeNormalization());

  o.normalize = false;
  o.virtual_neighbors = VirtualNeighbors::kMean;
  const TrainResult raw = TrainBehaviorModel(ds, o);
  FeatureNormalization expected = FeatureNormalization::Identity();
  expected.virtual_neighbors = VirtualNeighbors::kMean;
  EXPECT_EQ(raw.model.normalization, expected);

  const std::string path = TempPath("raw.safetensors");
  SaveBehaviorModel(path, raw.model, {{"command", "test"}});
  const BehaviorModel loaded = LoadBehaviorModel(path);
  EXPECT_EQ(loaded.normalization, expected);
  EXPECT_EQ(loaded.temperature, raw.model.temperature);
  EXPECT_EQ(loaded.metadata.at("command"), "test");
  EXPECT_EQ(Probabilities(loaded, ds, Split::kTest), Probabilities(raw.model, ds, Split::kTest));
  std::remove(path.c_str());
}

TEST(TrainingTest, FineTuningStartsFromTheGivenModel) {
  const BehaviorDataset& ds = GeneratedDataset();
  TrainOptions o = Quick("vlstm", 1, 8);
  o.normalize = false;  // the base's statistics must be kept, not recomputed
  const TrainResult base = TrainBehaviorModel(ds, o);
  const std::string path = TempPath("base.safetensors");
  SaveBehaviorModel(path, base.model);

  // Zero epochs of change would be the base itself: with a learning rate of 0 the fine-tuned
  // model predicts what the base does (up to the refitted temperature), and a fresh start does not.
  TrainOptions tune = Quick("vlstm", 1, 8);
  tune.init_model = path;
  tune.learning_rate = 0.0;
  const TrainResult tuned = TrainBehaviorModel(ds, tune);
  EXPECT_EQ(tuned.model.normalization, base.model.normalization);
  tuned.model.net->set_training(false);
  BehaviorModel same = LoadBehaviorModel(path);
  same.temperature = tuned.model.temperature;
  EXPECT_EQ(Probabilities(tuned.model, ds, Split::kTest), Probabilities(same, ds, Split::kTest));
  tune.init_model.clear();
  tune.seed = 7;
  EXPECT_NE(Probabilities(TrainBehaviorModel(ds, tune).model, ds, Split::kTest),
            Probabilities(same, ds, Split::kTest));

  tune.init_model = path;
  tune.kind = "vbin";
  try {
    TrainBehaviorModel(ds, tune);
    FAIL() << "expected FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_THAT(e.reason(), HasSubstr("holds a vlstm model, not vbin"));
  }
  std::remove(path.c_str());
}

TEST(TrainingTest, ProvenanceNamesTheDataAndHighDsTerms) {
  const auto recording = [](RecordingFormat format, const std::string& source,
                            const std::string& location) {
    Recording r;
    r.format = format;
    r.source = source;
    r.location = location;
    return r;
  };
  std::vector<Recording> recs;
  recs.push_back(recording(RecordingFormat::kHighD, "/data/highd/26_tracks.csv.gz", "highd-1"));
  recs.push_back(recording(RecordingFormat::kHighD, "/data/highd/26_tracks.csv.gz", "highd-1"));
  recs.push_back(recording(RecordingFormat::kHighD, "/data/highd/01_tracks.csv.gz", "highd-2"));
  recs.push_back(recording(RecordingFormat::kNgsim, "out/us101-free-seed1.csv", "us-101-sim"));
  const TrainingDataProvenance p = DescribeTrainingData(BehaviorDataset::Build(recs, {}));
  EXPECT_EQ(p.trained_on,
            "generated traffic: us101-free-seed1.csv; highD (real): 01_tracks.csv.gz "
            "26_tracks.csv.gz (training split)");
  EXPECT_THAT(p.terms, HasSubstr("non-commercial research use only"));

  recs.resize(0);
  recs.push_back(recording(RecordingFormat::kNgsim, "us101_a.csv", "us-101"));
  const TrainingDataProvenance n = DescribeTrainingData(BehaviorDataset::Build(recs, {}));
  EXPECT_EQ(n.trained_on, "NGSIM (real, us-101): us101_a.csv (training split)");
  EXPECT_THAT(n.terms, Not(HasSubstr("highD")));

  // Traffic generated with the population fitted to highD carries highD's terms.
  recs.resize(0);
  recs.push_back(recording(RecordingFormat::kNgsim, "out/highd-free-seed1.csv", "highd-sim"));
  const TrainingDataProvenance g = DescribeTrainingData(BehaviorDataset::Build(recs, {}));
  EXPECT_EQ(g.trained_on,
            "generated traffic (highD-fitted population): highd-free-seed1.csv (training split)");
  EXPECT_THAT(g.terms, HasSubstr("non-commercial research use only"));

  // ... also when it is recorded in highD's own format, which is not real highD.
  recs.resize(0);
  recs.push_back(
      recording(RecordingFormat::kHighD, "out/highd-free-seed1_tracks.csv", "highd-sim"));
  const TrainingDataProvenance h = DescribeTrainingData(BehaviorDataset::Build(recs, {}));
  EXPECT_EQ(h.trained_on,
            "generated traffic (highD-fitted population): "
            "highd-free-seed1_tracks.csv (training split)");
  EXPECT_THAT(h.terms, HasSubstr("non-commercial research use only"));
}

// Rewrites the "normalization" metadata of a model file through `edit`.
void EditNormalization(const std::string& path, const auto& edit) {
  Safetensors file = ReadSafetensors(path);
  nlohmann::json n = nlohmann::json::parse(file.metadata.at("normalization"));
  edit(n);
  file.metadata["normalization"] = n.dump();
  WriteSafetensors(path, file);
}

// The step on two replicas (half the batch each, gradients summed) moves the weights as the
// step on one does: the loss's denominator is the whole batch's on both halves.
TEST(TrainingStepTest, TwoReplicasTakeTheStepOfOne) {
  const BehaviorNetConfig small{
      .encoding = 8, .piu = 8, .niu_hidden = 16, .niu_output = 8, .decoder_hidden = 8};
  const BehaviorBatch batch = SyntheticBehaviorBatch(10, 4);
  const std::vector<float> weights = {1, 2, 1, 0.5f, 1, 1, 3, 1, 1, 1};
  auto one = MakeBehaviorNet<float>("vbin", small, 5);
  auto two = MakeBehaviorNet<float>("vbin", small, 5);
  TrainingStep step1(*one, {}, 1, 5.0), step2(*two, {}, 2, 5.0);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(step1.Run(batch, weights), step2.Run(batch, weights), 1e-5);
  }
  for (int i = 0; i < one->parameters().size(); ++i) {
    SCOPED_TRACE(one->parameters()[i].name);
    EXPECT_LT((one->parameters()[i].value - two->parameters()[i].value).cwiseAbs().maxCoeff(),
              1e-5);
  }
  EXPECT_EQ(step2.adam().steps(), 3);
}

// Adam's first step moves every weight with a gradient by lr against its sign (m / sqrt(v) =
// g / |g| after bias correction), whatever the gradient's size: the step ran, once.
TEST(TrainingStepTest, TheFirstStepIsAdamsSignStep) {
  auto net = MakeBehaviorNet<float>("vlstm", {.encoding = 6, .decoder_hidden = 5}, 2);
  auto before = net->Clone();
  const BehaviorBatch batch = SyntheticBehaviorBatch(6, 9);
  TrainingStep step(*net, {.lr = 0.01}, 1, 1e6);  // no clipping
  const double loss = step.Run(batch);
  EXPECT_GT(loss, 0);
  const nn::Parameter<float>& w = net->parameters()[0];  // encoder.weight_ih
  const nn::Parameter<float>& w0 = before->parameters()[0];
  int moved = 0;
  for (Eigen::Index k = 0; k < w.value.size(); ++k) {
    const float g = w.grad.data()[k], delta = w.value.data()[k] - w0.value.data()[k];
    if (std::abs(g) < 1e-6f) continue;
    EXPECT_NEAR(delta, g > 0 ? -0.01f : 0.01f, 1e-4f);
    ++moved;
  }
  EXPECT_GT(moved, w.value.size() / 2);
}

TEST(TrainingStepTest, RefusesBadArgumentsByName) {
  auto net = MakeBehaviorNet<float>("vlstm", {.encoding = 4, .decoder_hidden = 4}, 1);
  EXPECT_THAT([&] { TrainingStep(*net, {}, 3, 5.0); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("threads")));
  EXPECT_THAT([&] { TrainingStep(*net, {}, 1, 0.0); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("clip_norm")));
  TrainingStep step(*net, {}, 2, 5.0);
  EXPECT_THAT([&] { step.Run(SyntheticBehaviorBatch(1, 1)); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("fewer than the 2")));
  const std::vector<float> short_weights = {1, 1};
  EXPECT_THAT([&] { step.Run(SyntheticBehaviorBatch(3, 1), short_weights); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("weights")));
}

TEST(ModelFileTest, OlderFilesUseTheProtocolsVirtualRuleAndUnknownRulesAreRefused) {
  const BehaviorDataset& ds = GeneratedDataset();
  TrainOptions o = Quick("vlstm", 1, 8);
  o.virtual_neighbors = VirtualNeighbors::kMean;
  const std::string path = TempPath("old.safetensors");
  SaveBehaviorModel(path, TrainBehaviorModel(ds, o).model);
  ASSERT_EQ(LoadBehaviorModel(path).normalization.virtual_neighbors, VirtualNeighbors::kMean);

  // Written before the rule was stored: the protocol's rule, the only one there was.
  EditNormalization(path, [](nlohmann::json& n) { n.erase("virtual_neighbors"); });
  EXPECT_EQ(LoadBehaviorModel(path).normalization.virtual_neighbors,
            VirtualNeighbors::kShiftedTarget);

  EditNormalization(path, [](nlohmann::json& n) { n["virtual_neighbors"] = "nearest"; });
  try {
    LoadBehaviorModel(path);
    FAIL() << "expected FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_THAT(e.reason(), HasSubstr("'nearest' is not shifted_target or mean"));
  }
  std::remove(path.c_str());
}

TEST(VirtualNeighborsTest, NamesRoundTrip) {
  for (const VirtualNeighbors rule : {VirtualNeighbors::kShiftedTarget, VirtualNeighbors::kMean}) {
    EXPECT_EQ(ParseVirtualNeighbors(ToString(rule)), rule);
  }
  EXPECT_THROW(ParseVirtualNeighbors(""), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
