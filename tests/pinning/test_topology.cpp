// Random numbers and topology models: determinism, the WS link count and lattice, ER/BA, disruption sequences.
#include <gtest/gtest.h>

#include <set>

#include "pdma/pinning/random.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

TEST(Random, ReferenceValuesAndRanges) {
  // SplitMix64 reference: the first output from state 0 is 0xE220A8397B1DCDAF (Vigna's splitmix64.c).
  EXPECT_EQ(splitmix64(0), 0xE220A8397B1DCDAFULL);
  Rng a(42), b(42), c(43);
  std::vector<std::uint64_t> xa, xb, xc;
  for (int i = 0; i < 100; ++i) {
    xa.push_back(a());
    xb.push_back(b());
    xc.push_back(c());
  }
  EXPECT_EQ(xa, xb);
  EXPECT_NE(xa, xc);
  Rng r(7);
  std::vector<int> counts(6, 0);
  for (int i = 0; i < 60000; ++i) {
    const auto k = r.uniform_int(6);
    ASSERT_LT(k, 6u);
    ++counts[k];
    const double u = r.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
  for (int k : counts) EXPECT_NEAR(k, 10000, 500);  // > 5 sigma
  EXPECT_EQ(r.uniform_int(1), 0u);
  EXPECT_NE(derive_seed(1, {2}), derive_seed(1, {3}));
  EXPECT_NE(derive_seed(1, {2, 3}), derive_seed(1, {3, 2}));
}

TEST(Topology, WattsStrogatzLatticeAtPZero) {
  Rng rng(1);
  const Graph g = watts_strogatz(10, 4, 0.0, rng);
  EXPECT_EQ(g.n_edges(), 20);
  for (int u = 0; u < 10; ++u)
    for (int v = 0; v < 10; ++v) {
      const int d = std::min((u - v + 10) % 10, (v - u + 10) % 10);
      EXPECT_EQ(g.has_edge(u, v), d == 1 || d == 2) << u << " " << v;
    }
}

TEST(Topology, WattsStrogatzKeepsNkOver2Links) {
  for (std::uint64_t s = 0; s < 300; ++s) {
    Rng rng(s);
    const int n = 3 + static_cast<int>(rng.uniform_int(60));
    int k = 2 * static_cast<int>(rng.uniform_int(static_cast<std::uint64_t>((n - 1) / 2 + 1)));
    if (k >= n) k -= 2;
    const double p = rng.uniform01();
    const Graph g = watts_strogatz(n, k, p, rng);
    EXPECT_EQ(g.n_edges(), n * k / 2) << "n=" << n << " k=" << k << " p=" << p;
  }
  // p = 1 with a full lattice row (every agent saturated) keeps the links.
  Rng rng(3);
  EXPECT_EQ(watts_strogatz(5, 4, 1.0, rng).n_edges(), 10);
}

TEST(Topology, WattsStrogatzRewiresAboutPofTheLinks) {
  // Each lattice link is considered once and moved with probability p (a move can land back on a lattice position
  // of another link, so count links not in the lattice: between p(1 - small) and p).
  Rng rng(11);
  const int n = 100, k = 4;
  double moved = 0;
  for (int rep = 0; rep < 50; ++rep) {
    const Graph g = watts_strogatz(n, k, 0.3, rng);
    for (const Edge& e : g.edges()) {
      const int d = std::min(e.v - e.u, n - (e.v - e.u));
      if (d > 2) moved += 1;
    }
  }
  const double frac = moved / (50.0 * n * k / 2);
  EXPECT_GT(frac, 0.26);
  EXPECT_LT(frac, 0.31);
}

TEST(Topology, WattsStrogatzRefusesBadSettings) {
  Rng rng(1);
  EXPECT_THROW(watts_strogatz(10, 3, 0.1, rng), std::invalid_argument);
  EXPECT_THROW(watts_strogatz(10, 10, 0.1, rng), std::invalid_argument);
  EXPECT_THROW(watts_strogatz(10, -2, 0.1, rng), std::invalid_argument);
  EXPECT_THROW(watts_strogatz(10, 4, 1.5, rng), std::invalid_argument);
  EXPECT_THROW(watts_strogatz(10, 4, std::nan(""), rng), std::invalid_argument);
  EXPECT_THROW(watts_strogatz(0, 0, 0.1, rng), std::invalid_argument);
  EXPECT_THROW(connected_watts_strogatz(10, 0, 0.1, rng, 5), std::runtime_error);  // no links: never connected
  EXPECT_THROW(connected_watts_strogatz(10, 4, 0.1, rng, 0), std::invalid_argument);
  EXPECT_THROW(erdos_renyi(5, -0.1, rng), std::invalid_argument);
  EXPECT_THROW(barabasi_albert(5, 5, rng), std::invalid_argument);
  EXPECT_THROW(barabasi_albert(5, 0, rng), std::invalid_argument);
}

TEST(Topology, SameSeedSameGraph) {
  for (std::uint64_t s = 0; s < 20; ++s) {
    Rng a(s), b(s);
    EXPECT_EQ(watts_strogatz(30, 4, 0.4, a), watts_strogatz(30, 4, 0.4, b));
    EXPECT_EQ(connected_watts_strogatz(30, 4, 0.4, a), connected_watts_strogatz(30, 4, 0.4, b));
    EXPECT_EQ(erdos_renyi(30, 0.2, a), erdos_renyi(30, 0.2, b));
    EXPECT_EQ(barabasi_albert(30, 2, a), barabasi_albert(30, 2, b));
    std::vector<Edge> fa, fb;
    const Graph base = watts_strogatz(20, 4, 0.3, a);
    EXPECT_EQ(base, watts_strogatz(20, 4, 0.3, b));
    EXPECT_EQ(disruption_sequence(base, a, true, fa), disruption_sequence(base, b, true, fb));
    EXPECT_EQ(fa, fb);
  }
  Rng a(1), b(2);
  EXPECT_NE(watts_strogatz(30, 4, 0.4, a), watts_strogatz(30, 4, 0.4, b));
}

TEST(Topology, ConnectedVariantIsConnected) {
  Rng rng(5);
  for (int i = 0; i < 100; ++i) EXPECT_TRUE(connected_watts_strogatz(10, 2, 0.8, rng).is_connected());
}

TEST(Topology, ErdosRenyiAndBarabasiAlbert) {
  Rng rng(9);
  EXPECT_EQ(erdos_renyi(20, 0.0, rng).n_edges(), 0);
  EXPECT_EQ(erdos_renyi(20, 1.0, rng).n_edges(), 190);
  double links = 0;
  for (int i = 0; i < 200; ++i) links += erdos_renyi(20, 0.3, rng).n_edges();
  EXPECT_NEAR(links / 200, 0.3 * 190, 2.0);  // sd of the mean ~0.45
  for (int m : {1, 2, 3}) {
    const Graph g = barabasi_albert(50, m, rng);
    EXPECT_EQ(g.n_edges(), m + (50 - m - 1) * m);
    EXPECT_TRUE(g.is_connected());
  }
}

TEST(Topology, DisruptionSequenceRemovesOneExistingLinkPerStep) {
  for (std::uint64_t s = 0; s < 50; ++s) {
    Rng rng(s);
    const Graph base = connected_watts_strogatz(10, 4, 0.3, rng);
    std::vector<Edge> failed;
    const auto with = disruption_sequence(base, rng, true, failed);
    ASSERT_GE(with.size(), 2u);
    EXPECT_EQ(with.front(), base);
    EXPECT_EQ(failed.size(), with.size() - 1);
    for (std::size_t i = 0; i + 1 < with.size(); ++i) {
      EXPECT_TRUE(with[i].is_connected());
      EXPECT_TRUE(with[i].has_edge(failed[i].u, failed[i].v));
      Graph next = with[i];
      next.remove_edge(failed[i].u, failed[i].v);
      EXPECT_EQ(next, with[i + 1]);
    }
    EXPECT_FALSE(with.back().is_connected());
    Rng again(s);
    (void)connected_watts_strogatz(10, 4, 0.3, again);
    const auto without = disruption_sequence(base, again, false);
    ASSERT_EQ(without.size(), with.size() - 1);
    for (std::size_t i = 0; i < without.size(); ++i) EXPECT_EQ(without[i], with[i]);
  }
  Rng rng(1);
  const Graph split = test::graph1(4, {{1, 2}, {3, 4}});
  EXPECT_EQ(disruption_sequence(split, rng, true).size(), 1u);
  EXPECT_TRUE(disruption_sequence(split, rng, false).empty());
  EXPECT_EQ(disruption_sequence(Graph(1), rng, false).size(), 1u);
}
