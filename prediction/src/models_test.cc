#include "mpdm/prediction/models.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "mpdm/common/error.h"
#include "mpdm/prediction/safetensors.h"

namespace mpdm {
namespace {

using nn::Matrix;
using Md = Matrix<double>;
using ::testing::HasSubstr;

constexpr double kTolerance = 1e-6;

// Small sizes, every one different, so a transposed or mixed-up dimension cannot pass.
BehaviorNetConfig SmallConfig() {
  BehaviorNetConfig c;
  c.frames = 4;
  c.maneuver_features = 3;
  c.connection_features = 2;
  c.neighbors = 3;
  c.encoding = 5;
  c.piu = 6;
  c.niu_hidden = 7;
  c.niu_output = 4;
  c.decoder_hidden = 8;
  c.classes = 3;
  c.embedding = 7;
  c.lstm_encoding = 6;
  c.dynamics_embedding = 5;
  c.social_embedding = 9;
  c.conv1_channels = 8;
  c.conv2_channels = 2;
  c.area_hidden = 11;
  return c;
}

// A batch where vehicles are shared: targets are each other's neighbours and the other rows
// (neighbours, virtual vehicles) are referenced by several targets.
BehaviorBatch RandomBatch(const BehaviorNetConfig& c, int targets, int vehicles,
                          std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&](double lo, double hi) { return nn::UniformDraw(rng, lo, hi); };
  BehaviorBatch b;
  b.maneuver.resize(vehicles, c.frames * c.maneuver_features);
  for (Eigen::Index i = 0; i < b.maneuver.size(); ++i)
    b.maneuver.data()[i] = static_cast<float>(uniform(-1.5, 1.5));
  std::vector<int> rows(static_cast<std::size_t>(vehicles));
  std::iota(rows.begin(), rows.end(), 0);
  for (int i = vehicles - 1; i > 0; --i) std::swap(rows[i], rows[rng() % (i + 1)]);
  b.target_row.assign(rows.begin(), rows.begin() + targets);
  for (int a = 0; a < targets; ++a) {
    for (int j = 0; j < c.neighbors; ++j) {
      int row;
      do {
        row = static_cast<int>(rng() % static_cast<std::uint64_t>(vehicles));
      } while (row == b.target_row[a]);
      b.neighbor_row.push_back(row);
    }
    b.label.push_back(static_cast<int>(rng() % 3));
  }
  b.connection.resize(Eigen::Index{targets} * c.neighbors, c.connection_features);
  for (Eigen::Index i = 0; i < b.connection.size(); ++i)
    b.connection.data()[i] = static_cast<float>(uniform(-1.0, 1.0));
  // The baselines' inputs: a third of the grid cells occupied (by other targets too, and by rows
  // several targets share) and the insertion areas, a lane missing now and then.
  constexpr int kCells = kGridLanes * kGridCells;
  for (int a = 0; a < targets; ++a) {
    for (int g = 0; g < kCells; ++g) {
      const int row = static_cast<int>(rng() % static_cast<std::uint64_t>(vehicles));
      b.grid_row.push_back(uniform(0, 1) < 0.33 && row != b.target_row[a] ? row : -1);
    }
    const bool left = uniform(0, 1) < 0.75, right = uniform(0, 1) < 0.75;
    b.area_valid.insert(b.area_valid.end(), {1.0f, left ? 1.0f : 0.0f, left ? 1.0f : 0.0f,
                                             right ? 1.0f : 0.0f, right ? 1.0f : 0.0f});
  }
  b.areas.resize(Eigen::Index{targets} * kInsertionAreas, kAreaFeatures);
  for (Eigen::Index i = 0; i < b.areas.size(); ++i)
    b.areas.data()[i] = static_cast<float>(uniform(-1.5, 1.5));
  return b;
}

template <typename T>
Matrix<T> Logits(BehaviorNet<T>& net, const BehaviorBatch& batch) {
  Matrix<T> logits;
  net.Forward(batch, logits);
  return logits;
}

// Loss, and the parameter gradients of one Forward/Backward.
template <typename T>
T LossAndGradients(BehaviorNet<T>& net, const BehaviorBatch& batch, const std::vector<T>& w,
                   T denominator = 0) {
  Matrix<T> logits, dlogits;
  net.Forward(batch, logits);
  const T loss = nn::SoftmaxNll<T>(logits, batch.label, &dlogits, w, denominator);
  net.Backward(dlogits);
  return loss;
}

// `invariant`: a parameter the loss cannot depend on (a shift every logit shares), whose gradient
// must vanish.
void ExpectParameterGradients(BehaviorNet<double>& net, const BehaviorBatch& batch,
                              int max_entries = 0, const std::string& invariant = "") {
  std::vector<double> w;
  for (int a = 0; a < batch.num_targets(); ++a) w.push_back(0.5 + 0.25 * a);
  net.parameters().ZeroGrad();
  LossAndGradients(net, batch, w);
  auto loss = [&] {
    Md logits;
    net.Forward(batch, logits);
    return nn::SoftmaxNll<double>(logits, batch.label, nullptr, w);
  };
  nn::ParameterSet<double>& params = net.parameters();
  for (int i = 0; i < params.size(); ++i) {
    const Md analytic = params[i].grad;
    const nn::GradientCheck check =
        nn::CheckGradient(loss, params[i].value, analytic, 1e-5, max_entries, i);
    if (params[i].name == invariant) {
      EXPECT_LT(check.numeric_norm, 1e-9) << params[i].name;
      EXPECT_LT(analytic.norm(), 1e-12) << params[i].name;
      continue;
    }
    if (max_entries > 0 && check.numeric_norm < 1e-7) {
      // A sample of a big tensor can fall on dead units only: then the absolute error counts.
      EXPECT_LT(check.max_abs_error, 1e-11) << params[i].name;
      continue;
    }
    EXPECT_LT(check.relative_error, kTolerance)
        << net.kind() << " " << params[i].name << ": max abs error " << check.max_abs_error
        << ", |numeric| " << check.numeric_norm;
    EXPECT_GT(check.numeric_norm, 0) << params[i].name << ": the check is vacuous";
  }
}

TEST(BehaviorNetTest, FactoryKnowsVbinVlstmAndTheBaselines) {
  EXPECT_THAT(BehaviorNetKinds(),
              ::testing::ElementsAre("vbin", "vlstm", "slstm", "clstm", "simp"));
  for (const std::string& kind : BehaviorNetKinds()) {
    auto net = MakeBehaviorNet<float>(kind);
    EXPECT_EQ(net->kind(), kind);
    // Only the social-pooling baselines read the grid.
    EXPECT_EQ(net->needs_grid(), kind == "slstm" || kind == "clstm") << kind;
  }
  try {
    MakeBehaviorNet<float>("lstm");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("'lstm'"));
    EXPECT_THAT(e.what(), HasSubstr("vbin, vlstm, slstm, clstm, simp"));
  }
  BehaviorNetConfig bad;
  bad.piu = 0;
  EXPECT_THROW(MakeBehaviorNet<float>("vbin", bad), std::invalid_argument);
}

