// Relabelling of the agents of a training sample (TrainerConfig::augment). Vectorised Laplacian layout: row i holds
// L(i, i), L(i, i+1), ..., L(i, N-1), rows concatenated (pinning::vectorize_laplacian).
#include <algorithm>
#include <numeric>
#include <vector>

#include "pdma/pinning/random.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer {
namespace {

/// Position of L(i, j), i <= j, in the vectorised Laplacian of N agents.
inline std::size_t packed_index(int n, int i, int j) {
  return static_cast<std::size_t>(i) * n - static_cast<std::size_t>(i) * (i - 1) / 2 + (j - i);
}

constexpr std::uint64_t kAugmentStream = 0xa7c3e1ull;

}  // namespace

std::vector<int> augmentation_permutation(const TrainerConfig& config, int n_agents, int epoch,
                                          std::uint32_t sample) {
  if (config.augment == Augment::none || config.augment_probability <= 0.0 || n_agents < 2) return {};
  pinning::Rng rng(pinning::derive_seed(config.seed, {kAugmentStream, static_cast<std::uint64_t>(epoch), sample}));
  if (!rng.bernoulli(config.augment_probability)) return {};
  const auto n = static_cast<std::uint64_t>(n_agents);
  std::vector<int> pi(n_agents);
  if (config.augment == Augment::random) {
    std::iota(pi.begin(), pi.end(), 0);
    for (std::uint64_t i = n; i > 1; --i) std::swap(pi[i - 1], pi[rng.uniform_int(i)]);  // Fisher-Yates
  } else {
    const auto shift = rng.uniform_int(n);
    const bool reflect = rng.bernoulli(0.5);
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::uint64_t r = (i + shift) % n;
      pi[i] = static_cast<int>(reflect ? (n - r) % n : r);
    }
  }
  return pi;
}

void permute_sample(const std::vector<int>& pi, const float* laplacian, const float* per_agent, float* laplacian_out,
                    float* per_agent_out) {
  const int n = static_cast<int>(pi.size());
  std::size_t k = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j, ++k) {
      const int a = std::min(pi[i], pi[j]), b = std::max(pi[i], pi[j]);
      laplacian_out[packed_index(n, a, b)] = laplacian[k];
    }
  for (int i = 0; i < n; ++i) per_agent_out[pi[i]] = per_agent[i];
}

}  // namespace pdma::trainer
