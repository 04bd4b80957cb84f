// Exact solver: closed forms, the brute-force reference, monotonicity, infeasible problems, the paper's case.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "pdma/core/json_reader.hpp"
#include "pdma/pinning/solver.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;
using pdma::pinning::test::graph1;

namespace {

// lambda_min for K_N with s pins (closed form derived in docs/pinning.md: the eigenvector is constant on the
// pinned and on the unpinned agents, giving the 2x2 block [[N - s + C, -(N - s)], [-s, s]]).
double complete_lambda(int n, int s, double c) {
  if (s == 0) return 0.0;
  if (s == n) return c;
  const double t = n + c;
  return (t - std::sqrt(t * t - 4.0 * c * s)) / 2.0;
}

void expect_same(const PinningResult& exact, const PinningResult& brute, const std::string& what) {
  ASSERT_EQ(exact.feasible, brute.feasible) << what;
  EXPECT_EQ(exact.cardinality, brute.cardinality) << what;
  EXPECT_NEAR(exact.lambda_min, brute.lambda_min, 1e-10) << what;
  EXPECT_EQ(exact.pinning, brute.pinning) << what;
  EXPECT_EQ(exact.optimal, brute.optimal) << what;
}

}  // namespace

TEST(Exact, CompleteGraphClosedForm) {
  for (int n : {2, 3, 5, 8, 12}) {
    for (double c : {0.5, 1.0, 3.0}) {
      const RateParams p(30.0, c, 10.0);
      int kstar = 0;
      while (complete_lambda(n, kstar, c) < p.mu_star()) ++kstar;
      const PinningResult r = ExactSolver(p).solve(test::complete(n));
      ASSERT_TRUE(r.feasible);
      EXPECT_EQ(r.cardinality, kstar) << "N=" << n << " C=" << c;
      EXPECT_NEAR(r.lambda_min, complete_lambda(n, kstar, c), 1e-12);
      // Every k-set ties: the tie rule picks DG1..DGk.
      PinSet first(kstar);
      for (int i = 0; i < kstar; ++i) first[i] = i;
      EXPECT_EQ(r.pinning, first);
      EXPECT_TRUE(r.optimal);
    }
  }
}

TEST(Exact, SingleAgent) {
  const PinningResult r = ExactSolver().solve(Graph(1));
  EXPECT_TRUE(r.feasible);
  EXPECT_EQ(r.pinning, PinSet{0});
  EXPECT_DOUBLE_EQ(r.lambda_min, 1.0);  // L = 0, so lambda = C
  EXPECT_DOUBLE_EQ(r.rate, 30.0);
}

TEST(Exact, NoLinksEveryAgentPinned) {
  for (int n : {2, 5, 9}) {
    const PinningResult r = ExactSolver().solve(Graph(n));
    EXPECT_TRUE(r.feasible);
    EXPECT_EQ(r.cardinality, n);
    EXPECT_DOUBLE_EQ(r.lambda_min, 1.0);
  }
}

TEST(Exact, DisconnectedGraphOnePinPerComponentAtLeast) {
  // K4 + K4 + K1: each K4 needs 2 pins (C = 1, mu* = 1/3), the isolated agent 1.
  Graph g(9);
  for (int base : {0, 4})
    for (int u = 0; u < 4; ++u)
      for (int v = u + 1; v < 4; ++v) g.add_edge(base + u, base + v);
  const PinningResult r = ExactSolver().solve(g);
  ASSERT_TRUE(r.feasible);
  EXPECT_EQ(r.pinning, (PinSet{0, 1, 4, 5, 8}));
  EXPECT_NEAR(r.lambda_min, complete_lambda(4, 2, 1.0), 1e-12);
  expect_same(r, brute_force_solve(g, {}), "K4+K4+K1");
}

TEST(Exact, InfeasibleWhenPinningGainBelowMuStar) {
  // C = 0.2 < mu* = 1/3: even pinning every agent gives lambda_min = C.
  const RateParams p(30.0, 0.2, 10.0);
  const Graph g = test::cycle(6);
  const PinningResult r = ExactSolver(p).solve(g);
  EXPECT_FALSE(r.feasible);
  EXPECT_FALSE(r.optimal);
  EXPECT_EQ(r.cardinality, 6);
  EXPECT_NEAR(r.lambda_min, 0.2, 1e-12);
  EXPECT_NEAR(r.rate, 6.0, 1e-10);
  expect_same(r, brute_force_solve(g, p), "infeasible cycle");
}

