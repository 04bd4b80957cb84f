// The split of the samples by unique graph, and the per-bit training targets.
#include <algorithm>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <omp.h>

#include <Eigen/Core>

#include "pdma/pinning/random.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer {
namespace {

/// Packs the adjacency of a vectorised Laplacian row into bytes: equal graphs give equal keys.
std::string adjacency_bits(const float* v, int n) {
  std::string key((static_cast<std::size_t>(n) * (n - 1) / 2 + 7) / 8, '\0');
  std::size_t bit = 0, idx = 0;
  for (int i = 0; i < n; ++i) {
    ++idx;  // diagonal
    for (int j = i + 1; j < n; ++j, ++idx, ++bit)
      if (v[idx] != 0.0f) key[bit / 8] = static_cast<char>(key[bit / 8] | (1 << (bit % 8)));
  }
  return key;
}

void laplacian_matrix(const float* v, int n, Eigen::MatrixXd& L) {
  L.resize(n, n);
  int idx = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j, ++idx) L(i, j) = L(j, i) = v[idx];
}

}  // namespace

Split split_by_graph(const TrainingData& data, double validation_fraction, double test_fraction, std::uint64_t seed) {
  const int n = data.n_agents, d = data.input_size();
  std::unordered_map<std::string, std::uint32_t> ids;
  std::vector<std::uint32_t> group(data.size());
  for (std::size_t s = 0; s < data.size(); ++s) {
    auto [it, inserted] = ids.try_emplace(adjacency_bits(data.laplacian.data() + s * d, n),
                                          static_cast<std::uint32_t>(ids.size()));
    group[s] = it->second;
  }
  const std::size_t g = ids.size();
  std::vector<std::uint32_t> perm(g);
  std::iota(perm.begin(), perm.end(), 0u);
  pinning::Rng rng(pinning::derive_seed(seed, {0x5b117ull}));
  for (std::size_t i = g; i > 1; --i) std::swap(perm[i - 1], perm[rng.uniform_int(i)]);
  // perm[rank] = group; the first test share of ranks is the test split, the next the validation split.
  std::vector<std::uint8_t> where(g);
  Split sp;
  const auto n_test = static_cast<std::size_t>(std::llround(test_fraction * g));
  auto n_val = static_cast<std::size_t>(std::llround(validation_fraction * g));
  if (n_val == 0 && g - n_test > 1) n_val = 1;
  for (std::size_t r = 0; r < g; ++r) where[perm[r]] = r < n_test ? 2 : (r < n_test + n_val ? 1 : 0);
  sp.graphs_test = n_test;
  sp.graphs_validation = n_val;
  sp.graphs_train = g - n_test - n_val;
  for (std::size_t s = 0; s < data.size(); ++s) {
    const auto idx = static_cast<std::uint32_t>(s);
    (where[group[s]] == 2 ? sp.test : where[group[s]] == 1 ? sp.validation : sp.train).push_back(idx);
  }
  return sp;
}

std::vector<float> make_targets(const TrainingData& data, TargetKind kind, double label_weight) {
  const int n = data.n_agents, d = data.input_size();
  const std::size_t S = data.size();
  std::vector<float> y(S * n);
  for (std::size_t i = 0; i < y.size(); ++i) y[i] = data.pinning[i] ? 1.0f : 0.0f;
  if (kind == TargetKind::label) return y;
  for (std::size_t s = 0; s < S; ++s) {
    long long c = 1;
    const int k = data.cardinality[s];
    for (int i = 1; i <= k; ++i) c = c * (n - k + i) / i;
    if (c > 200000)
      throw std::invalid_argument("target min_cardinality_sets: C(" + std::to_string(n) + ", " + std::to_string(k) +
                                  ") sets per sample is too many; use target \"label\" at this N");
  }
#pragma omp parallel
  {
    pinning::RateEvaluator ev(n, data.params);
    Eigen::MatrixXd L;
    std::vector<std::uint8_t> mask(n);
    std::vector<int> combo(n);
    std::vector<double> count(n);
#pragma omp for schedule(dynamic, 256)
    for (std::int64_t s = 0; s < static_cast<std::int64_t>(S); ++s) {
      const int k = data.cardinality[s];
      if (k < 1 || k > n) continue;
      laplacian_matrix(data.laplacian.data() + s * d, n, L);
      ev.set_laplacian(L);
      std::fill(count.begin(), count.end(), 0.0);
      double total = 0;
      for (int i = 0; i < k; ++i) combo[i] = i;
      while (true) {
        std::fill(mask.begin(), mask.end(), 0);
        for (int i = 0; i < k; ++i) mask[combo[i]] = 1;
        if (ev.feasible(mask.data())) {
          total += 1;
          for (int i = 0; i < k; ++i) count[combo[i]] += 1;
        }
        int i = k - 1;
        while (i >= 0 && combo[i] == n - k + i) --i;
        if (i < 0) break;
        ++combo[i];
        for (int j = i + 1; j < k; ++j) combo[j] = combo[j - 1] + 1;
      }
      if (total == 0) continue;  // label not of minimum cardinality under these gains: keep the hard label
      for (int i = 0; i < n; ++i) {
        float& t = y[s * n + i];
        t = static_cast<float>(label_weight * t + (1.0 - label_weight) * count[i] / total);
      }
    }
  }
  return y;
}

}  // namespace pdma::trainer
