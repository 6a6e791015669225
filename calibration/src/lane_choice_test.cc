#include "mpdm/calibration/lane_choice.h"

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

LaneChoiceObservation Both(double left_gain, double right_gain, int chosen) {
  LaneChoiceObservation o;
  o.options = {{.to_left = true, .self_gain = left_gain, .others_gain = 0.0},
               {.to_left = false, .self_gain = right_gain, .others_gain = 0.0}};
  o.chosen = chosen;
  return o;
}

// Decision instants drawn from the model itself with known MOBIL parameters: one or both adjacent
// lanes open, gains spread like a busy road's.
std::vector<LaneChoiceObservation> Simulate(const MobilChoiceParams& m, std::size_t n,
                                            unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> self(0.0, 0.6), others(-0.1, 0.4);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<LaneChoiceObservation> out;
  for (std::size_t i = 0; i < n; ++i) {
    LaneChoiceObservation o;
    o.truck = unit(rng) < 0.2;
    o.group = static_cast<int>(i % 4);
    for (bool left : {true, false}) {
      if (unit(rng) < 0.3) continue;
      o.options.push_back({.to_left = left, .self_gain = self(rng), .others_gain = others(rng)});
    }
    std::vector<double> e;
    double total = 1.0;
    for (const LaneChoiceOption& op : o.options) {
      const double incentive = op.self_gain + m.politeness * op.others_gain - m.threshold -
                               (op.to_left ? m.bias_right : -m.bias_right) -
                               (o.truck ? m.truck_threshold_extra : 0.0);
      e.push_back(std::exp(incentive / m.scale));
      total += e.back();
    }
    double u = unit(rng) * total - 1.0;  // below 0: kept
    for (std::size_t k = 0; k < e.size() && u >= 0; ++k) {
      if (u < e[k]) o.chosen = static_cast<int>(k);
      u -= e[k];
    }
    out.push_back(std::move(o));
  }
  return out;
}

TEST(LaneChoiceTest, RateModelMatchesTheObservedSharesExactly) {
  // With both sides always open the rate model is saturated: ln(P_left / P_keep) = w1 + w2 and
  // ln(P_right / P_keep) = w1 - w2 at the observed shares.
  std::vector<LaneChoiceObservation> obs;
  for (int i = 0; i < 900; ++i) obs.push_back(Both(0, 0, -1));
  for (int i = 0; i < 60; ++i) obs.push_back(Both(0, 0, 0));
  for (int i = 0; i < 40; ++i) obs.push_back(Both(0, 0, 1));
  const LaneChoiceFit fit = FitLaneChoice(obs, LaneChoiceModel::kRate);
  ASSERT_TRUE(fit.converged);
  EXPECT_FALSE(fit.has_mobil);
  EXPECT_EQ(fit.changes, 100u);
  EXPECT_NEAR(fit.weights[0] + fit.weights[1], std::log(60.0 / 900.0), 1e-5);
  EXPECT_NEAR(fit.weights[0] - fit.weights[1], std::log(40.0 / 900.0), 1e-5);
  const double ll = 900 * std::log(0.9) + 60 * std::log(0.06) + 40 * std::log(0.04);
  EXPECT_NEAR(fit.log_likelihood, ll, 1e-6);
}

TEST(LaneChoiceTest, LogLikelihoodIsTheMultinomialLogitByHand) {
  LaneChoiceFit fit;
  fit.model = LaneChoiceModel::kSelfish;
  fit.weights = {2.0, -3.0, 0.5};  // (self_gain, 1, side)
  std::vector<LaneChoiceObservation> obs = {Both(1.0, 0.2, 0)};
  LaneChoiceObservation right_only;
  right_only.options = {{.to_left = false, .self_gain = 0.5, .others_gain = 0.0}};
  obs.push_back(right_only);  // kept
  const double z_left = 2.0 - 3.0 + 0.5, z_right = 0.4 - 3.0 - 0.5, z_only = 1.0 - 3.0 - 0.5;
  const double expected =
      z_left - std::log(1 + std::exp(z_left) + std::exp(z_right)) - std::log(1 + std::exp(z_only));
  EXPECT_NEAR(LaneChoiceLogLikelihood(obs, fit), expected, 1e-12);
}