TEST(Exact, RefusesTooLargeGraphs) {
  EXPECT_THROW(ExactSolver({}, 10).solve(Graph(11)), std::invalid_argument);
  EXPECT_THROW(ExactSolver({}, 0), std::invalid_argument);
  EXPECT_THROW(ExactSolver({}, ExactSolver::kMaxAgents + 1), std::invalid_argument);
  EXPECT_THROW(ExactSolver().solve(Graph(ExactSolver::kMaxAgents + 1)), std::invalid_argument);
}

namespace {

// G (m agents) on the ids first, first + 2, ... of an n-agent graph whose other agents are isolated.
struct Embedded {
  Graph g;
  std::vector<int> id;  // id[u]: G's agent u in the large graph
};
Embedded embed(const Graph& small, int n, int first) {
  Embedded e{Graph(n), {}};
  for (int u = 0; u < small.n_agents(); ++u) e.id.push_back(first + 2 * u);
  for (int u = 0; u < small.n_agents(); ++u)
    for (int v = u + 1; v < small.n_agents(); ++v)
      if (small.has_edge(u, v)) e.g.add_edge(e.id[u], e.id[v]);
  return e;
}

// The optimum of the embedded graph from G's: every isolated agent must be pinned (an unpinned component has
// lambda_min = 0) and a pinned one has lambda_min = C, so the optimal set is G's moved to its ids plus the isolated
// agents, with lambda_min = min(lambda*(G), C). The ids keep G's order, so the tie rule (the lexicographically
// smallest agent list) picks the same set.
PinningResult embedded_optimum(const Embedded& e, const PinningResult& small, double pinning_gain) {
  PinningResult r = small;
  std::vector<std::uint8_t> in_g(static_cast<std::size_t>(e.g.n_agents()), 0);
  for (int a : e.id) in_g[a] = 1;
  r.pinning.clear();
  for (int a = 0; a < e.g.n_agents(); ++a)
    if (!in_g[a]) r.pinning.push_back(a);
  for (int u : small.pinning) r.pinning.push_back(e.id[u]);
  std::sort(r.pinning.begin(), r.pinning.end());
  r.cardinality = static_cast<int>(r.pinning.size());
  r.lambda_min = std::min(small.lambda_min, pinning_gain);
  return r;
}

}  // namespace

// Above 64 agents a set of agents spans two 64-bit mask words: graphs of N <= 12 placed across the boundary
// (ids 58, 60, ..., up to 80) in N = 100 have the brute-force optimum of the small graph.
TEST(Exact, AboveSixtyFourAgentsMatchesTheBruteForceOfAnEmbeddedGraph) {
  for (std::uint64_t i = 0; i < 30; ++i) {
    const test::RandomCase c = test::random_case(7000 + i, 12);
    const Embedded e = embed(c.g, 100, 58);
    const PinningResult want = embedded_optimum(e, brute_force_solve(c.g, c.params), c.params.pinning_gain);
    expect_same(ExactSolver(c.params).solve(e.g), want, c.family + " case " + std::to_string(i) + ": " +
                                                             graph_to_json(c.g));
  }
}

TEST(Exact, MatchesBruteForceOnRandomGraphsQuick) {
  // The full 2,000-graph comparison is in pinning_ga_floor_tests (Release only); this subset also runs under ASan.
  for (std::uint64_t i = 0; i < 150; ++i) {
    const test::RandomCase c = test::random_case(i, 10);
    expect_same(ExactSolver(c.params).solve(c.g), brute_force_solve(c.g, c.params),
                c.family + " case " + std::to_string(i) + ": " + graph_to_json(c.g));
  }
}

