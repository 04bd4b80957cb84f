// Release-only statistical checks: the exact solver against brute force on 2,000 random graphs (N <= 12) and on 12
// degraded WS graphs with N = 13..15, and the GA against the exact solver on 1,000 degraded N = 10 WS graphs
// (floors: 99% same cardinality, 98% same set).
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "pdma/pinning/solver.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

TEST(ExactVsBruteForce, TwoThousandRandomGraphs) {
  int families[3] = {0, 0, 0}, infeasible = 0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    const test::RandomCase c = test::random_case(100000 + i, 12);
    const PinningResult e = ExactSolver(c.params).solve(c.g);
    const PinningResult b = brute_force_solve(c.g, c.params);
    const std::string what = c.family + " case " + std::to_string(i) + ": " + graph_to_json(c.g);
    ASSERT_EQ(e.feasible, b.feasible) << what;
    ASSERT_EQ(e.cardinality, b.cardinality) << what;
    ASSERT_NEAR(e.lambda_min, b.lambda_min, 1e-10) << what;
    ASSERT_EQ(e.pinning, b.pinning) << what;
    families[c.family == "ws" ? 0 : c.family == "er" ? 1 : 2]++;
    infeasible += !e.feasible;
  }
  // Every family is represented, and the infeasible branch is exercised.
  for (int f : families) EXPECT_GT(f, 500);
  EXPECT_GT(infeasible, 10);
}

TEST(ExactVsBruteForce, LargerDegradedWsGraphs) {
  // N = 13..15 (the brute force's 2^N eigen-solves make this the costly end): degraded WS(N, 4, p) graphs.
  for (std::uint64_t i = 0; i < 12; ++i) {
    Rng rng(derive_seed(424242, {i}));
    const int n = 13 + static_cast<int>(i % 3);
    const Graph base = connected_watts_strogatz(n, 4, 0.1 + 0.4 * rng.uniform01(), rng);
    const auto seq = disruption_sequence(base, rng, true);
    const Graph& g = seq[rng.uniform_int(seq.size())];
    const PinningResult e = ExactSolver().solve(g);
    const PinningResult b = brute_force_solve(g, {});
    const std::string what = "case " + std::to_string(i) + ": " + graph_to_json(g);
    ASSERT_EQ(e.feasible, b.feasible) << what;
    ASSERT_EQ(e.cardinality, b.cardinality) << what;
    ASSERT_NEAR(e.lambda_min, b.lambda_min, 1e-10) << what;
    ASSERT_EQ(e.pinning, b.pinning) << what;
  }
}

TEST(ExactVsBruteForce, SixteenAgentsRandomAndSymmetricGraphs) {
  // N = 16, the brute force's limit: degraded WS and Erdos-Renyi draws, and graphs whose symmetries make many
  // k*-sets tie exactly (a ring lattice, two disjoint 8-cycles), under two gain settings.
  std::vector<std::pair<Graph, std::string>> cases;
  for (std::uint64_t i = 0; i < 3; ++i) {
    Rng rng(derive_seed(161616, {i}));
    const Graph base = connected_watts_strogatz(16, 4, 0.2 + 0.2 * static_cast<double>(i), rng);
    const auto seq = disruption_sequence(base, rng, true);
    cases.emplace_back(seq[rng.uniform_int(seq.size())], "degraded WS " + std::to_string(i));
    cases.emplace_back(erdos_renyi(16, 0.25, rng), "ER " + std::to_string(i));
  }
  {
    Rng rng(1);
    cases.emplace_back(watts_strogatz(16, 4, 0.0, rng), "ring lattice k=4");
    Graph g(16);
    for (int base : {0, 8})
      for (int u = 0; u < 8; ++u) g.add_edge(base + u, base + (u + 1) % 8);
    cases.emplace_back(g, "2 x C8");
  }
  for (const auto& [g, what] : cases)
    for (const RateParams& p : {RateParams(), RateParams(30.0, 2.0, 15.0)}) {
      const PinningResult e = ExactSolver(p).solve(g);
      const PinningResult b = brute_force_solve(g, p);
      const std::string w = what + " C=" + std::to_string(p.pinning_gain) + ": " + graph_to_json(g);
      ASSERT_EQ(e.feasible, b.feasible) << w;
      EXPECT_EQ(e.cardinality, b.cardinality) << w;
      EXPECT_NEAR(e.lambda_min, b.lambda_min, 1e-10) << w;
      EXPECT_EQ(e.pinning, b.pinning) << w;
      EXPECT_EQ(e.optimal, b.optimal) << w;
    }
}

TEST(GaVsExact, ThousandDegradedWsGraphs) {
  int same_k = 0, same_set = 0, total = 0;
  const RateParams p;  // the paper's Case 1
  const ExactSolver exact(p);
  GaSettings s;
  s.seed = 2026;
  const GaSolver ga(p, s);
  for (std::uint64_t i = 0; total < 1000; ++i) {
    Rng rng(derive_seed(31337, {i}));
    const Graph base = connected_watts_strogatz(10, 4, 0.3, rng);
    const auto seq = disruption_sequence(base, rng, false);
    const Graph& g = seq[rng.uniform_int(seq.size())];
    const PinningResult e = exact.solve(g);
    const PinningResult r = ga.solve(g, i);
    ASSERT_TRUE(r.feasible);
    same_k += r.cardinality == e.cardinality;
    same_set += r.pinning == e.pinning;
    ++total;
  }
  RecordProperty("same_cardinality", same_k);
  RecordProperty("same_set", same_set);
  std::printf("GA vs exact on %d degraded WS(10, 4, 0.3) graphs: same cardinality %d, same set %d\n", total, same_k,
              same_set);
  EXPECT_GE(same_k, 990);
  EXPECT_GE(same_set, 980);
}
