#include "mpdm/prediction/nn.h"

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mpdm::nn {
namespace {

using Md = Matrix<double>;

constexpr double kTolerance = 1e-6;  // relative error of a gradient against central differences

Md RandomMatrix(int rows, int cols, std::mt19937_64& rng, double scale = 1.0) {
  Md m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = UniformDraw(rng, -scale, scale);
  return m;
}

// sum(G .* Y): a loss whose gradient w.r.t. Y is G, so every output entry matters differently.
double Contract(const Md& g, const Md& y) { return (g.array() * y.array()).sum(); }

void ExpectGradient(const std::function<double()>& loss, Md& x, const Md& analytic,
                    const std::string& what) {
  const GradientCheck check = CheckGradient(loss, x, analytic);
  EXPECT_LT(check.relative_error, kTolerance)
      << what << ": max abs error " << check.max_abs_error << ", |numeric| " << check.numeric_norm;
  EXPECT_GT(check.numeric_norm, 0) << what << ": the check is vacuous";
}

TEST(ParameterSetTest, KeepsOrderAndRejectsDuplicateNames) {
  ParameterSet<double> set;
  set.Add("b", 2, 3);
  set.Add("a", 1, 4);
  ASSERT_EQ(set.size(), 2);
  EXPECT_EQ(set[0].name, "b");
  EXPECT_EQ(set[1].name, "a");
  EXPECT_EQ(set.NumScalars(), 10);
  EXPECT_EQ(set.Find("a"), &set[1]);
  EXPECT_EQ(set.Find("c"), nullptr);
  EXPECT_THROW(set.Add("a", 1, 1), std::invalid_argument);
  EXPECT_THROW(set.Add("", 1, 1), std::invalid_argument);
  // Addresses survive a move of the set (layers keep pointers).
  Parameter<double>* a = &set[1];
  ParameterSet<double> moved = std::move(set);
  EXPECT_EQ(&moved[1], a);
}

TEST(ParameterSetTest, ReplicasCopyValuesAndSumGradients) {
  ParameterSet<float> main, replica;
  for (ParameterSet<float>* s : {&main, &replica}) {
    s->Add("w", 2, 2);
    s->Add("b", 1, 2);
  }
  main[0].value << 1, 2, 3, 4;
  main[0].grad.setConstant(1);
  replica.CopyValuesFrom(main);
  EXPECT_EQ(replica[0].value, main[0].value);
  EXPECT_EQ(replica[0].grad, Matrix<float>::Zero(2, 2));  // gradients are not copied
  replica[0].grad.setConstant(2);
  replica[1].grad.setConstant(5);
  main.AddGradientsFrom(replica);
  EXPECT_EQ(main[0].grad, Matrix<float>::Constant(2, 2, 3));
  EXPECT_EQ(main[1].grad, Matrix<float>::Constant(1, 2, 5));
  // Across scalars (float training weights into a double model).
  ParameterSet<double> d;
  d.Add("w", 2, 2);
  d.Add("b", 1, 2);
  d.CopyValuesFrom(main);
  EXPECT_EQ(d[0].value(1, 0), 3.0);

  ParameterSet<float> other;
  other.Add("w", 2, 3);
  other.Add("b", 1, 2);
  EXPECT_THROW(other.CopyValuesFrom(main), std::invalid_argument);
  EXPECT_THROW(main.AddGradientsFrom(other), std::invalid_argument);
}

TEST(InitTest, XavierAndHeBoundsAndSeedDeterminism) {
  auto make = [](std::uint64_t seed, Init init) {
    ParameterSet<float> params;
    std::mt19937_64 rng(seed);
    Linear<float> fc(params, "fc", 400, 100, init, rng);
    return Matrix<float>(fc.weight().value);
  };
  const Matrix<float> xavier = make(7, Init::kXavier), he = make(7, Init::kHe);
  const double xavier_bound = std::sqrt(6.0 / 500), he_bound = std::sqrt(6.0 / 400);
  EXPECT_LE(xavier.cwiseAbs().maxCoeff(), xavier_bound);
  EXPECT_GT(xavier.cwiseAbs().maxCoeff(), 0.99 * xavier_bound);
  EXPECT_LE(he.cwiseAbs().maxCoeff(), he_bound);
  EXPECT_GT(he.cwiseAbs().maxCoeff(), 0.99 * he_bound);
  EXPECT_NEAR(xavier.mean(), 0, 0.01 * xavier_bound);
  EXPECT_EQ(make(7, Init::kHe), he);  // same seed: bitwise the same
  EXPECT_NE(make(8, Init::kHe), he);
}

TEST(LinearTest, ForwardIsAffine) {
  ParameterSet<double> params;
  std::mt19937_64 rng(1);
  Linear<double> fc(params, "fc", 2, 3, Init::kXavier, rng);
  fc.weight().value << 1, 2, 3, 4, 5, 6;
  fc.bias().value << 0.5, -1, 2;
  Md x(2, 2), y;
  x << 1, -1, 2, 0.5;
  fc.Forward(x, y);
  Md expected(2, 3);
  expected << -0.5, -2, 1, 3.5, 7, 15;
  EXPECT_TRUE(y.isApprox(expected, 1e-15)) << y;
  EXPECT_THROW(fc.Forward(Md::Zero(2, 3), y), std::invalid_argument);
}

TEST(LinearTest, GradientsOfWeightsBiasAndInput) {
  ParameterSet<double> params;
  std::mt19937_64 rng(2);
  Linear<double> fc(params, "fc", 5, 3, Init::kXavier, rng);
  fc.bias().value = RandomMatrix(1, 3, rng);
  Md x = RandomMatrix(4, 5, rng), g = RandomMatrix(4, 3, rng), y, dx;
  auto loss = [&] {
    Md out;
    fc.Forward(x, out);
    return Contract(g, out);
  };
  fc.Forward(x, y);
  params.ZeroGrad();
  fc.Backward(g, &dx);
  const Md dw = fc.weight().grad, db = fc.bias().grad;
  ExpectGradient(loss, fc.weight().value, dw, "weight");
  ExpectGradient(loss, fc.bias().value, db, "bias");
  ExpectGradient(loss, x, dx, "input");
}

TEST(LinearTest, BackwardAccumulates) {
  ParameterSet<double> params;
  std::mt19937_64 rng(3);
  Linear<double> fc(params, "fc", 3, 2, Init::kHe, rng);
  const Md x = RandomMatrix(4, 3, rng), g = RandomMatrix(4, 2, rng);
  Md y;
  fc.Forward(x, y);
  fc.Backward(g, nullptr);
  const Md once = fc.weight().grad;
  fc.Forward(x, y);
  fc.Backward(g, nullptr);
  EXPECT_TRUE(fc.weight().grad.isApprox(2 * once, 1e-15));
}

TEST(LinearTest, InferenceModeSkipsCachesAndRefusesBackward) {
  ParameterSet<float> params;
  std::mt19937_64 rng(4);
  Linear<float> fc(params, "fc", 3, 2, Init::kHe, rng);
  fc.set_training(false);
  Matrix<float> y;
  fc.Forward(Matrix<float>::Ones(2, 3), y);
  EXPECT_THROW(fc.Backward(Matrix<float>::Ones(2, 2), nullptr), std::logic_error);
}

TEST(ReluTest, ForwardInPlaceAndGradient) {
  std::mt19937_64 rng(5);
  Md x = RandomMatrix(4, 6, rng);
  // Keep the inputs off the kink, where the finite difference would straddle it.
  x = x.unaryExpr([](double v) { return v >= 0 ? v + 0.1 : v - 0.1; });
  const Md g = RandomMatrix(4, 6, rng);
  Relu<double> relu;
  Md y = x;
  relu.Forward(y, y);  // in place
  EXPECT_EQ(y, x.cwiseMax(0.0));
  Md dx;
  relu.Backward(g, dx);
  auto loss = [&] {
    Relu<double> probe;
    Md out;
    probe.Forward(x, out);
    return Contract(g, out);
  };
  ExpectGradient(loss, x, dx, "input");
  Md dy = g;
  relu.Backward(dy, dy);  // in place
  EXPECT_EQ(dy, dx);
}

TEST(GruTest, MatchesTheGateEquationsByHand) {
  // One input, one hidden unit, two steps: the PyTorch convention, with r applied to
  // (W_hn h + b_hn) and h' = (1 - z) n + z h.
  ParameterSet<double> params;
  std::mt19937_64 rng(6);
  Gru<double> gru(params, "gru", 1, 1, rng);
  auto& w_ih = params[0].value;  // r, z, n
  auto& w_hh = params[1].value;
  auto& b_ih = params[2].value;
  auto& b_hh = params[3].value;
  w_ih << 0.5, -0.3, 0.8;
  w_hh << 0.2, 0.7, -0.6;
  b_ih << 0.1, 0.2, -0.1;
  b_hh << -0.2, 0.05, 0.3;
  Md x(1, 2), h;
  x << 1.5, -0.7;
  gru.Forward(x, 2, h);
  auto sigma = [](double v) { return 1 / (1 + std::exp(-v)); };
  double state = 0;
  for (double in : {1.5, -0.7}) {
    const double r = sigma(0.5 * in + 0.1 + 0.2 * state - 0.2);
    const double z = sigma(-0.3 * in + 0.2 + 0.7 * state + 0.05);
    const double n = std::tanh(0.8 * in - 0.1 + r * (-0.6 * state + 0.3));
    state = (1 - z) * n + z * state;
  }
  EXPECT_NEAR(h(0, 0), state, 1e-15);
}

TEST(GruTest, GradientsThroughTimeOfParametersAndInputs) {
  const int batch = 3, in = 3, hidden = 4, steps = 5;
  ParameterSet<double> params;
  std::mt19937_64 rng(7);
  Gru<double> gru(params, "gru", in, hidden, rng);
  ASSERT_EQ(params.size(), 4);
  EXPECT_EQ(params[0].name, "gru.weight_ih");
  EXPECT_EQ(params[0].value.rows(), 3 * hidden);
  EXPECT_EQ(params[1].name, "gru.weight_hh");
  EXPECT_EQ(params[2].name, "gru.bias_ih");
  EXPECT_EQ(params[3].name, "gru.bias_hh");
  Md x = RandomMatrix(batch, steps * in, rng, 2.0);
  const Md g_last = RandomMatrix(batch, hidden, rng);
  const Md g_all = RandomMatrix(batch, steps * hidden, rng);
  // The loss reads the last state and every state, so both gradient paths are exercised.
  auto loss = [&] {
    Md last, every;
    gru.Forward(x, steps, last, &every);
    return Contract(g_last, last) + Contract(g_all, every);
  };
  Md h, h_all, dx;
  gru.Forward(x, steps, h, &h_all);
  EXPECT_EQ(h, h_all.rightCols(hidden));
  params.ZeroGrad();
  gru.Backward(g_last, &g_all, &dx);
  std::vector<Md> analytic;
  for (int i = 0; i < params.size(); ++i) analytic.push_back(params[i].grad);
  for (int i = 0; i < params.size(); ++i)
    ExpectGradient(loss, params[i].value, analytic[i], params[i].name);
  ExpectGradient(loss, x, dx, "input");
}

TEST(GruTest, ListOfStepsEqualsFrameMajor) {
  const int batch = 2, in = 2, hidden = 3, steps = 4;
  ParameterSet<double> params;
  std::mt19937_64 rng(8);
  Gru<double> gru(params, "gru", in, hidden, rng);
  const Md x = RandomMatrix(batch, steps * in, rng);
  std::vector<Md> xs;
  for (int t = 0; t < steps; ++t) xs.push_back(x.middleCols(t * in, in));
  const Md g = RandomMatrix(batch, hidden, rng);
  Md h1, h2, dx;
  gru.Forward(x, steps, h1);
  gru.Backward(g, nullptr, &dx);
  const Md grad1 = params[1].grad;
  params.ZeroGrad();
  std::vector<Md> dxs;
  gru.ForwardSteps(xs, h2);
  gru.BackwardSteps(g, nullptr, &dxs);
  EXPECT_EQ(h1, h2);
  EXPECT_EQ(params[1].grad, grad1);
  ASSERT_EQ(dxs.size(), static_cast<std::size_t>(steps));
  for (int t = 0; t < steps; ++t) EXPECT_EQ(dxs[t], dx.middleCols(t * in, in));
}

TEST(GruTest, FloatAgreesWithDouble) {
  ParameterSet<double> pd;
  ParameterSet<float> pf;
  std::mt19937_64 rd(9), rf(9);
  Gru<double> gd(pd, "gru", 6, 8, rd);
  Gru<float> gf(pf, "gru", 6, 8, rf);
  std::mt19937_64 rng(10);
  const Md x = RandomMatrix(5, 20 * 6, rng);
  Md hd;
  Matrix<float> hf;
  gd.Forward(x, 20, hd);
  gf.Forward(x.cast<float>(), 20, hf);
  EXPECT_LT((hf.cast<double>() - hd).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(GruTest, RejectsWrongShapes) {
  ParameterSet<double> params;
  std::mt19937_64 rng(11);
  Gru<double> gru(params, "gru", 3, 2, rng);
  Md h;
  EXPECT_THROW(gru.Forward(Md::Zero(2, 7), 2, h), std::invalid_argument);
  EXPECT_THROW(gru.Forward(Md::Zero(2, 0), 0, h), std::invalid_argument);
  EXPECT_THROW(gru.Backward(Md::Zero(2, 2), nullptr, nullptr), std::invalid_argument);
}

TEST(LstmTest, MatchesTheGateEquationsByHand) {
  // One input, one hidden unit, two steps: c' = f c + i g, h' = o tanh(c'), gates i, f, g, o.
  ParameterSet<double> params;
  std::mt19937_64 rng(30);
  Lstm<double> lstm(params, "lstm", 1, 1, rng);
  params[0].value << 0.5, -0.3, 0.8, 0.4;  // weight_ih: i, f, g, o
  params[1].value << 0.2, 0.7, -0.6, 0.1;  // weight_hh
  params[2].value << 0.1, 0.2, -0.1, 0.05;
  params[3].value << -0.2, 0.05, 0.3, -0.15;
  Md x(1, 2), h;
  x << 1.5, -0.7;
  lstm.Forward(x, 2, h);
  auto sigma = [](double v) { return 1 / (1 + std::exp(-v)); };
  double hs = 0, cs = 0;
  for (double in : {1.5, -0.7}) {
    const double i = sigma(0.5 * in + 0.1 + 0.2 * hs - 0.2);
    const double f = sigma(-0.3 * in + 0.2 + 0.7 * hs + 0.05);
    const double g = std::tanh(0.8 * in - 0.1 - 0.6 * hs + 0.3);
    const double o = sigma(0.4 * in + 0.05 + 0.1 * hs - 0.15);
    cs = f * cs + i * g;
    hs = o * std::tanh(cs);
  }
  EXPECT_NEAR(h(0, 0), hs, 1e-15);
}

TEST(LstmTest, GradientsThroughTimeOfParametersAndInputs) {
  const int batch = 3, in = 3, hidden = 4, steps = 5;
  ParameterSet<double> params;
  std::mt19937_64 rng(31);
  Lstm<double> lstm(params, "lstm", in, hidden, rng);
  ASSERT_EQ(params.size(), 4);
  EXPECT_EQ(params[0].name, "lstm.weight_ih");
  EXPECT_EQ(params[0].value.rows(), 4 * hidden);
  EXPECT_EQ(params[1].name, "lstm.weight_hh");
  EXPECT_EQ(params[1].value.cols(), hidden);
  EXPECT_EQ(params[3].name, "lstm.bias_hh");
  Md x = RandomMatrix(batch, steps * in, rng, 2.0);
  const Md g_last = RandomMatrix(batch, hidden, rng);
  const Md g_all = RandomMatrix(batch, steps * hidden, rng);
  auto loss = [&] {
    Md last, every;
    lstm.Forward(x, steps, last, &every);
    return Contract(g_last, last) + Contract(g_all, every);
  };
  Md h, h_all, dx;
  lstm.Forward(x, steps, h, &h_all);
  EXPECT_EQ(h, h_all.rightCols(hidden));
  params.ZeroGrad();
  lstm.Backward(g_last, &g_all, &dx);
  std::vector<Md> analytic;
  for (int i = 0; i < params.size(); ++i) analytic.push_back(params[i].grad);
  for (int i = 0; i < params.size(); ++i)
    ExpectGradient(loss, params[i].value, analytic[i], params[i].name);
  ExpectGradient(loss, x, dx, "input");
  lstm.Forward(x, steps, h);
  lstm.Backward(g_last, nullptr, nullptr);
  EXPECT_THROW(lstm.Backward(g_last, nullptr, nullptr), std::invalid_argument);  // consumed
}

TEST(LstmTest, FloatAgreesWithDoubleAndInferenceMatchesTraining) {
  ParameterSet<double> pd;
  ParameterSet<float> pf;
  std::mt19937_64 rd(32), rf(32);
  Lstm<double> ld(pd, "lstm", 6, 8, rd);
  Lstm<float> lf(pf, "lstm", 6, 8, rf);
  std::mt19937_64 rng(33);
  const Md x = RandomMatrix(5, 20 * 6, rng);
  Md hd, hi;
  Matrix<float> hf;
  ld.Forward(x, 20, hd);
  lf.Forward(x.cast<float>(), 20, hf);
  EXPECT_LT((hf.cast<double>() - hd).cwiseAbs().maxCoeff(), 1e-5);
  ld.set_training(false);
  ld.Forward(x, 20, hi);
  EXPECT_EQ(hi, hd);
  EXPECT_THROW(ld.Backward(Md::Zero(5, 8), nullptr, nullptr), std::logic_error);
  EXPECT_THROW(ld.Forward(Md::Zero(2, 7), 2, hd), std::invalid_argument);
}

TEST(Conv2dTest, ForwardIsTheCrossCorrelationByHand) {
  // One 1 x 3 x 3 map, two output channels of a 2 x 2 kernel: every output entry written out.
  ParameterSet<double> params;
  std::mt19937_64 rng(34);
  Conv2d<double> conv(params, "conv", 1, 2, 2, 2, Init::kHe, rng);
  ASSERT_EQ(conv.weight().value.rows(), 2);
  ASSERT_EQ(conv.weight().value.cols(), 4);
  conv.weight().value << 1, 0, 0, -1,  // x[r][s] - x[r+1][s+1]
      0, 2, 1, 0;                      // 2 x[r][s+1] + x[r+1][s]
  conv.bias().value << 0.5, -1;
  Md x(1, 9), y;
  x << 1, 2, 3, 4, 5, 6, 7, 8, 10;
  conv.Forward(x, 3, 3, y);
  Md expected(1, 8);
  expected << 1 - 5 + 0.5, 2 - 6 + 0.5, 4 - 8 + 0.5, 5 - 10 + 0.5,  // channel 0, rows 0-1
      4 + 4 - 1, 6 + 5 - 1, 10 + 7 - 1, 12 + 8 - 1;                 // channel 1
  EXPECT_TRUE(y.isApprox(expected, 1e-15)) << y;
  EXPECT_THROW(conv.Forward(Md::Zero(1, 8), 3, 3, y), std::invalid_argument);
  EXPECT_THROW(conv.Forward(Md::Zero(1, 2), 1, 2, y), std::invalid_argument);  // map < kernel
}

TEST(Conv2dTest, GradientsOfWeightsBiasAndInput) {
  // Multi-channel, non-square kernel and map, several batch items.
  const int batch = 3, c = 2, k = 4, h = 5, w = 3, kh = 3, kw = 2;
  ParameterSet<double> params;
  std::mt19937_64 rng(35);
  Conv2d<double> conv(params, "conv", c, k, kh, kw, Init::kXavier, rng);
  conv.bias().value = RandomMatrix(1, k, rng);
  Md x = RandomMatrix(batch, c * h * w, rng);
  const Md g = RandomMatrix(batch, k * (h - kh + 1) * (w - kw + 1), rng);
  auto loss = [&] {
    Md out;
    conv.Forward(x, h, w, out);
    return Contract(g, out);
  };
  Md y, dx;
  conv.Forward(x, h, w, y);
  ASSERT_EQ(y.cols(), g.cols());
  params.ZeroGrad();
  conv.Backward(g, &dx);
  const Md dw = conv.weight().grad, db = conv.bias().grad;
  ExpectGradient(loss, conv.weight().value, dw, "weight");
  ExpectGradient(loss, conv.bias().value, db, "bias");
  ExpectGradient(loss, x, dx, "input");
}

TEST(MaxPool2dTest, ForwardWithPaddingAndGradientToTheMaximum) {
  // A 2-channel 5 x 2 map, 2 x 1 windows, one row of padding: rows {0}, {1, 2}, {3, 4}.
  MaxPool2d<double> pool(2, 1, 1, 0);
  EXPECT_EQ(pool.OutHeight(5), 3);
  EXPECT_EQ(pool.OutWidth(2), 2);
  Md x(1, 20), y;
  x << 1, -2, 3, 4, 0, 9, -1, -3, 5, 8,        // channel 0, row-major
      -7, -6, -5, -8, -9, -1, -2, -3, -4, -5;  // channel 1
  pool.Forward(x, 2, 5, 2, y);
  Md expected(1, 12);
  expected << 1, -2, 3, 9, 5, 8, -7, -6, -5, -1, -2, -3;
  EXPECT_EQ(y, expected);
  // Gradient check on distinct random inputs (no ties, so the maximum is differentiable).
  std::mt19937_64 rng(36);
  MaxPool2d<double> p2(2, 2, 1, 0);
  Md xr = RandomMatrix(3, 2 * 7 * 4, rng);
  const Md g = RandomMatrix(3, 2 * p2.OutHeight(7) * p2.OutWidth(4), rng);
  Md out, dx;
  p2.Forward(xr, 2, 7, 4, out);
  ASSERT_EQ(out.cols(), g.cols());
  p2.Backward(g, dx);
  auto loss = [&] {
    MaxPool2d<double> probe(2, 2, 1, 0);
    Md o;
    probe.Forward(xr, 2, 7, 4, o);
    return Contract(g, o);
  };
  ExpectGradient(loss, xr, dx, "input");
  EXPECT_THROW(MaxPool2d<double>(2, 1, 2, 0), std::invalid_argument);
  EXPECT_THROW(pool.Forward(Md::Zero(1, 7), 2, 5, 2, y), std::invalid_argument);
}

TEST(SoftmaxNllTest, ValueIsTheWeightedMeanNegativeLogLikelihood) {
  Md logits(2, 3);
  logits << 1, 2, 3, 0, 0, 0;
  const std::vector<int> labels = {2, 0};
  const double nll0 = -std::log(std::exp(3.0) / (std::exp(1.0) + std::exp(2.0) + std::exp(3.0)));
  const double nll1 = std::log(3.0);
  EXPECT_NEAR(SoftmaxNll<double>(logits, labels, nullptr), (nll0 + nll1) / 2, 1e-15);
  const std::vector<double> w = {3, 1};
  EXPECT_NEAR(SoftmaxNll<double>(logits, labels, nullptr, w), (3 * nll0 + nll1) / 4, 1e-15);
  EXPECT_NEAR(SoftmaxNll<double>(logits, labels, nullptr, w, 10.0), (3 * nll0 + nll1) / 10, 1e-15);
  const std::vector<double> zero = {0, 0};
  Md d;
  EXPECT_EQ(SoftmaxNll<double>(logits, labels, &d, zero), 0);
  EXPECT_EQ(d, Md::Zero(2, 3));
}

TEST(SoftmaxNllTest, GradientWithWeights) {
  std::mt19937_64 rng(12);
  Md logits = RandomMatrix(5, 3, rng, 3.0);
  const std::vector<int> labels = {0, 2, 1, 1, 0};
  const std::vector<double> w = {1.0, 0.5, 2.0, 0.0, 1.5};
  Md d;
  SoftmaxNll<double>(logits, labels, &d, w);
  auto loss = [&] { return SoftmaxNll<double>(logits, labels, nullptr, w); };
  ExpectGradient(loss, logits, d, "logits");
  // Each row's gradient sums to zero (softmax minus one-hot, scaled).
  EXPECT_LT(d.rowwise().sum().cwiseAbs().maxCoeff(), 1e-15);
}

TEST(SoftmaxNllTest, PartsWithTheWholeDenominatorAddUp) {
  std::mt19937_64 rng(13);
  const Md logits = RandomMatrix(6, 3, rng, 2.0);
  const std::vector<int> labels = {0, 1, 2, 2, 1, 0};
  const std::vector<double> w = {1, 2, 3, 4, 5, 6};
  Md d, d1, d2;
  const double whole = SoftmaxNll<double>(logits, labels, &d, w);
  const double part1 = SoftmaxNll<double>(logits.topRows(2), std::span(labels).first(2), &d1,
                                          std::span(w).first(2), 21.0);
  const double part2 = SoftmaxNll<double>(logits.bottomRows(4), std::span(labels).last(4), &d2,
                                          std::span(w).last(4), 21.0);
  EXPECT_NEAR(part1 + part2, whole, 1e-15);
  EXPECT_TRUE(d.topRows(2).isApprox(d1, 1e-15));
  EXPECT_TRUE(d.bottomRows(4).isApprox(d2, 1e-15));
}

TEST(SoftmaxNllTest, StableForHugeLogits) {
  Matrix<float> logits(2, 3);
  logits << 1e4f, -1e4f, 0, -5e3f, -5e3f + 1, -5e3f;
  Matrix<float> d;
  const float loss = SoftmaxNll<float>(logits, std::vector<int>{1, 1}, &d);
  EXPECT_TRUE(std::isfinite(loss));
  EXPECT_TRUE(d.allFinite());
  Matrix<float> log_p;
  LogSoftmax<float>(logits, log_p);
  EXPECT_FLOAT_EQ(log_p(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(log_p(0, 1), -2e4f);
  Matrix<float> p;
  Softmax<float>(logits, p);
  EXPECT_NEAR(p.row(1).sum(), 1.0f, 1e-6f);
}

TEST(SoftmaxNllTest, RejectsBadLabelsAndWeights) {
  const Md logits = Md::Zero(2, 3);
  EXPECT_THROW(SoftmaxNll<double>(logits, std::vector<int>{0}, nullptr), std::invalid_argument);
  EXPECT_THROW(SoftmaxNll<double>(logits, std::vector<int>{0, 3}, nullptr), std::invalid_argument);
  EXPECT_THROW(SoftmaxNll<double>(logits, std::vector<int>{0, -1}, nullptr), std::invalid_argument);
  EXPECT_THROW(
      SoftmaxNll<double>(logits, std::vector<int>{0, 1}, nullptr, std::vector<double>{1, -1}),
      std::invalid_argument);
}

TEST(AdamTest, FirstTwoStepsByHand) {
  // lr 0.1, beta1 0.9, beta2 0.999, eps 1e-8; gradients (0.5, -1) then (0.1, 0.2).
  // Step 1: m = 0.1 g, v = 0.001 g^2, bias-corrected m^ = g, v^ = g^2:
  //   theta -= 0.1 g / (|g| + 1e-8): (1, -2) -> (0.900000002, -1.900000001).
  // Step 2: m = (0.9 * 0.05 + 0.01, -0.09 + 0.02) = (0.055, -0.07),
  //   v = (0.999 * 0.00025 + 0.001 * 0.01, 0.999 * 0.001 + 0.001 * 0.04) = (0.00025975, 0.001039),
  //   m^ = m / 0.19 = (0.2894737, -0.3684211), v^ = v / 0.001999 = (0.1299400, 0.5197599),
  //   theta -= 0.1 m^ / (sqrt(v^) + eps) = (0.0803041, -0.0511026):
  //   (0.8196959064, -1.8488973940).
  ParameterSet<double> params;
  Parameter<double>& p = params.Add("p", 1, 2);
  p.value << 1, -2;
  AdamOptions options;
  options.lr = 0.1;
  Adam<double> adam(params, options);
  p.grad << 0.5, -1;
  adam.Step();
  EXPECT_NEAR(p.value(0), 0.900000002, 1e-12);
  EXPECT_NEAR(p.value(1), -1.900000001, 1e-12);
  p.grad << 0.1, 0.2;
  adam.Step();
  EXPECT_NEAR(p.value(0), 0.8196959064, 1e-9);
  EXPECT_NEAR(p.value(1), -1.8488973940, 1e-9);
  EXPECT_EQ(adam.steps(), 2);
  EXPECT_NEAR(adam.first_moments()[0].value(0), 0.055, 1e-15);
  EXPECT_NEAR(adam.second_moments()[0].value(1), 0.001039, 1e-15);
}

TEST(AdamTest, WeightDecayCoupledAndDecoupled) {
  // Zero gradient. Decoupled (AdamW): theta *= 1 - lr * wd, and m = v = 0 move nothing else.
  // Coupled: the gradient becomes wd * theta, so the first step is lr * sign(theta).
  for (bool decoupled : {true, false}) {
    ParameterSet<double> params;
    Parameter<double>& p = params.Add("p", 1, 1);
    p.value << 2;
    AdamOptions options;
    options.lr = 0.01;
    options.weight_decay = 0.5;
    options.decoupled_weight_decay = decoupled;
    Adam<double> adam(params, options);
    adam.Step();
    const double expected = decoupled ? 2 * (1 - 0.01 * 0.5) : 2 - 0.01 * 1 / (1 + 1e-8);
    EXPECT_NEAR(p.value(0), expected, 1e-12) << decoupled;
  }
}

TEST(ClipTest, ScalesToTheGivenNorm) {
  ParameterSet<float> params;
  params.Add("a", 1, 1).grad << 3;
  params.Add("b", 1, 1).grad << 4;
  EXPECT_NEAR(ClipGradientNorm(params, 10.0), 5.0, 1e-6);  // below the limit: unchanged
  EXPECT_FLOAT_EQ(params[0].grad(0), 3);
  EXPECT_NEAR(ClipGradientNorm(params, 1.0), 5.0, 1e-6);
  EXPECT_NEAR(params.GradientNorm(), 1.0, 1e-6);
  EXPECT_FLOAT_EQ(params[0].grad(0), 0.6f);
  EXPECT_FLOAT_EQ(params[1].grad(0), 0.8f);
  params[0].grad(0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(std::isnan(ClipGradientNorm(params, 1.0)));
  EXPECT_FLOAT_EQ(params[1].grad(0), 0.8f);  // left alone
  EXPECT_THROW(ClipGradientNorm(params, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm::nn