TEST(Exact, TiesOnSymmetricGraphsMatchBruteForce) {
  // Ring lattices (WS at p = 0), cycles, stars, complete bipartite graphs and disjoint copies: their symmetries make
  // many k*-sets tie exactly, so the tie rule (decided at the search's leaves from inverse-iteration bounds) picks
  // the set; the brute force applies the rule to all 2^N sets directly.
  std::vector<std::pair<Graph, std::string>> cases;
  for (int n : {5, 6, 8, 9, 12}) {
    Rng rng(1);
    cases.emplace_back(watts_strogatz(n, 4, 0.0, rng), "ring lattice k=4 N=" + std::to_string(n));
    cases.emplace_back(test::cycle(n), "cycle N=" + std::to_string(n));
    cases.emplace_back(test::star(n), "star N=" + std::to_string(n));
  }
  for (auto [a, b] : std::vector<std::pair<int, int>>{{2, 3}, {3, 3}, {3, 5}, {4, 6}}) {
    Graph g(a + b);
    for (int u = 0; u < a; ++u)
      for (int v = 0; v < b; ++v) g.add_edge(u, a + v);
    cases.emplace_back(g, "K" + std::to_string(a) + "," + std::to_string(b));
  }
  {
    Graph g(12);  // three disjoint 4-cycles
    for (int base : {0, 4, 8})
      for (int u = 0; u < 4; ++u) g.add_edge(base + u, base + (u + 1) % 4);
    cases.emplace_back(g, "3 x C4");
  }
  for (const auto& [g, what] : cases)
    for (const RateParams& p : {RateParams(), RateParams(30.0, 2.0, 15.0)})
      expect_same(ExactSolver(p).solve(g), brute_force_solve(g, p), what + " C=" + std::to_string(p.pinning_gain));
}

TEST(Exact, OptimumIsMonotoneUnderLinkFailures) {
  // Removing a link never raises lambda_min (L loses a PSD term): along a disruption sequence k* never falls,
  // and at equal k* the optimal lambda_min never rises.
  for (std::uint64_t s = 0; s < 30; ++s) {
    Rng rng(derive_seed(77, {s}));
    const auto seq = disruption_sequence(connected_watts_strogatz(10, 4, 0.3, rng), rng, true);
    int prev_k = 0;
    double prev_lam = 1e300;
    for (const Graph& g : seq) {
      const PinningResult r = ExactSolver().solve(g);
      ASSERT_GE(r.cardinality, prev_k);
      if (r.cardinality == prev_k) {
        EXPECT_LE(r.lambda_min, prev_lam + 1e-12);
      }
      prev_k = r.cardinality;
      prev_lam = r.lambda_min;
    }
  }
}

namespace {
struct PaperRow {
  std::string graph;
  PinSet pinning;
  bool feasible;
  double rate;
  double tolerance;
};
}  // namespace

TEST(Exact, PaperCaseSetsAndRates) {
  const std::string dir = std::string(PDMA_SOURCE_DIR);
  const nlohmann::json ref = pdma::io::read_json_file(dir + "/tests/data/pinning/paper_case.json");
  const RateParams p(ref.at("control_gain").get<double>(), ref.at("pinning_gain").get<double>(),
                     ref.at("rho_star").get<double>());
  int checked = 0;
  for (const auto& row : ref.at("optimal")) {
    const Graph g = read_graph_file(dir + "/" + row.at("graph").get<std::string>());
    const PinningResult r = ExactSolver(p).solve(g);
    PinSet expect;
    for (int id : row.at("pinning").get<std::vector<int>>()) expect.push_back(id - 1);
    EXPECT_EQ(r.pinning, expect) << row.at("graph");
    EXPECT_TRUE(r.feasible);
    EXPECT_TRUE(r.optimal);
    EXPECT_NEAR(r.rate, row.at("rate").get<double>(), ref.at("rate_tolerance").get<double>()) << row.at("graph");
    ++checked;
  }
  for (const auto& row : ref.at("given_sets")) {
    const Graph g = read_graph_file(dir + "/" + row.at("graph").get<std::string>());
    PinSet s;
    for (int id : row.at("pinning").get<std::vector<int>>()) s.push_back(id - 1);
    const PinningResult r = evaluate_set(g, s, p);
    EXPECT_EQ(r.feasible, row.at("feasible").get<bool>());
    EXPECT_NEAR(r.rate, row.at("rate").get<double>(), ref.at("rate_tolerance").get<double>());
    ++checked;
  }
  EXPECT_EQ(checked, 4);
}

TEST(Exact, PaperDisruptedGraphsAreTheNamedLinkRemovals) {
  const std::string dir = std::string(PDMA_SOURCE_DIR) + "/cases/comm/";
  Graph ga = read_graph_file(dir + "paper-ga.json");
  EXPECT_EQ(ga.n_edges(), 20);
  for (auto [u, v] : std::vector<std::pair<int, int>>{{1, 3}, {1, 5}, {1, 10}, {2, 3}, {2, 10}, {4, 5}, {6, 8}})
    ga.remove_edge(u - 1, v - 1);
  EXPECT_EQ(ga, read_graph_file(dir + "paper-gb.json"));
  ga.remove_edge(0, 6);  // {DG1, DG7}
  EXPECT_EQ(ga, read_graph_file(dir + "paper-gc.json"));
}

