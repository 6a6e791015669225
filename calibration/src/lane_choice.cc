#include "mpdm/calibration/lane_choice.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include <ceres/ceres.h>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

int FeatureCount(LaneChoiceModel model) {
  switch (model) {
    case LaneChoiceModel::kRate:
      return 2;
    case LaneChoiceModel::kSelfish:
      return 3;
    case LaneChoiceModel::kMobil:
      return 4;
    case LaneChoiceModel::kMobilTrucks:
      return 5;
  }
  return 0;
}

// The observations with their options' features laid out flat: the cost runs over them many
// times.
struct Design {
  int dims = 0;
  std::vector<std::size_t> first;  // per observation, into x by option (size observations + 1)
  std::vector<int> chosen;
  std::vector<double> x;  // option-major, dims per option
};

Design MakeDesign(std::span<const LaneChoiceObservation> observations, LaneChoiceModel model) {
  Design d;
  d.dims = FeatureCount(model);
  d.first.reserve(observations.size() + 1);
  d.first.push_back(0);
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const LaneChoiceObservation& o = observations[i];
    CheckArgument(o.chosen >= -1 && o.chosen < static_cast<int>(o.options.size()),
                  "observations[" + std::to_string(i) + "].chosen",
                  "must index an option or be -1");
    for (const LaneChoiceOption& op : o.options) {
      CheckArgument(std::isfinite(op.self_gain) && std::isfinite(op.others_gain),
                    "observations[" + std::to_string(i) + "]", "holds a non-finite gain");
      const std::vector<double> f = LaneChoiceFeatures(model, op, o.truck);
      d.x.insert(d.x.end(), f.begin(), f.end());
    }
    d.first.push_back(d.first.back() + o.options.size());
    d.chosen.push_back(o.chosen);
  }
  return d;
}

// Sum over the observations of -ln P(chosen) and its gradient (x_chosen - sum_k P_k x_k, negated).
double NegativeLogLikelihood(const Design& d, const double* w, double* gradient) {
  const auto dims = static_cast<std::size_t>(d.dims);
  if (gradient != nullptr) std::fill(gradient, gradient + dims, 0.0);
  double sum = 0;
  std::vector<double> z;
  for (std::size_t i = 0; i + 1 < d.first.size(); ++i) {
    const std::size_t n = d.first[i + 1] - d.first[i];
    const double* x = d.x.data() + d.first[i] * dims;
    z.assign(n, 0.0);
    double top = 0.0;  // keeping the lane: utility 0
    for (std::size_t k = 0; k < n; ++k) {
      for (std::size_t j = 0; j < dims; ++j) z[k] += w[j] * x[k * dims + j];
      top = std::max(top, z[k]);
    }
    double total = std::exp(-top);
    for (std::size_t k = 0; k < n; ++k) total += std::exp(z[k] - top);
    const double log_total = top + std::log(total);
    const int c = d.chosen[i];
    sum += log_total - (c >= 0 ? z[static_cast<std::size_t>(c)] : 0.0);
    if (gradient == nullptr) continue;
    for (std::size_t k = 0; k < n; ++k) {
      const double p = std::exp(z[k] - log_total);
      for (std::size_t j = 0; j < dims; ++j) gradient[j] += p * x[k * dims + j];
    }
    if (c >= 0) {
      for (std::size_t j = 0; j < dims; ++j)
        gradient[j] -= x[static_cast<std::size_t>(c) * dims + j];
    }
  }
  return sum;
}

// The mean, so that L-BFGS's tolerances do not depend on the sample size.
class LaneChoiceCost final : public ceres::FirstOrderFunction {
 public:
  explicit LaneChoiceCost(const Design* design) : design_(design) {}
  int NumParameters() const override { return design_->dims; }
  bool Evaluate(const double* w, double* cost, double* gradient) const override {
    const double n = static_cast<double>(design_->chosen.size());
    *cost = NegativeLogLikelihood(*design_, w, gradient) / n;
    if (gradient != nullptr) {
      for (int j = 0; j < design_->dims; ++j) gradient[j] /= n;
    }
    return std::isfinite(*cost);
  }

 private:
  const Design* design_;
};

}  // namespace

std::size_t CountChanges(std::span<const LaneChoiceObservation> observations) {
  std::size_t n = 0;
  for (const LaneChoiceObservation& o : observations) n += o.chosen >= 0 ? 1 : 0;
  return n;
}