TEST(BehaviorNetTest, VbinHasTheSizesOfTableTwo) {
  auto net = MakeBehaviorNet<float>("vbin");
  const std::vector<std::tuple<std::string, int, int>> expected = {
      {"encoder.weight_ih", 144, 6},  // GRU r = 48 over 6 features, 3 gates
      {"encoder.weight_hh", 144, 48},
      {"encoder.bias_ih", 1, 144},
      {"encoder.bias_hh", 1, 144},
      {"fc0.weight", 64, 102},  // PIU 102 -> 64
      {"fc0.bias", 1, 64},
      {"fc1.weight", 400, 512},  // NIU 512 -> 400 -> 400 -> 48
      {"fc1.bias", 1, 400},
      {"fc2.weight", 400, 400},
      {"fc2.bias", 1, 400},
      {"fc3.weight", 48, 400},
      {"fc3.bias", 1, 48},
      {"fc4.weight", 48, 96},  // decoder 96 -> 48 -> 3
      {"fc4.bias", 1, 48},
      {"fc5.weight", 3, 48},
      {"fc5.bias", 1, 3},
  };
  const nn::ParameterSet<float>& p = net->parameters();
  ASSERT_EQ(p.size(), static_cast<int>(expected.size()));
  for (int i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p[i].name, std::get<0>(expected[i]));
    EXPECT_EQ(p[i].value.rows(), std::get<1>(expected[i])) << p[i].name;
    EXPECT_EQ(p[i].value.cols(), std::get<2>(expected[i])) << p[i].name;
  }
  EXPECT_EQ(p.NumScalars(), 404307);
  const BehaviorBatch batch = RandomBatch(net->config(), 5, 14, 1);
  const Matrix<float> logits = Logits(*net, batch);
  EXPECT_EQ(logits.rows(), 5);
  EXPECT_EQ(logits.cols(), 3);
  EXPECT_TRUE(logits.allFinite());
}