namespace {

// The bounds a budgeted result reports hold the unbudgeted optimum `opt`: lower bound <= k* <= cardinality; at
// cardinality k*, returned lambda <= lambda* <= lambda_upper_bound; the returned set is feasible and its lambda_min
// is the eigen-solver's; an optimal result is the unbudgeted one.
void expect_sound(const Graph& g, const RateParams& p, const PinningResult& b, const PinningResult& opt,
                  const std::string& what) {
  ASSERT_EQ(b.feasible, opt.feasible) << what;
  if (!opt.feasible) return;
  EXPECT_EQ(b.cardinality, static_cast<int>(b.pinning.size())) << what;
  EXPECT_NEAR(b.lambda_min, lambda_min(g, b.pinning, p.pinning_gain), 1e-10) << what;
  EXPECT_GE(b.lambda_min, p.mu_star() * (1.0 - 1e-12)) << what;
  EXPECT_LE(b.cardinality_lower_bound, opt.cardinality) << what;
  EXPECT_GE(b.cardinality, opt.cardinality) << what;
  EXPECT_GE(b.lambda_upper_bound, b.lambda_min) << what;
  if (b.cardinality == opt.cardinality) {
    EXPECT_LE(b.lambda_min, opt.lambda_min * (1.0 + 1e-12)) << what;
    EXPECT_GE(b.lambda_upper_bound, opt.lambda_min) << what;
  }
  if (b.optimal) {
    EXPECT_FALSE(b.stopped) << what;
    EXPECT_EQ(b.pinning, opt.pinning) << what;
    EXPECT_EQ(b.lambda_min, opt.lambda_min) << what;
    EXPECT_EQ(b.cardinality_lower_bound, b.cardinality) << what;
  } else {
    EXPECT_TRUE(b.stopped) << what;
  }
}

}  // namespace

TEST(ExactBudget, BudgetedRunsReportSoundBounds) {
  int stopped = 0, stopped_after_k = 0;
  for (std::uint64_t i = 0; i < 60; ++i) {
    const test::RandomCase c = test::random_case(5000 + i, 16);
    const PinningResult opt = ExactSolver(c.params).solve(c.g);
    EXPECT_TRUE(opt.optimal || !opt.feasible);
    EXPECT_FALSE(opt.stopped);
    for (std::int64_t limit : {1, 3, 10, 40, 200, 2000}) {
      ExactBudget budget;
      budget.node_limit = limit;
      const std::string what = c.family + " case " + std::to_string(i) + " node_limit " + std::to_string(limit) +
                               ": " + graph_to_json(c.g);
      const PinningResult b = ExactSolver(c.params, 64, budget).solve(c.g);
      expect_sound(c.g, c.params, b, opt, what);
      stopped += b.stopped;
      stopped_after_k += b.stopped && b.cardinality_lower_bound == b.cardinality;
      // The same budget gives the same result (node budgets are deterministic).
      const PinningResult again = ExactSolver(c.params, 64, budget).solve(c.g);
      EXPECT_EQ(again.pinning, b.pinning) << what;
      EXPECT_EQ(again.lambda_min, b.lambda_min) << what;
      // With a warm start the bounds hold as well.
      ExactHint h;
      h.incumbent = opt.feasible ? opt.pinning : PinSet{};
      for (int q = c.g.n_agents() - 1; q >= 0; --q) h.priority.push_back(q);
      expect_sound(c.g, c.params, ExactSolver(c.params, 64, budget).solve(c.g, h), opt, what + " (hinted)");
    }
  }
  EXPECT_GT(stopped, 60);           // the budgets do bind
  EXPECT_GT(stopped_after_k, 10);   // and some stop with k* proven but lambda_min open
}

