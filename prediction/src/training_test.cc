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

namespace mpdm {
namespace {

using ::testing::HasSubstr;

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

// Rewrites the "normalization" metadata of a model file through `edit`.
void EditNormalization(const std::string& path, const auto& edit) {
  Safetensors file = ReadSafetensors(path);
  nlohmann::json n = nlohmann::json::parse(file.metadata.at("normalization"));
  edit(n);
  file.metadata["normalization"] = n.dump();
  WriteSafetensors(path, file);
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
