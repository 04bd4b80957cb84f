// Exactly labelled training data in memory, shared by the trainer tests.
#pragma once

#include <cstdint>
#include <vector>

#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer::test {

/// Appends g with its exact label.
inline void append_exact(TrainingData& d, const pinning::Graph& g) {
  const auto r = pinning::ExactSolver(d.params).solve(g);
  std::vector<float> v(d.input_size());
  pinning::vectorize_laplacian(g, v.data());
  d.laplacian.insert(d.laplacian.end(), v.begin(), v.end());
  std::vector<std::uint8_t> mask(d.n_agents, 0);
  for (int a : r.pinning) mask[a] = 1;
  d.pinning.insert(d.pinning.end(), mask.begin(), mask.end());
  d.cardinality.push_back(static_cast<std::uint8_t>(r.cardinality));
  d.rate.push_back(r.rate);
  d.optimal.push_back(r.optimal);
}

/// Watts-Strogatz (k = 4, p = 0.3) base graphs on n agents with their whole disruption paths, exact labels.
inline TrainingData exact_labelled(int n, int topologies, std::uint64_t seed) {
  TrainingData d;
  d.n_agents = n;
  d.name = "exact";
  pinning::Rng rng(seed);
  for (int t = 0; t < topologies; ++t) {
    const auto base = pinning::connected_watts_strogatz(n, 4, 0.3, rng);
    for (const auto& g : pinning::disruption_sequence(base, rng, true)) append_exact(d, g);
  }
  return d;
}

}  // namespace pdma::trainer::test