// Above 16 agents the size-k search is the collecting search (docs/pinning.md): its budgeted runs too.
TEST(ExactBudget, BudgetedRunsReportSoundBoundsAbove16Agents) {
  int stopped = 0, count = 0;
  for (std::uint64_t t = 0; count < 40; ++t) {
    const int n = 17 + static_cast<int>(t % 6);
    Rng rng(derive_seed(6100, {t}));
    const Graph base = connected_watts_strogatz(n, 4, 0.2, rng);
    const auto seq = disruption_sequence(base, rng, true);
    for (std::size_t q = 0; q < seq.size(); q += 3, ++count) {
      const Graph& g = seq[q];
      const RateParams p(30.0, 1.0, 10.0);
      const PinningResult opt = ExactSolver(p).solve(g);
      EXPECT_TRUE(opt.optimal || !opt.feasible);
      for (std::int64_t limit : {1, 10, 100, 1000, 10000}) {
        ExactBudget budget;
        budget.node_limit = limit;
        const std::string what =
            "N=" + std::to_string(n) + " node_limit " + std::to_string(limit) + ": " + graph_to_json(g);
        const PinningResult b = ExactSolver(p, 64, budget).solve(g);
        expect_sound(g, p, b, opt, what);
        stopped += b.stopped;
        const PinningResult again = ExactSolver(p, 64, budget).solve(g);
        EXPECT_EQ(again.pinning, b.pinning) << what;
        EXPECT_EQ(again.lambda_min, b.lambda_min) << what;
        ExactHint h;
        h.incumbent = opt.pinning;
        expect_sound(g, p, ExactSolver(p, 64, budget).solve(g, h), opt, what + " (hinted)");
      }
    }
  }
  EXPECT_GT(stopped, 40);
}

// The anytime answer of a budgeted solve at N = 40: with 20,000 search nodes (about 1 ms) the descent from the
// fail-first prefix reaches k* on most graphs of the generator's distribution (93% in BM_BudgetedExactVsGa/40; a
// budget spent only upwards from k_lb returned the degree heuristic's set, 21.2 pins on average against k* = 16 on
// 10 such graphs), and the bounds hold the unbudgeted optimum.
TEST(ExactBudget, AnytimeAnswerAtN40IsNearTheOptimum) {
  const RateParams p(30.0, 1.0, 10.0);
  ExactBudget budget;
  budget.node_limit = 20000;
  int at_optimum = 0;
  const int graphs = 8;
  for (std::uint64_t t = 0; t < graphs; ++t) {
    Rng rng(derive_seed(6200, {t}));
    const auto seq = disruption_sequence(connected_watts_strogatz(40, 4, 0.2, rng), rng, true);
    const Graph& g = seq[seq.size() / 2];
    const PinningResult opt = ExactSolver(p).solve(g);
    const PinningResult b = ExactSolver(p, 64, budget).solve(g);
    const std::string what = "graph " + std::to_string(t) + ": " + graph_to_json(g);
    expect_sound(g, p, b, opt, what);
    EXPECT_LE(b.cardinality, opt.cardinality + 1) << what;
    at_optimum += b.cardinality == opt.cardinality;
  }
  EXPECT_GE(at_optimum, graphs - 2);
}

// The same above 64 agents: N = 30 graphs of the generator's distribution on the ids 40, 42, ..., 98 of N = 100,
// their optimum from the N = 30 solve. Unbudgeted, the solve returns it; budgeted, its bounds hold it.
TEST(ExactBudget, BudgetedRunsReportSoundBoundsAt100Agents) {
  const RateParams p(30.0, 1.0, 10.0);
  int stopped = 0;
  for (std::uint64_t t = 0; t < 4; ++t) {
    Rng rng(derive_seed(6300, {t}));
    const auto seq = disruption_sequence(connected_watts_strogatz(30, 4, 0.2, rng), rng, true);
    const Embedded e = embed(seq[seq.size() / 2], 100, 40);
    const PinningResult opt = embedded_optimum(e, ExactSolver(p).solve(seq[seq.size() / 2]), p.pinning_gain);
    const std::string what = "graph " + std::to_string(t) + ": " + graph_to_json(e.g);
    const PinningResult full = ExactSolver(p).solve(e.g);
    EXPECT_TRUE(full.optimal) << what;
    EXPECT_EQ(full.pinning, opt.pinning) << what;
    EXPECT_NEAR(full.lambda_min, opt.lambda_min, 1e-12 * opt.lambda_min) << what;
    for (std::int64_t limit : {10, 300, 3000}) {
      ExactBudget budget;
      budget.node_limit = limit;
      const PinningResult b = ExactSolver(p, ExactSolver::kMaxAgents, budget).solve(e.g);
      expect_sound(e.g, p, b, full, what + " node_limit " + std::to_string(limit));
      stopped += b.stopped;
    }
  }
  EXPECT_GT(stopped, 4);  // the budgets do bind
}