TEST(BehaviorNetTest, VlstmIsTheEncoderAndDecoderWithoutInteraction) {
  auto net = MakeBehaviorNet<float>("vlstm");
  const nn::ParameterSet<float>& p = net->parameters();
  ASSERT_EQ(p.size(), 8);
  EXPECT_EQ(p[1].name, "encoder.weight_hh");
  EXPECT_EQ(p[1].value.cols(), 48);
  EXPECT_EQ(p[4].name, "fc4.weight");
  EXPECT_EQ(p[4].value.rows(), 48);
  EXPECT_EQ(p[4].value.cols(), 48);
  EXPECT_EQ(p[6].name, "fc5.weight");
  EXPECT_EQ(p[6].value.rows(), 3);
  EXPECT_EQ(p[6].value.cols(), 48);
  EXPECT_EQ(p.NumScalars(), 10563);
  // It reads neither neighbours nor connections.
  BehaviorBatch batch = RandomBatch(net->config(), 3, 9, 2);
  const Matrix<float> logits = Logits(*net, batch);
  batch.neighbor_row.clear();
  batch.connection.resize(0, 6);
  EXPECT_EQ(Logits(*net, batch), logits);
}

TEST(BehaviorNetTest, VbinGradientCheck) {
  for (bool niu_relu : {true, false}) {
    BehaviorNetConfig c = SmallConfig();
    c.niu_output_relu = niu_relu;
    auto net = MakeBehaviorNet<double>("vbin", c, 3);
    // 4 targets, 7 vehicles, 3 neighbours each: every row is referenced several times.
    ExpectParameterGradients(*net, RandomBatch(c, 4, 7, 4));
  }
}

TEST(BehaviorNetTest, VlstmGradientCheck) {
  auto net = MakeBehaviorNet<double>("vlstm", SmallConfig(), 5);
  ExpectParameterGradients(*net, RandomBatch(SmallConfig(), 4, 7, 6));
}

// Biases start at zero, so an empty grid window puts a convolution's output exactly on the ReLU's
// kink, where a central difference sees half a slope: trained biases are not zero, test ones
// should not be either.
void RandomizeBiases(BehaviorNet<double>& net, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  nn::ParameterSet<double>& p = net.parameters();
  for (int i = 0; i < p.size(); ++i) {
    if (!p[i].name.ends_with("bias") && !p[i].name.ends_with("bias_ih")) continue;
    for (Eigen::Index k = 0; k < p[i].value.size(); ++k)
      p[i].value.data()[k] = nn::UniformDraw(rng, -0.2, 0.2);
  }
}

// SIMP's area_score.bias shifts every area's score alike, which the area softmax cancels.
std::string InvariantOf(const std::string& kind) { return kind == "simp" ? "area_score.bias" : ""; }

TEST(BehaviorNetTest, BaselinesGradientCheck) {
  // 4 targets, 7 vehicles: grid occupants shared between targets and targets in others' grids.
  for (const std::string kind : {"slstm", "clstm", "simp"}) {
    auto net = MakeBehaviorNet<double>(kind, SmallConfig(), 26);
    RandomizeBiases(*net, 26);
    SCOPED_TRACE(kind);
    ExpectParameterGradients(*net, RandomBatch(SmallConfig(), 4, 7, 27), 0, InvariantOf(kind));
  }
}

