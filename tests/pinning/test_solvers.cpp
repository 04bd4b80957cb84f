// GA, greedy and degree solvers; the shared interface; evaluate_set.
#include <gtest/gtest.h>

#include "pdma/core/error.hpp"
#include "pdma/pinning/solver.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

TEST(Solvers, NamesRoundTrip) {
  for (SolverKind k : {SolverKind::exact, SolverKind::ga, SolverKind::greedy, SolverKind::degree}) {
    EXPECT_EQ(parse_solver_kind(to_string(k)), k);
    EXPECT_EQ(make_solver(k, {})->kind(), k);
  }
  EXPECT_THROW(parse_solver_kind("GA"), pdma::InputError);
  EXPECT_THROW(parse_solver_kind(""), pdma::InputError);
}

TEST(Solvers, BadSettingsThrowNamingTheField) {
  auto field_of = [](GaSettings s) {
    try {
      GaSolver({}, s);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  GaSettings s;
  EXPECT_EQ(field_of(s), "accepted");
  s = {}; s.population = 1;      EXPECT_NE(field_of(s).find("population"), std::string::npos);
  s = {}; s.generations = -1;    EXPECT_NE(field_of(s).find("generations"), std::string::npos);
  s = {}; s.tournament = 0;      EXPECT_NE(field_of(s).find("tournament"), std::string::npos);
  s = {}; s.tournament = 61;     EXPECT_NE(field_of(s).find("tournament"), std::string::npos);
  s = {}; s.crossover_rate = 1.5; EXPECT_NE(field_of(s).find("crossover_rate"), std::string::npos);
  s = {}; s.mutation_rate = 2;   EXPECT_NE(field_of(s).find("mutation_rate"), std::string::npos);
  s = {}; s.mutation_rate = std::nan(""); EXPECT_NE(field_of(s).find("mutation_rate"), std::string::npos);
  s = {}; s.elites = 60;         EXPECT_NE(field_of(s).find("elites"), std::string::npos);
  s = {}; s.stall_generations = -1; EXPECT_NE(field_of(s).find("stall_generations"), std::string::npos);
  RateParams bad;
  bad.pinning_gain = 0;
  EXPECT_THROW(GaSolver(bad, {}), std::invalid_argument);
  EXPECT_THROW(GreedySolver{bad}, std::invalid_argument);
  EXPECT_THROW(DegreeSolver{bad}, std::invalid_argument);
  EXPECT_THROW(ExactSolver{bad}, std::invalid_argument);
}

TEST(Solvers, GaSameSeedSameResultAndLog) {
  Rng rng(4);
  const Graph g = connected_watts_strogatz(30, 4, 0.3, rng);
  GaSettings s;
  s.seed = 99;
  s.generations = 30;
  const GaSolver ga({}, s);
  const PinningResult a = ga.solve(g, 5), b = ga.solve(g, 5);
  EXPECT_EQ(a.pinning, b.pinning);
  EXPECT_EQ(a.lambda_min, b.lambda_min);
  EXPECT_EQ(a.evaluations, b.evaluations);
  ASSERT_EQ(a.log.size(), b.log.size());
  for (std::size_t i = 0; i < a.log.size(); ++i) {
    EXPECT_EQ(a.log[i].generation, static_cast<int>(i));
    EXPECT_EQ(a.log[i].evaluations, b.log[i].evaluations);
    EXPECT_EQ(a.log[i].best_cardinality, b.log[i].best_cardinality);
    EXPECT_EQ(a.log[i].best_lambda_min, b.log[i].best_lambda_min);
    if (i > 0) {
      // Elitism: the best never gets worse.
      EXPECT_LE(a.log[i].best_cardinality, a.log[i - 1].best_cardinality);
      EXPECT_GE(a.log[i].evaluations, a.log[i - 1].evaluations);
    }
  }
  EXPECT_TRUE(a.feasible);
  EXPECT_FALSE(a.optimal);
  EXPECT_NEAR(a.lambda_min, lambda_min(g, a.pinning, 1.0), 1e-12);
  // Other streams and seeds are other runs (their logs differ in evaluations or results).
  s.seed = 100;
  const PinningResult c = GaSolver({}, s).solve(g, 5);
  const PinningResult d = ga.solve(g, 6);
  EXPECT_TRUE(c.evaluations != a.evaluations || c.pinning != a.pinning || c.log.size() != a.log.size());
  EXPECT_TRUE(d.evaluations != a.evaluations || d.pinning != a.pinning || d.log.size() != a.log.size());
}

TEST(Solvers, HeuristicsReturnFeasibleSetsNoSmallerThanExact) {
  for (std::uint64_t i = 0; i < 60; ++i) {
    const test::RandomCase c = test::random_case(5000 + i, 12);
    const PinningResult exact = ExactSolver(c.params).solve(c.g);
    for (SolverKind k : {SolverKind::ga, SolverKind::greedy, SolverKind::degree}) {
      const PinningResult r = make_solver(k, c.params)->solve(c.g);
      ASSERT_EQ(r.feasible, exact.feasible) << to_string(k);
      EXPECT_NEAR(r.lambda_min, lambda_min(c.g, r.pinning, c.params.pinning_gain), 1e-12);
      EXPECT_EQ(r.cardinality, static_cast<int>(r.pinning.size()));
      EXPECT_NEAR(r.rate, c.params.control_gain * r.lambda_min, 1e-9);
      if (exact.feasible) {
        EXPECT_GE(r.cardinality, exact.cardinality) << to_string(k);
        EXPECT_GE(r.lambda_min, c.params.mu_star() * (1 - 1e-12));
        if (r.cardinality == exact.cardinality) {
          EXPECT_LE(r.lambda_min, exact.lambda_min + 1e-12);
        }
      } else {
        EXPECT_EQ(r.cardinality, c.g.n_agents());
      }
      EXPECT_TRUE(std::is_sorted(r.pinning.begin(), r.pinning.end()));
    }
  }
}

TEST(Solvers, GreedyDropsUnneededPinsAndDegreePinsHubsFirst) {
  const Graph s = test::star(6);
  // Degree: the centre first, then leaves in id order.
  const PinningResult d = DegreeSolver().solve(s);
  ASSERT_TRUE(d.feasible);
  EXPECT_EQ(d.pinning.front(), 0);
  for (std::size_t i = 1; i < d.pinning.size(); ++i) EXPECT_EQ(d.pinning[i], static_cast<int>(i));
  // Greedy: no pin can be dropped.
  const PinningResult g = GreedySolver().solve(s);
  ASSERT_TRUE(g.feasible);
  for (std::size_t i = 0; i < g.pinning.size(); ++i) {
    PinSet fewer = g.pinning;
    fewer.erase(fewer.begin() + static_cast<long>(i));
    EXPECT_FALSE(evaluate_set(s, fewer, {}).feasible);
  }
}

TEST(Solvers, InfeasibleProblemsReportEveryAgentPinned) {
  const RateParams p(30.0, 0.25, 10.0);  // C < mu* = 1/3
  for (SolverKind k : {SolverKind::exact, SolverKind::ga, SolverKind::greedy, SolverKind::degree}) {
    const PinningResult r = make_solver(k, p)->solve(test::cycle(5));
    EXPECT_FALSE(r.feasible) << to_string(k);
    EXPECT_FALSE(r.optimal);
    EXPECT_EQ(r.cardinality, 5);
    EXPECT_NEAR(r.rate, 7.5, 1e-10);
  }
}

TEST(Solvers, GaHandlesLargeGraphs) {
  Rng rng(8);
  const Graph g = connected_watts_strogatz(100, 4, 0.3, rng);
  GaSettings s;
  s.population = 20;
  s.generations = 5;
  const PinningResult r = GaSolver({}, s).solve(g);
  EXPECT_TRUE(r.feasible);
  EXPECT_GE(evaluate_set(g, r.pinning, {}).rate, 10.0 * (1 - 1e-12));
  EXPECT_LE(r.cardinality, 100);
  // Fewer pins than pinning by degree alone (a weak but independent baseline).
  EXPECT_LE(r.cardinality, DegreeSolver().solve(g).cardinality);
}

TEST(EvaluateSet, RateFeasibilityAndRefusals) {
  const Graph g = test::path(3);
  const PinningResult r = evaluate_set(g, {2, 0}, {});
  EXPECT_EQ(r.pinning, (PinSet{0, 2}));
  EXPECT_EQ(r.cardinality, 2);
  EXPECT_NEAR(r.lambda_min, lambda_min(g, {0, 2}, 1.0), 1e-15);
  EXPECT_EQ(r.feasible, r.rate >= 10.0);
  EXPECT_EQ(r.evaluations, 1);
  EXPECT_FALSE(r.optimal);
  EXPECT_THROW(evaluate_set(g, {3}, {}), std::invalid_argument);
  EXPECT_THROW(evaluate_set(g, {1, 1}, {}), std::invalid_argument);
  EXPECT_FALSE(evaluate_set(g, {}, {}).feasible);
}
