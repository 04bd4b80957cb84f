// Exact solver warm start (ExactHint): every hint, good, bad or adversarial, gives the unhinted result.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

namespace {

// Identical, not merely close: the hinted solver searches size k* exactly as the unhinted one does.
void expect_identical(const PinningResult& hinted, const PinningResult& plain, const std::string& what) {
  EXPECT_EQ(hinted.pinning, plain.pinning) << what;
  EXPECT_EQ(hinted.cardinality, plain.cardinality) << what;
  EXPECT_EQ(hinted.lambda_min, plain.lambda_min) << what;
  EXPECT_EQ(hinted.rate, plain.rate) << what;
  EXPECT_EQ(hinted.feasible, plain.feasible) << what;
  EXPECT_EQ(hinted.optimal, plain.optimal) << what;
}

std::vector<int> shuffled(int n, Rng& rng) {
  std::vector<int> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[i] = i;
  for (int i = n - 1; i > 0; --i) std::swap(v[i], v[rng.uniform_int(static_cast<std::uint64_t>(i) + 1)]);
  return v;
}

// The agents of `first`, then the others, each group in increasing id.
std::vector<int> first_then_rest(const PinSet& first, int n) {
  std::vector<int> v = first;
  for (int i = 0; i < n; ++i)
    if (std::find(first.begin(), first.end(), i) == first.end()) v.push_back(i);
  return v;
}

}  // namespace

TEST(ExactHint, EveryHintGivesTheUnhintedResult) {
  int infeasible_incumbents = 0, feasible_incumbents = 0, infeasible_problems = 0;
  for (std::uint64_t i = 0; i < 300; ++i) {
    test::RandomCase c = test::random_case(1000 + i, 12);
    if (i % 10 == 9) c.params = RateParams(30.0, 0.25, 10.0);  // C < mu*: infeasible whatever the set
    const int n = c.g.n_agents();
    const ExactSolver solver(c.params);
    const PinningResult plain = solver.solve(c.g);
    infeasible_problems += !plain.feasible;
    Rng rng(derive_seed(4242, {i}));
    std::vector<std::pair<ExactHint, std::string>> hints;
    hints.push_back({ExactHint{}, "empty"});
    hints.push_back({ExactHint{shuffled(n, rng), {}}, "random priority"});
    {
      auto p = shuffled(n, rng);
      p.resize(static_cast<std::size_t>(rng.uniform_int(static_cast<std::uint64_t>(n))));
      hints.push_back({ExactHint{p, {}}, "partial random priority"});
    }
    hints.push_back({ExactHint{first_then_rest(plain.pinning, n), {}}, "oracle priority"});
    {  // adversarial: the optimal set's agents last
      auto p = first_then_rest(plain.pinning, n);
      std::rotate(p.begin(), p.begin() + static_cast<long>(plain.pinning.size()), p.end());
      hints.push_back({ExactHint{p, {}}, "optimal agents last"});
    }
    {
      std::vector<int> p(static_cast<std::size_t>(n));
      for (int q = 0; q < n; ++q) p[q] = n - 1 - q;
      hints.push_back({ExactHint{p, {}}, "reversed priority"});
    }
    hints.push_back({ExactHint{{}, plain.pinning}, "optimal incumbent"});
    {
      PinSet all(static_cast<std::size_t>(n));
      for (int q = 0; q < n; ++q) all[q] = q;
      hints.push_back({ExactHint{{}, all}, "all agents as incumbent"});
      hints.push_back({ExactHint{shuffled(n, rng), all}, "all agents + random priority"});
    }
    {  // a random set: feasible or not, whichever it is
      PinSet s;
      for (int q = 0; q < n; ++q)
        if (rng.bernoulli(0.5)) s.push_back(q);
      std::reverse(s.begin(), s.end());  // order must not matter
      const bool feasible = evaluate_set(c.g, s, c.params).feasible;
      if (!s.empty()) (feasible ? feasible_incumbents : infeasible_incumbents) += 1;
      hints.push_back({ExactHint{shuffled(n, rng), s}, "random incumbent"});
    }
    if (plain.feasible && plain.cardinality > 1) {  // an infeasible "incumbent": the optimal set minus one agent
      PinSet s = plain.pinning;
      s.erase(s.begin() + static_cast<long>(rng.uniform_int(s.size())));
      ASSERT_FALSE(evaluate_set(c.g, s, c.params).feasible);
      ++infeasible_incumbents;
      hints.push_back({ExactHint{{}, s}, "infeasible incumbent (k* - 1 agents)"});
      hints.push_back({ExactHint{first_then_rest(s, n), s}, "infeasible incumbent, its agents first"});
    }
    for (const auto& [h, what] : hints)
      expect_identical(solver.solve(c.g, h), plain,
                       c.family + " case " + std::to_string(i) + " hint '" + what + "': " + graph_to_json(c.g));
  }
  // The families above must really exercise both kinds of incumbent and the infeasible problems.
  EXPECT_GT(infeasible_incumbents, 100);
  EXPECT_GT(feasible_incumbents, 30);
  EXPECT_GT(infeasible_problems, 30);
}