TEST(LaneChoiceTest, RecoversKnownMobilParameters) {
  const MobilChoiceParams truth{.scale = 0.15,
                                .politeness = 0.4,
                                .threshold = 0.5,
                                .bias_right = 0.1,
                                .truck_threshold_extra = 0.2};
  const std::vector<LaneChoiceObservation> obs = Simulate(truth, 80000, 7);
  const LaneChoiceFit fit = FitLaneChoice(obs, LaneChoiceModel::kMobilTrucks);
  ASSERT_TRUE(fit.converged);
  ASSERT_TRUE(fit.has_mobil);
  EXPECT_GT(fit.changes, 2000u);
  EXPECT_NEAR(fit.mobil.scale, truth.scale, 0.1 * truth.scale);
  EXPECT_NEAR(fit.mobil.politeness, truth.politeness, 0.05);
  EXPECT_NEAR(fit.mobil.threshold, truth.threshold, 0.05);
  EXPECT_NEAR(fit.mobil.bias_right, truth.bias_right, 0.02);
  EXPECT_NEAR(fit.mobil.truck_threshold_extra, truth.truck_threshold_extra, 0.05);
}

TEST(LaneChoiceTest, OptimumHasZeroSlopeByFiniteDifferences) {
  // The fit follows the analytic gradient: at its optimum the likelihood must be flat in every
  // weight when probed without that gradient.
  const std::vector<LaneChoiceObservation> obs =
      Simulate({.scale = 0.2, .politeness = 0.3, .threshold = 0.4, .bias_right = 0.05}, 5000, 3);
  const LaneChoiceFit fit = FitLaneChoice(obs, LaneChoiceModel::kMobil);
  ASSERT_TRUE(fit.converged);
  const double h = 1e-4;
  for (std::size_t j = 0; j < fit.weights.size(); ++j) {
    LaneChoiceFit up = fit, down = fit;
    up.weights[j] += h;
    down.weights[j] -= h;
    const double slope =
        (LaneChoiceLogLikelihood(obs, up) - LaneChoiceLogLikelihood(obs, down)) / (2 * h);
    EXPECT_NEAR(slope / static_cast<double>(obs.size()), 0.0, 1e-5) << "weight " << j;
  }
}

TEST(LaneChoiceTest, HeldOutLikelihoodPrefersTheModelThatMadeTheData) {
  const std::vector<LaneChoiceObservation> obs =
      Simulate({.scale = 0.2, .politeness = 0.5, .threshold = 0.4, .bias_right = 0.1}, 20000, 11);
  const LaneChoiceComparison rate = CrossValidateLaneChoice(obs, LaneChoiceModel::kRate);
  const LaneChoiceComparison selfish = CrossValidateLaneChoice(obs, LaneChoiceModel::kSelfish);
  const LaneChoiceComparison mobil = CrossValidateLaneChoice(obs, LaneChoiceModel::kMobil);
  EXPECT_EQ(mobil.groups, 4u);
  EXPECT_GT(selfish.held_out_log_likelihood, rate.held_out_log_likelihood);
  EXPECT_GT(mobil.held_out_log_likelihood, selfish.held_out_log_likelihood);
  // Held-out data scores below the data the fit saw, but not by much for four weights.
  EXPECT_LT(mobil.held_out_log_likelihood, mobil.fit.log_likelihood);
  EXPECT_GT(mobil.held_out_log_likelihood, mobil.fit.log_likelihood - 20.0);
}

TEST(LaneChoiceTest, RejectsBadObservations) {
  std::vector<LaneChoiceObservation> obs(20, Both(0.1, -0.1, -1));
  obs[0].chosen = 0;
  obs[1].chosen = 1;
  EXPECT_NO_THROW(FitLaneChoice(obs, LaneChoiceModel::kMobil));
  obs[2].chosen = 2;  // only two options
  EXPECT_THROW(FitLaneChoice(obs, LaneChoiceModel::kMobil), std::invalid_argument);
  obs[2].chosen = -1;
  obs[3].options[0].self_gain = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(FitLaneChoice(obs, LaneChoiceModel::kMobil), std::invalid_argument);
  obs[3].options[0].self_gain = 0.0;
  obs[1].chosen = -1;  // a single change
  EXPECT_THROW(FitLaneChoice(obs, LaneChoiceModel::kMobil), std::invalid_argument);
  EXPECT_THROW(CrossValidateLaneChoice(obs, LaneChoiceModel::kRate), std::invalid_argument);
}

}  // namespace
}  // namespace mpdm