TEST(BehaviorNetTest, BaselinesGradientCheckAtDefaultSizesOnASample) {
  for (const std::string kind : {"slstm", "clstm", "simp"}) {
    auto net = MakeBehaviorNet<double>(kind, BehaviorNetConfig{}, 28);
    RandomizeBiases(*net, 28);
    SCOPED_TRACE(kind);
    ExpectParameterGradients(*net, RandomBatch(net->config(), 3, 9, 29), /*max_entries=*/12,
                             InvariantOf(kind));
  }
}

TEST(BehaviorNetTest, ClstmAndSlstmHaveDeosSizes) {
  const std::map<std::string, std::vector<std::tuple<std::string, int, int>>> expected = {
      {"clstm",
       {{"ip_emb.weight", 32, 6},
        {"ip_emb.bias", 1, 32},
        {"enc_lstm.weight_ih", 256, 32},  // LSTM 64, 4 gates
        {"enc_lstm.weight_hh", 256, 64},
        {"enc_lstm.bias_ih", 1, 256},
        {"enc_lstm.bias_hh", 1, 256},
        {"dyn_emb.weight", 32, 64},
        {"dyn_emb.bias", 1, 32},
        {"op_lat.weight", 3, 112},  // 16 channels x 5 pooled rows + 32
        {"op_lat.bias", 1, 3},
        {"soc_conv.weight", 64, 576},  // 64 x 64 x 3 x 3
        {"soc_conv.bias", 1, 64},
        {"conv_3x1.weight", 16, 192},  // 16 x 64 x 3 x 1
        {"conv_3x1.bias", 1, 16}}},
      {"slstm",
       {{"ip_emb.weight", 32, 6},
        {"ip_emb.bias", 1, 32},
        {"enc_lstm.weight_ih", 256, 32},
        {"enc_lstm.weight_hh", 256, 64},
        {"enc_lstm.bias_ih", 1, 256},
        {"enc_lstm.bias_hh", 1, 256},
        {"dyn_emb.weight", 32, 64},
        {"dyn_emb.bias", 1, 32},
        {"op_lat.weight", 3, 112},
        {"op_lat.bias", 1, 3},
        {"soc_fc.weight", 80, 2496},  // 64 x 13 x 3 flattened
        {"soc_fc.bias", 1, 80}}},
  };
  for (const auto& [kind, shapes] : expected) {
    auto net = MakeBehaviorNet<float>(kind);
    const nn::ParameterSet<float>& p = net->parameters();
    ASSERT_EQ(p.size(), static_cast<int>(shapes.size())) << kind;
    for (int i = 0; i < p.size(); ++i) {
      EXPECT_EQ(p[i].name, std::get<0>(shapes[i])) << kind;
      EXPECT_EQ(p[i].value.rows(), std::get<1>(shapes[i])) << kind << " " << p[i].name;
      EXPECT_EQ(p[i].value.cols(), std::get<2>(shapes[i])) << kind << " " << p[i].name;
    }
  }
}

TEST(BehaviorNetTest, SocialPoolingReadsTheGridAndOnlyTheGrid) {
  for (const std::string kind : {"slstm", "clstm"}) {
    auto net = MakeBehaviorNet<double>(kind, SmallConfig(), 30);
    BehaviorBatch batch = RandomBatch(SmallConfig(), 3, 9, 31);
    const Md logits = Logits(*net, batch);
    // Neighbour slots and connections are VBIN's: changing them changes nothing.
    BehaviorBatch other = batch;
    std::reverse(other.neighbor_row.begin(), other.neighbor_row.end());
    other.connection.setZero();
    EXPECT_EQ(Logits(*net, other), logits) << kind;
    // Emptying target 0's grid changes target 0's logits only.
    other = batch;
    std::fill(other.grid_row.begin(), other.grid_row.begin() + kGridLanes * kGridCells, -1);
    const Md emptied = Logits(*net, other);
    EXPECT_GT((emptied.row(0) - logits.row(0)).cwiseAbs().maxCoeff(), 1e-9) << kind;
    EXPECT_EQ(emptied.bottomRows(2), logits.bottomRows(2)) << kind;
    // A batch gathered without the grid is refused with the reason.
    other.grid_row.clear();
    try {
      Logits(*net, other);
      ADD_FAILURE() << kind;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("batch.grid_row")) << kind;
    }
  }
}