TEST(ExactHint, HintedMatchesBruteForce) {
  for (std::uint64_t i = 0; i < 60; ++i) {
    const test::RandomCase c = test::random_case(5000 + i, 11);
    Rng rng(derive_seed(99, {i}));
    const PinningResult brute = brute_force_solve(c.g, c.params);
    const PinningResult r = ExactSolver(c.params).solve(c.g, ExactHint{shuffled(c.g.n_agents(), rng), {}});
    EXPECT_EQ(r.pinning, brute.pinning) << "case " << i;
    EXPECT_EQ(r.feasible, brute.feasible) << "case " << i;
    EXPECT_NEAR(r.lambda_min, brute.lambda_min, 1e-10) << "case " << i;
  }
}

TEST(ExactHint, BadIdsAreRefused) {
  const Graph g = test::cycle(6);
  const ExactSolver solver;
  EXPECT_THROW(solver.solve(g, ExactHint{{0, 6}, {}}), std::invalid_argument);
  EXPECT_THROW(solver.solve(g, ExactHint{{-1}, {}}), std::invalid_argument);
  EXPECT_THROW(solver.solve(g, ExactHint{{2, 3, 2}, {}}), std::invalid_argument);
  EXPECT_THROW(solver.solve(g, ExactHint{{}, {1, 1}}), std::invalid_argument);
  EXPECT_THROW(solver.solve(g, ExactHint{{}, {7}}), std::invalid_argument);
  try {
    solver.solve(g, ExactHint{{}, {0, 9}});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("incumbent"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("9"), std::string::npos) << e.what();
  }
}

TEST(ExactHint, FromScoresSortsByDecreasingScoreTiesByLowerId) {
  const ExactHint h = ExactHint::from_scores({0.1, 0.9, 0.5, 0.9, -2.0, 0.5});
  EXPECT_EQ(h.priority, (std::vector<int>{1, 3, 2, 5, 0, 4}));
  EXPECT_TRUE(h.incumbent.empty());
  EXPECT_TRUE(ExactHint::from_scores({}).priority.empty());
  EXPECT_THROW(ExactHint::from_scores({0.1, std::numeric_limits<double>::quiet_NaN()}), std::invalid_argument);
  // Infinite scores are orderable: accepted.
  EXPECT_EQ(ExactHint::from_scores({-INFINITY, INFINITY}).priority, (std::vector<int>{1, 0}));
}

// Above 16 agents (the collecting search) a hint leaves the bits unchanged as well.
TEST(ExactHint, HintsGiveTheUnhintedBitsAbove16Agents) {
  for (std::uint64_t t = 0; t < 24; ++t) {
    const int n = 17 + static_cast<int>(t % 6);
    Rng rng(derive_seed(6200, {t}));
    const Graph base = connected_watts_strogatz(n, 4, 0.2, rng);
    const auto seq = disruption_sequence(base, rng, true);
    const Graph& g = seq[rng.uniform_int(seq.size())];
    const ExactSolver solver;
    const PinningResult plain = solver.solve(g);
    const std::string what = "N=" + std::to_string(n) + ": " + graph_to_json(g);
    expect_identical(solver.solve(g, ExactHint{first_then_rest(plain.pinning, n), plain.pinning}), plain,
                     what + " (optimal hint)");
    expect_identical(solver.solve(g, ExactHint{shuffled(n, rng), {}}), plain, what + " (random priority)");
  }
}
