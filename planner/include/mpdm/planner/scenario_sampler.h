#pragma once
// Joint neighbour-behaviour scenarios for the MPDM rollouts, drawn from per-vehicle behaviour
// likelihoods (BehaviorPredictor).
//
// The most likely joint assignment (every vehicle's arg-max) is always scenario 0 and carries its
// exact probability p0. The remaining mass 1 - p0 is estimated by Monte Carlo: `draws` joint
// assignments are drawn independently per vehicle from the likelihoods (behaviours below
// min_likelihood removed and the rest renormalised), draws equal to scenario 0 are discarded, and
// each distinct assignment keeps (1 - p0) * its count / the number of kept draws as its weight
// (self-normalised importance weights). When there are more distinct assignments than room, the
// most often drawn are kept and the weights renormalised over them. Weights sum to 1. Scenarios
// after the first are ordered by weight, descending, so an anytime evaluation sees the likely ones
// first.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace mpdm {

struct Scenario {
  std::vector<int> behavior;  // per vehicle: Behavior as int (0 LK, 1 LCL, 2 LCR)
  double probability = 0;     // product of the vehicles' likelihoods of this assignment
  double weight = 0;          // importance weight, see above
};

struct ScenarioSamplerOptions {
  int max_scenarios = 16;  // >= 1
  int draws = 64;          // Monte Carlo draws for the mass beyond the most likely scenario
  double min_likelihood = 0.02;
  std::uint64_t seed = 1;
};

// likelihoods[i]: P(LK), P(LCL), P(LCR) of vehicle i (non-negative, not all zero); sampled[i]:
// whether its behaviour is sampled (false: always its arg-max). Preconditions (invalid_argument):
// equal sizes, valid likelihoods, valid options. Deterministic for a seed.
std::vector<Scenario> SampleScenarios(std::span<const std::array<double, 3>> likelihoods,
                                      std::span<const char> sampled,
                                      const ScenarioSamplerOptions& options);

}  // namespace mpdm
