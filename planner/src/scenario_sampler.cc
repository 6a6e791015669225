#include "mpdm/planner/scenario_sampler.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <string>

#include "mpdm/common/error.h"

namespace mpdm {
namespace {

int ArgMax(const std::array<double, 3>& p) {
  return static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
}

}  // namespace

std::vector<Scenario> SampleScenarios(std::span<const std::array<double, 3>> likelihoods,
                                      std::span<const char> sampled,
                                      const ScenarioSamplerOptions& options) {
  CheckArgument(likelihoods.size() == sampled.size(), "SampleScenarios",
                "likelihoods and sampled differ in size");
  CheckArgument(options.max_scenarios >= 1, "ScenarioSamplerOptions::max_scenarios",
                "must be at least 1");
  CheckArgument(options.draws >= 0, "ScenarioSamplerOptions::draws", "must be non-negative");
  CheckArgument(options.min_likelihood >= 0 && options.min_likelihood < 1,
                "ScenarioSamplerOptions::min_likelihood", "must be in [0, 1)");
  const std::size_t n = likelihoods.size();

  // Per vehicle: the distribution actually sampled from (pruned, renormalised).
  std::vector<std::array<double, 3>> q(n);
  Scenario most_likely;
  most_likely.behavior.resize(n);
  most_likely.probability = 1.0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::array<double, 3>& p = likelihoods[i];
    double sum = 0;
    for (const double v : p) {
      CheckArgument(std::isfinite(v) && v >= 0, "SampleScenarios",
                    "likelihood of vehicle " + std::to_string(i) + " is negative or not finite");
      sum += v;
    }
    CheckArgument(sum > 0, "SampleScenarios",
                  "likelihoods of vehicle " + std::to_string(i) + " are all zero");
    const int best = ArgMax(p);
    most_likely.behavior[i] = best;
    double kept = 0;
    for (int b = 0; b < 3; ++b) {
      const double v = p[static_cast<std::size_t>(b)] / sum;
      q[i][static_cast<std::size_t>(b)] =
          (sampled[i] && v >= options.min_likelihood) || b == best ? v : 0.0;
      kept += q[i][static_cast<std::size_t>(b)];
    }
    for (double& v : q[i]) v /= kept;
    most_likely.probability *= q[i][static_cast<std::size_t>(best)];
  }
  most_likely.weight = 1.0;
  std::vector<Scenario> scenarios{most_likely};
  if (options.max_scenarios == 1 || options.draws == 0 || most_likely.probability >= 1.0) {
    return scenarios;
  }

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::map<std::vector<int>, int> counts;
  int kept_draws = 0;
  std::vector<int> draw(n);
  for (int k = 0; k < options.draws; ++k) {
    for (std::size_t i = 0; i < n; ++i) {
      const double u = uniform(rng);
      draw[i] = u < q[i][0] ? 0 : (u < q[i][0] + q[i][1] ? 1 : 2);
      if (q[i][static_cast<std::size_t>(draw[i])] == 0.0) draw[i] = most_likely.behavior[i];
    }
    if (draw == most_likely.behavior) continue;
    ++counts[draw];
    ++kept_draws;
  }
  if (kept_draws == 0) return scenarios;

  std::vector<std::pair<int, const std::vector<int>*>> ranked;
  for (const auto& [assignment, count] : counts) ranked.emplace_back(count, &assignment);
  // Most often drawn first; ties by the assignment itself, so the order is deterministic.
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : *a.second < *b.second;
  });
  ranked.resize(std::min(ranked.size(), static_cast<std::size_t>(options.max_scenarios - 1)));
  int total = 0;
  for (const auto& r : ranked) total += r.first;
  const double rest = 1.0 - most_likely.probability;
  scenarios[0].weight = most_likely.probability;
  for (const auto& [count, assignment] : ranked) {
    Scenario s;
    s.behavior = *assignment;
    s.probability = 1.0;
    for (std::size_t i = 0; i < n; ++i) {
      s.probability *= q[i][static_cast<std::size_t>(s.behavior[i])];
    }
    s.weight = rest * count / total;
    scenarios.push_back(std::move(s));
  }
  return scenarios;
}

}  // namespace mpdm
