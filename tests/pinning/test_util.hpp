// Helpers shared by the pinning tests.
#pragma once

#include <string>
#include <vector>

#include "pdma/pinning/graph.hpp"

namespace pdma::pinning::test {

/// A graph from 1-based links, as written in the paper.
inline Graph graph1(int n, const std::vector<std::pair<int, int>>& links) {
  Graph g(n);
  for (auto [u, v] : links) g.add_edge(u - 1, v - 1);
  return g;
}

inline Graph complete(int n) {
  Graph g(n);
  for (int u = 0; u < n; ++u)
    for (int v = u + 1; v < n; ++v) g.add_edge(u, v);
  return g;
}
inline Graph star(int n) {
  Graph g(n);
  for (int v = 1; v < n; ++v) g.add_edge(0, v);
  return g;
}
inline Graph path(int n) {
  Graph g(n);
  for (int v = 1; v < n; ++v) g.add_edge(v - 1, v);
  return g;
}
inline Graph cycle(int n) {
  Graph g = path(n);
  g.add_edge(0, n - 1);
  return g;
}

}  // namespace pdma::pinning::test

#include "pdma/pinning/random.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/topology.hpp"

namespace pdma::pinning::test {

/// Case i of the random families the solvers are checked on (N <= nmax): WS, ER and degraded WS graphs, with
/// a few gain settings besides the paper's. Deterministic in i.
struct RandomCase {
  Graph g;
  RateParams params;
  std::string family;
};

inline RandomCase random_case(std::uint64_t i, int nmax) {
  Rng rng(derive_seed(20260601, {i}));
  const int n = 3 + static_cast<int>(rng.uniform_int(static_cast<std::uint64_t>(nmax - 2)));  // 3..nmax
  RandomCase c;
  const auto family = rng.uniform_int(3);
  if (family == 0) {
    const int k = n > 4 && rng.bernoulli(0.6) ? 4 : 2;
    c.g = watts_strogatz(n, k, rng.uniform01(), rng);
    c.family = "ws";
  } else if (family == 1) {
    c.g = erdos_renyi(n, 0.15 + 0.6 * rng.uniform01(), rng);
    c.family = "er";
  } else {
    const int k = n > 4 ? 4 : 2;
    const Graph base = watts_strogatz(n, k, rng.uniform01(), rng);
    auto seq = disruption_sequence(base, rng, true);
    if (seq.empty()) seq.push_back(base);
    c.g = seq[rng.uniform_int(seq.size())];
    c.family = "degraded";
  }
  // Mostly the paper's Case 1; sometimes other gains and targets (some infeasible: C < mu*).
  const auto pk = rng.uniform_int(8);
  if (pk == 5) c.params = RateParams(30.0, 2.0, 15.0);
  else if (pk == 6) c.params = RateParams(10.0, 0.5, 2.0);
  else if (pk == 7) c.params = RateParams(30.0, 1.0, 5.0 + 30.0 * rng.uniform01());
  return c;
}

}  // namespace pdma::pinning::test