// Under the smallest budget (one search node) the answer is the fail-first prefix after the drop pass: a feasible
// set from which no single agent can be unpinned, by Eigen's eigenvalues (up to the pass's margin, d_a > 1e-9:
// lambda_min of every such subset below mu* (1 + 1e-6)). Without the pass the test fails: the prefix alone keeps
// agents that can go (on 16 N = 100 path graphs it averages 62.2 pins, 52.9 after the pass).
TEST(ExactBudget, TheSmallestBudgetAnswersWithAMinimalSet) {
  const RateParams p(30.0, 1.0, 10.0);
  ExactBudget budget;
  budget.node_limit = 1;
  for (int n : {20, 40, 64, 100}) {
    for (std::uint64_t t = 0; t < 3; ++t) {
      Rng rng(derive_seed(6400, {static_cast<std::uint64_t>(n), t}));
      const auto seq = disruption_sequence(connected_watts_strogatz(n, 4, 0.2, rng), rng, true);
      const Graph& g = seq[seq.size() / 2];
      const PinningResult r = ExactSolver(p, ExactSolver::kMaxAgents, budget).solve(g);
      const std::string what = "N=" + std::to_string(n) + " graph " + std::to_string(t) + ": " + graph_to_json(g);
      ASSERT_TRUE(r.feasible) << what;
      EXPECT_TRUE(r.stopped) << what;
      EXPECT_GE(lambda_min(g, r.pinning, p.pinning_gain), p.mu_star() * (1.0 - 1e-12)) << what;
      for (std::size_t drop = 0; drop < r.pinning.size(); ++drop) {
        PinSet s = r.pinning;
        s.erase(s.begin() + static_cast<std::ptrdiff_t>(drop));
        EXPECT_LT(lambda_min(g, s, p.pinning_gain), p.mu_star() * (1.0 + 1e-6))
            << what << " without agent " << r.pinning[drop];
      }
    }
  }
}

TEST(ExactBudget, TimeLimitStopsALargeSearchWithAFeasibleSet) {
  Rng rng(2027);
  const Graph g = connected_watts_strogatz(60, 4, 0.2, rng);
  ExactBudget budget;
  budget.time_limit_s = 0.01;
  const PinningResult r = ExactSolver({}, 64, budget).solve(g);
  EXPECT_TRUE(r.feasible);
  EXPECT_LT(r.elapsed_s, 5.0);
  EXPECT_NEAR(r.lambda_min, lambda_min(g, r.pinning, 1.0), 1e-10);
  EXPECT_LE(r.cardinality_lower_bound, r.cardinality);
  EXPECT_GE(r.cardinality_lower_bound, 1);
  EXPECT_GE(r.lambda_upper_bound, r.lambda_min);
  if (!r.optimal) {
    EXPECT_TRUE(r.stopped);
  }
}

// N = 100 and N = 128 under a node budget: a feasible set with its own lambda_min, and bounds around it.
TEST(ExactBudget, NodeLimitAtTheLargestSizes) {
  for (int n : {100, ExactSolver::kMaxAgents}) {
    Rng rng(derive_seed(2028, {static_cast<std::uint64_t>(n)}));
    const auto seq = disruption_sequence(connected_watts_strogatz(n, 4, 0.2, rng), rng, true);
    for (std::size_t q : {std::size_t{0}, seq.size() - 1}) {
      const Graph& g = seq[q];
      ExactBudget budget;
      budget.node_limit = 5000;
      const PinningResult r = ExactSolver({}, ExactSolver::kMaxAgents, budget).solve(g);
      const std::string what = "N=" + std::to_string(n) + " graph " + std::to_string(q);
      EXPECT_TRUE(r.feasible) << what;
      EXPECT_TRUE(r.stopped) << what;
      EXPECT_FALSE(r.optimal) << what;
      EXPECT_NEAR(r.lambda_min, lambda_min(g, r.pinning, 1.0), 1e-10) << what;
      EXPECT_GE(r.lambda_min, RateParams().mu_star()) << what;
      EXPECT_LE(r.cardinality_lower_bound, r.cardinality) << what;
      EXPECT_GE(r.lambda_upper_bound, r.lambda_min) << what;
    }
  }
}

TEST(ExactBudget, BadBudgetsThrow) {
  ExactBudget b;
  b.node_limit = -1;
  EXPECT_THROW(ExactSolver({}, 64, b), std::invalid_argument);
  b = {};
  b.time_limit_s = -0.5;
  EXPECT_THROW(ExactSolver({}, 64, b), std::invalid_argument);
  b.time_limit_s = std::nan("");
  EXPECT_THROW(ExactSolver({}, 64, b), std::invalid_argument);
}
