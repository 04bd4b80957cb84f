// The library's exact solver against the reference copy of the solver before the N = 20-40 speed work
// (tests/pinning/reference): on graphs of the generator's distribution (WS(N, 4, 0.2) disruption paths incl. the
// first disconnected graph), ER graphs and symmetric graphs with many ties, the same set, cardinality, flags and
// cardinality lower bound, and lambda_min within 1e-12 relative; graphs with twin agents too (the reference has no
// twin rule). The large comparisons (thousands of graphs per N) are run with the exact_equivalence program
// (docs/pinning.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "reference/exact_reference.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

namespace {

void expect_same(const Graph& g, const RateParams& p, const std::string& what) {
  const PinningResult a = reference::ReferenceExact(p).solve(g);
  const PinningResult b = ExactSolver(p).solve(g);
  const std::string ctx = what + ": " + graph_to_json(g);
  EXPECT_EQ(b.pinning, a.pinning) << ctx;
  EXPECT_EQ(b.cardinality, a.cardinality) << ctx;
  EXPECT_EQ(b.cardinality_lower_bound, a.cardinality_lower_bound) << ctx;
  EXPECT_EQ(b.feasible, a.feasible) << ctx;
  EXPECT_EQ(b.optimal, a.optimal) << ctx;
  EXPECT_LE(std::abs(b.lambda_min - a.lambda_min), 1e-12 * std::abs(a.lambda_min)) << ctx;
}

}  // namespace

TEST(ExactEquivalence, GeneratorDistribution) {
  const RateParams p(30.0, 1.0, 10.0);
  for (int n : {10, 17, 20, 24}) {
    int count = 0;
    for (std::uint64_t t = 0; count < (n <= 20 ? 120 : 40); ++t) {
      Rng rng(derive_seed(91, {static_cast<std::uint64_t>(n), t}));
      const Graph base = connected_watts_strogatz(n, 4, 0.2, rng);
      for (const Graph& g : disruption_sequence(base, rng, true)) {
        expect_same(g, p, "WS N=" + std::to_string(n));
        ++count;
      }
    }
  }
}

TEST(ExactEquivalence, ErdosRenyiAndGains) {
  const RateParams ps[] = {RateParams(30.0, 1.0, 10.0), RateParams(30.0, 0.5, 5.0), RateParams(30.0, 2.0, 15.0)};
  for (int n : {12, 18, 22}) {
    for (int i = 0; i < 40; ++i) {
      Rng rng(derive_seed(92, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(i)}));
      expect_same(erdos_renyi(n, 5.0 / (n - 1), rng), ps[i % 3], "ER N=" + std::to_string(n));
    }
  }
}

TEST(ExactEquivalence, SymmetricGraphsWithTies) {
  const RateParams ps[] = {RateParams(30.0, 1.0, 10.0), RateParams(30.0, 0.5, 5.0), RateParams(30.0, 1.0, 4.0)};
  for (int n : {12, 18, 20, 22}) {
    std::vector<Graph> gs = {test::cycle(n), test::complete(n), test::star(n), test::path(n)};
    Graph two(n);  // two disjoint cycles
    for (int c = 0; c < 2; ++c)
      for (int q = 0; q < n / 2; ++q) two.add_edge(c * (n / 2) + q, c * (n / 2) + (q + 1) % (n / 2));
    gs.push_back(two);
    Graph ring(n);  // ring lattice u -- u+1, u+2
    for (int u = 0; u < n; ++u)
      for (int j = 1; j <= 2; ++j) ring.add_edge(u, (u + j) % n);
    gs.push_back(ring);
    for (const Graph& g : gs)
      for (const RateParams& p : ps) expect_same(g, p, "symmetric N=" + std::to_string(n));
  }
}

// Twins (agents with the same neighbours, or the same closed neighbourhoods), which both searches pin only in
// their order: three leaves of one hub on a WS graph, two linked agents with the same two neighbours or two isolated
// agents, along the disruption paths (whose link failures make more twins), and K_{3, N-3} (two classes). N = 12
// is the plain search, N = 17-23 the collecting one.
TEST(ExactEquivalence, GraphsWithTwins) {
  const RateParams ps[] = {RateParams(30.0, 1.0, 10.0), RateParams(30.0, 0.5, 5.0), RateParams(30.0, 1.0, 4.0)};
  int cases = 0;
  for (int n : {12, 17, 20, 23}) {
    for (std::uint64_t t = 0; t < 8; ++t) {
      Rng rng(derive_seed(93, {static_cast<std::uint64_t>(n), t}));
      const int core = n - 5;
      const Graph ws = connected_watts_strogatz(core, 4, 0.2, rng);
      Graph g(n);
      for (int u = 0; u < core; ++u)
        for (int v = u + 1; v < core; ++v)
          if (ws.has_edge(u, v)) g.add_edge(u, v);
      const int hub = static_cast<int>(t) % core, hub2 = (hub + core / 2) % core;
      for (int q = core; q < core + 3; ++q) g.add_edge(hub, q);  // three false twins (leaves of one hub)
      // Two adjacent agents with the same neighbours (true twins), or two isolated agents (false twins).
      if (t % 2 == 0) {
        g.add_edge(core + 3, core + 4);
        for (int q : {core + 3, core + 4}) {
          g.add_edge(hub2, q);
          g.add_edge((hub2 + 1) % core, q);
        }
      }
      for (const Graph& h : disruption_sequence(g, rng, true)) {
        expect_same(h, ps[cases % 3], "twins N=" + std::to_string(n));
        ++cases;
      }
    }
    Graph kb(n);  // K_{3, N-3}: two twin classes, orbits of up to C(N-3, p) sets
    for (int u = 0; u < 3; ++u)
      for (int v = 3; v < n; ++v) kb.add_edge(u, v);
    for (const RateParams& p : ps) expect_same(kb, p, "K_{3,N-3} N=" + std::to_string(n));
  }
  EXPECT_GT(cases, 100);
}