TEST(BehaviorNetTest, SimpIsTheAreaSoftmaxSummedPerBehaviour) {
  auto net = MakeBehaviorNet<double>("simp", SmallConfig(), 32);
  BehaviorBatch batch = RandomBatch(SmallConfig(), 4, 7, 33);
  batch.area_valid = {1, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1};
  Md p;
  nn::Softmax<double>(Logits(*net, batch), p);
  // The shared network by hand from its parameters, the softmax over the valid areas and the
  // sums LK = area 0, LCL = areas 1-2, LCR = areas 3-4.
  const nn::ParameterSet<double>& w = net->parameters();
  auto layer = [&](const Md& x, int i, bool relu) {
    Md y = x * w[i].value.transpose();
    y.rowwise() += w[i + 1].value.row(0);
    return relu ? Md(y.cwiseMax(0.0)) : y;
  };
  const Md score = layer(layer(layer(batch.areas.cast<double>(), 0, true), 2, true), 4, false);
  for (int a = 0; a < 4; ++a) {
    double z = 0;
    std::array<double, 3> sum{};
    for (int k = 0; k < 5; ++k) {
      const double e = batch.area_valid[a * 5 + k] > 0 ? std::exp(score(a * 5 + k, 0)) : 0;
      z += e;
      sum[static_cast<std::size_t>(kAreaBehavior[k])] += e;
    }
    for (int b = 0; b < 3; ++b) EXPECT_NEAR(p(a, b), sum[b] / z, 1e-8) << a << " " << b;
  }
  EXPECT_LT(p(1, 1), 1e-8);  // target 1 has no left lane
  EXPECT_LT(p(2, 2), 1e-8);  // target 2 has no right lane
  batch.area_valid.pop_back();
  EXPECT_THROW(Logits(*net, batch), std::invalid_argument);
  BehaviorNetConfig two = SmallConfig();
  two.classes = 2;
  EXPECT_THROW(MakeBehaviorNet<double>("simp", two), std::invalid_argument);
}

TEST(BehaviorNetTest, VbinGradientCheckAtTableTwoSizesOnASample) {
  auto net = MakeBehaviorNet<double>("vbin", BehaviorNetConfig{}, 7);
  ExpectParameterGradients(*net, RandomBatch(net->config(), 3, 7, 8), /*max_entries=*/12);
}

// Every reference to a vehicle given its own copy of the row: the same logits and gradients
// prove that the shared encoding's gradient is the sum over all targets that use it.
BehaviorBatch Unshare(const BehaviorBatch& b) {
  BehaviorBatch out = b;
  std::vector<int> rows;
  for (int& r : out.target_row) {
    rows.push_back(r);
    r = static_cast<int>(rows.size()) - 1;
  }
  for (int& r : out.neighbor_row) {
    rows.push_back(r);
    r = static_cast<int>(rows.size()) - 1;
  }
  out.maneuver = b.maneuver(rows, Eigen::all);
  return out;
}

TEST(BehaviorNetTest, SharedVehiclesAreEncodedOnceAndTheirGradientsSummed) {
  const BehaviorNetConfig c = SmallConfig();
  auto shared = MakeBehaviorNet<double>("vbin", c, 9);
  auto unshared = shared->Clone();
  const BehaviorBatch batch = RandomBatch(c, 5, 6, 10);
  const BehaviorBatch copies = Unshare(batch);
  ASSERT_EQ(copies.num_vehicles(), 5 + 5 * c.neighbors);
  const std::vector<double> w;
  const double l1 = LossAndGradients(*shared, batch, w);
  const double l2 = LossAndGradients(*unshared, copies, w);
  EXPECT_NEAR(l1, l2, 1e-14);
  for (int i = 0; i < shared->parameters().size(); ++i) {
    const Md& g1 = shared->parameters()[i].grad;
    const Md& g2 = unshared->parameters()[i].grad;
    EXPECT_LT((g1 - g2).norm(), 1e-12 * std::max(1.0, g2.norm())) << shared->parameters()[i].name;
  }
}

