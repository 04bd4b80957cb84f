// Random communication topologies (seeded, deterministic) and the link-failure process of the Monte Carlo study
// (paper Section IV-C, Fig. 4).
#pragma once

#include <cstdint>
#include <vector>

#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/random.hpp"

namespace pdma::pinning {

/// Watts-Strogatz small world: ring lattice with k/2 neighbours on each side, then each lattice link (u, u+j)
/// (j = 1..k/2 outer loop, u = 0..N-1 inner loop) rewired with probability p to (u, w), w uniform among agents
/// that are neither u nor already linked to u (the procedure of networkx's watts_strogatz_graph).
/// Throws std::invalid_argument unless k is even, 0 <= k < N and 0 <= p <= 1.
Graph watts_strogatz(int n, int k, double p, Rng& rng);
/// Connected variant: redraws until connected, at most `max_tries` times; throws std::runtime_error beyond.
Graph connected_watts_strogatz(int n, int k, double p, Rng& rng, int max_tries = 1000);
/// Erdos-Renyi G(n, p): every pair linked independently with probability p.
Graph erdos_renyi(int n, double p, Rng& rng);
/// Barabasi-Albert: start from a star on m + 1 agents... each new agent links to m distinct existing agents chosen
/// with probability proportional to degree. Throws std::invalid_argument unless 1 <= m < n.
Graph barabasi_albert(int n, int m, Rng& rng);

/// The disruption process: uniformly random existing links fail one at a time. Returns the sequence of graphs
/// starting with `base` (which is included), each with one link fewer, until the first disconnected graph, which is
/// included when `include_disconnected` is true. A disconnected `base` gives {base} (or {} if it is excluded).
std::vector<Graph> disruption_sequence(const Graph& base, Rng& rng, bool include_disconnected);
/// Same, also reporting the failed link of each step (failed[i] is the link removed to go from graph i to i+1).
std::vector<Graph> disruption_sequence(const Graph& base, Rng& rng, bool include_disconnected,
                                       std::vector<Edge>& failed);

}  // namespace pdma::pinning