const char* Name(LaneChoiceModel model) {
  switch (model) {
    case LaneChoiceModel::kRate:
      return "constant rate per side";
    case LaneChoiceModel::kSelfish:
      return "MOBIL, politeness 0";
    case LaneChoiceModel::kMobil:
      return "MOBIL";
    case LaneChoiceModel::kMobilTrucks:
      return "MOBIL, trucks' own threshold";
  }
  return "?";
}

std::vector<double> LaneChoiceFeatures(LaneChoiceModel model, const LaneChoiceOption& option,
                                       bool truck) {
  const double side = option.to_left ? 1.0 : -1.0;
  switch (model) {
    case LaneChoiceModel::kRate:
      return {1.0, side};
    case LaneChoiceModel::kSelfish:
      return {option.self_gain, 1.0, side};
    case LaneChoiceModel::kMobil:
      return {option.self_gain, option.others_gain, 1.0, side};
    case LaneChoiceModel::kMobilTrucks:
      return {option.self_gain, option.others_gain, 1.0, side, truck ? 1.0 : 0.0};
  }
  return {};
}

LaneChoiceFit FitLaneChoice(std::span<const LaneChoiceObservation> observations,
                            LaneChoiceModel model) {
  LaneChoiceFit fit;
  fit.model = model;
  fit.observations = observations.size();
  fit.changes = CountChanges(observations);
  CheckArgument(fit.observations >= 10 && fit.changes >= 2, "observations",
                "need at least 10 decision instants and 2 lane changes");
  const Design design = MakeDesign(observations, model);
  // Start from the base rate: keeping is by far the most frequent choice.
  fit.weights.assign(static_cast<std::size_t>(design.dims), 0.0);
  const double rate = static_cast<double>(fit.changes) / static_cast<double>(fit.observations);
  const std::size_t intercept = model == LaneChoiceModel::kRate      ? 0
                                : model == LaneChoiceModel::kSelfish ? 1
                                                                     : 2;
  fit.weights[intercept] = std::log(rate / (1.0 - rate));

  ceres::GradientProblem problem(new LaneChoiceCost(&design));
  ceres::GradientProblemSolver::Options options;
  options.line_search_direction_type = ceres::LBFGS;
  options.max_num_iterations = 500;
  // Convex and cheap: run to the optimum, not to Ceres's default relative cost change of 1e-6,
  // which leaves the weights a few 1e-4 off.
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  options.logging_type = ceres::SILENT;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(options, problem, fit.weights.data(), &summary);
  fit.converged = summary.termination_type == ceres::CONVERGENCE;
  fit.log_likelihood = -NegativeLogLikelihood(design, fit.weights.data(), nullptr);

  if (model != LaneChoiceModel::kRate && fit.weights[0] > 0) {
    const std::vector<double>& w = fit.weights;
    MobilChoiceParams& m = fit.mobil;
    fit.has_mobil = true;
    m.scale = 1.0 / w[0];
    const std::size_t k = intercept;  // (others), 1, side, (truck) follow self_gain
    m.politeness = model == LaneChoiceModel::kSelfish ? 0.0 : w[1] * m.scale;
    m.threshold = -w[k] * m.scale;
    m.bias_right = -w[k + 1] * m.scale;
    m.truck_threshold_extra = model == LaneChoiceModel::kMobilTrucks ? -w[k + 2] * m.scale : 0.0;
  }
  return fit;
}

double LaneChoiceLogLikelihood(std::span<const LaneChoiceObservation> observations,
                               const LaneChoiceFit& fit) {
  const Design design = MakeDesign(observations, fit.model);
  CheckArgument(fit.weights.size() == static_cast<std::size_t>(design.dims), "fit.weights",
                "must hold one weight per feature of the model");
  return -NegativeLogLikelihood(design, fit.weights.data(), nullptr);
}

LaneChoiceComparison CrossValidateLaneChoice(std::span<const LaneChoiceObservation> observations,
                                             LaneChoiceModel model) {
  std::set<int> groups;
  for (const LaneChoiceObservation& o : observations) groups.insert(o.group);
  CheckArgument(groups.size() >= 2, "observations", "need at least two groups to hold one out");
  LaneChoiceComparison c;
  c.model = model;
  c.fit = FitLaneChoice(observations, model);
  c.groups = groups.size();
  for (int g : groups) {
    std::vector<LaneChoiceObservation> train, test;
    for (const LaneChoiceObservation& o : observations) (o.group == g ? test : train).push_back(o);
    c.held_out_log_likelihood += LaneChoiceLogLikelihood(test, FitLaneChoice(train, model));
  }
  return c;
}

}  // namespace mpdm