TEST(BehaviorNetTest, VbinIsInvariantToTheOrderOfVehicleRows) {
  const BehaviorNetConfig c = SmallConfig();
  auto net = MakeBehaviorNet<double>("vbin", c, 11);
  const BehaviorBatch batch = RandomBatch(c, 4, 9, 12);
  std::vector<int> perm(9);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937_64 rng(13);
  for (int i = 8; i > 0; --i) std::swap(perm[i], perm[rng() % (i + 1)]);
  BehaviorBatch permuted = batch;
  for (int v = 0; v < 9; ++v) permuted.maneuver.row(perm[v]) = batch.maneuver.row(v);
  for (int& r : permuted.target_row) r = perm[r];
  for (int& r : permuted.neighbor_row) r = perm[r];
  const Md a = Logits(*net, batch), b = Logits(*net, permuted);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  // The same at Table II sizes.
  auto big = MakeBehaviorNet<double>("vbin", BehaviorNetConfig{}, 14);
  const BehaviorBatch bb = RandomBatch(big->config(), 4, 9, 15);
  BehaviorBatch bp = bb;
  for (int v = 0; v < 9; ++v) bp.maneuver.row(perm[v]) = bb.maneuver.row(v);
  for (int& r : bp.target_row) r = perm[r];
  for (int& r : bp.neighbor_row) r = perm[r];
  EXPECT_LT((Logits(*big, bb) - Logits(*big, bp)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(BehaviorNetTest, UnreferencedRowsChangeNothing) {
  const BehaviorNetConfig c = SmallConfig();
  auto net = MakeBehaviorNet<double>("vbin", c, 16);
  const BehaviorBatch batch = RandomBatch(c, 3, 6, 17);
  // Grid occupants seen only by other models: rows no target or neighbour refers to.
  BehaviorBatch extra = batch;
  extra.maneuver.resize(10, batch.maneuver.cols());
  extra.maneuver.setConstant(100.0f);
  std::vector<int> where = {0, 2, 3, 5, 7, 9};  // old row v -> new row where[v]
  for (int v = 0; v < 6; ++v) extra.maneuver.row(where[v]) = batch.maneuver.row(v);
  for (int& r : extra.target_row) r = where[r];
  for (int& r : extra.neighbor_row) r = where[r];
  EXPECT_LT((Logits(*net, batch) - Logits(*net, extra)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(BehaviorNetTest, DeterministicGivenTheSeed) {
  for (const std::string& kind : BehaviorNetKinds()) {
    auto a = MakeBehaviorNet<float>(kind, BehaviorNetConfig{}, 42);
    auto b = MakeBehaviorNet<float>(kind, BehaviorNetConfig{}, 42);
    auto other = MakeBehaviorNet<float>(kind, BehaviorNetConfig{}, 43);
    for (int i = 0; i < a->parameters().size(); ++i) {
      EXPECT_EQ(a->parameters()[i].value, b->parameters()[i].value) << kind;
    }
    EXPECT_NE(a->parameters()[0].value, other->parameters()[0].value) << kind;
    const BehaviorBatch batch = RandomBatch(a->config(), 6, 15, 18);
    const Matrix<float> la = Logits(*a, batch);
    EXPECT_EQ(la, Logits(*b, batch)) << kind;
    EXPECT_EQ(la, Logits(*a, batch)) << kind;  // no state carried between calls
    a->set_training(false);
    EXPECT_EQ(la, Logits(*a, batch)) << kind;  // inference mode computes the same
    EXPECT_THROW(a->Backward(Matrix<float>::Zero(6, 3)), std::logic_error);
    EXPECT_EQ(la, Logits(*a->Clone(), batch)) << kind;
  }
}

TEST(BehaviorNetTest, ReplicasOnHalfBatchesSumToTheWholeBatchGradient) {
  const BehaviorNetConfig c = SmallConfig();
  for (const std::string& kind : BehaviorNetKinds()) {
    auto whole = MakeBehaviorNet<double>(kind, c, 19);
    auto first = whole->Clone();
    auto second = whole->Clone();
    const BehaviorBatch batch = RandomBatch(c, 6, 11, 20);
    const std::vector<double> w = {1, 2, 0.5, 1, 3, 1.5};
    const double denominator = 9;  // sum of all weights
    const double loss = LossAndGradients(*whole, batch, w);

    const BehaviorBatch part1 = SubBatch(batch, 0, 3), part2 = SubBatch(batch, 3, 3);
    const std::vector<double> w1(w.begin(), w.begin() + 3), w2(w.begin() + 3, w.end());
    double loss1 = 0, loss2 = 0;
    std::thread t1([&] { loss1 = LossAndGradients(*first, part1, w1, denominator); });
    std::thread t2([&] { loss2 = LossAndGradients(*second, part2, w2, denominator); });
    t1.join();
    t2.join();
    first->parameters().AddGradientsFrom(second->parameters());
    EXPECT_NEAR(loss1 + loss2, loss, 1e-14) << kind;
    for (int i = 0; i < whole->parameters().size(); ++i) {
      const Md& g = whole->parameters()[i].grad;
      EXPECT_LT((first->parameters()[i].grad - g).norm(), 1e-12 * std::max(1.0, g.norm()))
          << kind << " " << whole->parameters()[i].name;
    }
  }
}

TEST(SubBatchTest, KeepsOnlyTheReferencedRowsInOrder) {
  BehaviorNetConfig c = SmallConfig();
  BehaviorBatch b = RandomBatch(c, 3, 8, 21);
  b.grid_row.assign(3 * 2, -1);
  b.grid_row[2] = 7;  // target 1, cell 0
  b.area_valid = {1, 0, 1, 1, 1, 0};
  b.areas.resize(6, 2);
  b.areas.setRandom();
  const BehaviorBatch s = SubBatch(b, 1, 1);
  ASSERT_EQ(s.num_targets(), 1);
  std::vector<int> used = {b.target_row[1], b.neighbor_row[3], b.neighbor_row[4], b.neighbor_row[5],
                           7};
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  ASSERT_EQ(s.num_vehicles(), static_cast<int>(used.size()));
  EXPECT_EQ(s.maneuver.row(s.target_row[0]), b.maneuver.row(b.target_row[1]));
  for (int j = 0; j < 3; ++j)
    EXPECT_EQ(s.maneuver.row(s.neighbor_row[j]), b.maneuver.row(b.neighbor_row[3 + j]));
  EXPECT_EQ(s.connection, b.connection.middleRows(3, 3));
  EXPECT_EQ(s.grid_row, (std::vector<int>{static_cast<int>(used.size()) - 1, -1}));
  EXPECT_EQ(s.area_valid, (std::vector<float>{1, 1}));
  EXPECT_EQ(s.areas, b.areas.middleRows(2, 2));
  EXPECT_EQ(s.label, std::vector<int>{b.label[1]});
  EXPECT_THROW(SubBatch(b, 2, 2), std::invalid_argument);
}

TEST(BehaviorNetTest, RejectsBatchesThatDoNotFit) {
  const BehaviorNetConfig c = SmallConfig();
  auto net = MakeBehaviorNet<float>("vbin", c, 22);
  Matrix<float> logits;
  BehaviorBatch b = RandomBatch(c, 2, 5, 23);
  b.neighbor_row[1] = 5;
  EXPECT_THROW(net->Forward(b, logits), std::invalid_argument);
  b = RandomBatch(c, 2, 5, 23);
  b.neighbor_row.pop_back();
  EXPECT_THROW(net->Forward(b, logits), std::invalid_argument);
  b = RandomBatch(c, 2, 5, 23);
  b.maneuver.conservativeResize(5, 11);
  EXPECT_THROW(net->Forward(b, logits), std::invalid_argument);
  b = RandomBatch(c, 2, 5, 23);
  b.target_row[0] = -1;
  EXPECT_THROW(net->Forward(b, logits), std::invalid_argument);
  // No targets: no logits, and Backward of nothing is fine.
  BehaviorBatch empty;
  empty.maneuver.resize(0, c.frames * c.maneuver_features);
  empty.connection.resize(0, c.connection_features);
  net->Forward(empty, logits);
  EXPECT_EQ(logits.rows(), 0);
  net->Backward(Matrix<float>(0, 3));
}

TEST(ConfigTest, JsonRoundTrip) {
  BehaviorNetConfig c = SmallConfig();
  c.niu_output_relu = false;
  EXPECT_EQ(ConfigFromJson(ConfigToJson(c)), c);
  EXPECT_EQ(ConfigFromJson("{}"), BehaviorNetConfig{});
  EXPECT_THROW(ConfigFromJson("{\"piu\": -1}"), std::invalid_argument);
  // A hostile file's sizes are refused before anything is allocated.
  EXPECT_EQ(ConfigFromJson("{\"niu_hidden\": 1024}").niu_hidden, 1024);
  try {
    ConfigFromJson("{\"niu_hidden\": 1048576}");
    ADD_FAILURE() << "a layer of 2^20 units was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("niu_hidden"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("up to 1024"));
  }
  EXPECT_THROW(ConfigFromJson("{\"neighbors\": 65}"), std::invalid_argument);
  EXPECT_THROW(ConfigFromJson("{\"pui\": 64}"), std::invalid_argument);
  EXPECT_THROW(ConfigFromJson("[1]"), std::invalid_argument);
  EXPECT_THROW(ConfigFromJson("{"), std::invalid_argument);
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "models_test_" + std::to_string(::getpid()) + "_" + name;
}

TEST(ModelFileTest, SaveAndLoadReproduceTheLogits) {
  for (const std::string& kind : BehaviorNetKinds()) {
    auto net = MakeBehaviorNet<float>(kind, BehaviorNetConfig{}, 24);
    const std::string path = TempPath(kind + ".safetensors");
    SaveBehaviorNet(path, *net, {{"training_data_sha256", "abc"}, {"epochs", "3"}});
    std::map<std::string, std::string> metadata;
    auto loaded = LoadBehaviorNet(path, &metadata);
    EXPECT_EQ(loaded->kind(), kind);
    EXPECT_EQ(loaded->config(), net->config());
    EXPECT_EQ(metadata.at("epochs"), "3");
    EXPECT_EQ(metadata.at("mpdm.kind"), kind);
    const BehaviorBatch batch = RandomBatch(net->config(), 4, 10, 25);
    EXPECT_EQ(Logits(*loaded, batch), Logits(*net, batch));
    std::remove(path.c_str());
  }
  auto net = MakeBehaviorNet<float>("vbin");
  EXPECT_THROW(SaveBehaviorNet(TempPath("x"), *net, {{"mpdm.kind", "vlstm"}}),
               std::invalid_argument);
}

TEST(ModelFileTest, RefusesAFileOfAnotherModel) {
  auto vbin = MakeBehaviorNet<float>("vbin");
  const std::string path = TempPath("vbin_for_mismatch.safetensors");
  SaveBehaviorNet(path, *vbin);
  BehaviorNetConfig smaller;
  smaller.piu = 32;
  auto other = MakeBehaviorNet<float>("vbin", smaller);
  try {
    LoadParameters(path, other->parameters());
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_THAT(e.reason(), HasSubstr("'fc0.weight' has shape [64, 102]"));
    EXPECT_THAT(e.reason(), HasSubstr("expects [32, 102]"));
  }
  auto vlstm = MakeBehaviorNet<float>("vlstm");
  try {
    LoadParameters(path, vlstm->parameters());
    FAIL();
  } catch (const FileError& e) {
    EXPECT_THAT(e.reason(), HasSubstr("'fc4.weight' has shape [48, 96]"));
  }
  std::remove(path.c_str());
}

}  // namespace
}  // namespace mpdm
