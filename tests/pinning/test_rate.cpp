// lambda_min(L + C Psi) (eq. 30) against closed forms, RateEvaluator against the eigen-solver, RateParams.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

TEST(Rate, CompleteGraph) {
  // K_N with s pins: eigenvector constant on pinned / unpinned agents (Perron-Frobenius + symmetry), 2x2 block
  // [[N - s + C, -(N - s)], [-s, s]]: lambda = ((N + C) - sqrt((N + C)^2 - 4 C s)) / 2 for s < N (the other
  // eigenvalues are N and N + C, never smaller).
  for (int n : {2, 4, 7, 12})
    for (int s = 1; s <= n; ++s)
      for (double c : {0.3, 1.0, 5.0}) {
        PinSet pins;
        for (int i = 0; i < s; ++i) pins.push_back(i);
        const double t = n + c;
        // s = N: L + C I, lambda = C (the 2x2 block degenerates).
        const double expect = s == n ? c : (t - std::sqrt(t * t - 4 * c * s)) / 2;
        EXPECT_NEAR(lambda_min(test::complete(n), pins, c), expect, 1e-12);
      }
}

TEST(Rate, StarWithCentrePinned) {
  // Block [[N - 1 + C, -(N - 1)], [-1, 1]] on (centre, leaves): lambda = ((N + C) - sqrt((N + C)^2 - 4C)) / 2;
  // the other eigenvalues are 1 (leaf differences).
  for (int n : {2, 3, 6, 20})
    for (double c : {0.5, 1.0, 4.0}) {
      const double t = n + c;
      EXPECT_NEAR(lambda_min(test::star(n), {0}, c), (t - std::sqrt(t * t - 4 * c)) / 2, 1e-12);
    }
}

TEST(Rate, PathWithOneEndPinned) {
  // C = 1: L + e1 e1^T is tridiag(-1, 2, -1) with last diagonal 1, eigenvalues 2 - 2 cos((2j - 1) pi / (2N + 1)).
  for (int n : {2, 3, 5, 10, 30})
    EXPECT_NEAR(lambda_min(test::path(n), {0}, 1.0), 2 - 2 * std::cos(std::numbers::pi / (2 * n + 1)), 1e-12);
}

TEST(Rate, CycleAlternatePinsAndUnpinnedSpectrum) {
  // Even cycle, every other agent pinned: class-constant eigenvector, block [[2 + C, -2], [-2, 2]].
  for (int n : {4, 6, 10, 16})
    for (double c : {0.5, 1.0, 3.0}) {
      PinSet pins;
      for (int i = 0; i < n; i += 2) pins.push_back(i);
      EXPECT_NEAR(lambda_min(test::cycle(n), pins, c), (4 + c - std::sqrt(16 + c * c)) / 2, 1e-12);
    }
  // No pins: lambda_min(L) = 0; all pinned: lambda_min = C (L is singular, PSD).
  EXPECT_NEAR(lambda_min(test::cycle(7), {}, 1.0), 0.0, 1e-12);
  EXPECT_NEAR(lambda_min(test::cycle(7), {0, 1, 2, 3, 4, 5, 6}, 0.7), 0.7, 1e-12);
}

TEST(Rate, ConvergenceRateIsGcTimesLambda) {
  const RateParams p(30.0, 1.0, 10.0);
  EXPECT_DOUBLE_EQ(p.mu_star(), 10.0 / 30.0);
  const Graph g = test::path(4);
  EXPECT_DOUBLE_EQ(convergence_rate(g, {0}, p), 30.0 * lambda_min(g, {0}, 1.0));
  EXPECT_THROW(lambda_min(g, {4}, 1.0), std::invalid_argument);
  EXPECT_THROW(lambda_min(g, {-1}, 1.0), std::invalid_argument);
}

TEST(Rate, ParamsValidated) {
  EXPECT_NO_THROW(RateParams(30, 1, 10));
  EXPECT_THROW(RateParams(0, 1, 10), std::invalid_argument);
  EXPECT_THROW(RateParams(30, -1, 10), std::invalid_argument);
  EXPECT_THROW(RateParams(30, 1, std::nan("")), std::invalid_argument);
  EXPECT_THROW(RateParams(30, 1, INFINITY), std::invalid_argument);
  try {
    RateParams(30, 1, -2);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rho_star"), std::string::npos);
  }
}

TEST(Rate, EvaluatorAgreesWithEigenSolver) {
  for (std::uint64_t s = 0; s < 200; ++s) {
    Rng rng(s);
    const int n = 1 + static_cast<int>(rng.uniform_int(20));
    const Graph g = erdos_renyi(n, rng.uniform01(), rng);
    const RateParams p(30.0, 0.2 + 2 * rng.uniform01(), 1.0 + 20 * rng.uniform01());
    RateEvaluator ev(n, p);
    ev.set_graph(g);
    std::vector<std::uint8_t> pinned(n);
    PinSet pins;
    for (int i = 0; i < n; ++i) {
      pinned[i] = rng.bernoulli(0.4);
      if (pinned[i]) pins.push_back(i);
    }
    const double lam = lambda_min(g, pins, p.pinning_gain);
    EXPECT_NEAR(ev.lambda_min(pinned.data()), lam, 1e-12);
    EXPECT_NEAR(ev.rate(pinned.data()), 30.0 * lam, 1e-10);
    if (std::abs(lam - p.mu_star()) > 1e-9) {
      EXPECT_EQ(ev.feasible(pinned.data()), lam > p.mu_star());
    }
  }
  RateEvaluator ev(3, {});
  EXPECT_THROW(ev.set_graph(Graph(4)), std::invalid_argument);
  EXPECT_THROW(ev.set_laplacian(Eigen::MatrixXd::Zero(2, 2)), std::invalid_argument);
  EXPECT_THROW(RateEvaluator(0, {}), std::invalid_argument);
}

TEST(Rate, EvaluatorCopiesAreIndependent) {
  Rng rng(77);
  const Graph g = erdos_renyi(12, 0.4, rng), h = erdos_renyi(12, 0.2, rng);
  RateEvaluator a(12, {});
  a.set_graph(g);
  RateEvaluator b = a;  // same Laplacian, workspaces of its own
  b.set_graph(h);       // does not touch a's Laplacian
  std::vector<std::uint8_t> pinned(12, 0);
  for (int i = 0; i < 12; i += 3) pinned[i] = 1;
  PinSet pins{0, 3, 6, 9};
  EXPECT_NEAR(a.lambda_min(pinned.data()), lambda_min(g, pins, 1.0), 1e-12);
  EXPECT_NEAR(b.lambda_min(pinned.data()), lambda_min(h, pins, 1.0), 1e-12);
  RateEvaluator c(3, {});
  c = a;
  EXPECT_EQ(c.n_agents(), 12);
  EXPECT_EQ(c.lambda_min(pinned.data()), a.lambda_min(pinned.data()));
}

TEST(Rate, MonotoneInThePinningSet) {
  // Adding a pin adds the PSD term C e_i e_i^T: lambda_min never falls (Weyl).
  for (std::uint64_t s = 0; s < 100; ++s) {
    Rng rng(1000 + s);
    const Graph g = watts_strogatz(12, 4, rng.uniform01(), rng);
    PinSet pins;
    double prev = lambda_min(g, pins, 1.0);
    for (int i = 0; i < 12; ++i) {
      if (!rng.bernoulli(0.5)) continue;
      pins.push_back(i);
      const double lam = lambda_min(g, pins, 1.0);
      EXPECT_GE(lam, prev - 1e-12);
      prev = lam;
    }
  }
}

TEST(CardinalityLowerBound, NeverExceedsTheOptimumAndIsTightOnEasyCases) {
  // Independent reference: the exact solver's k* (brute force agrees with it to N = 16, test_exact.cpp).
  const RateParams params;
  const ExactSolver exact(params);
  Rng rng(21);
  int tight = 0, graphs = 0;
  for (int n : {6, 10, 14}) {
    for (int t = 0; t < 60; ++t, ++graphs) {
      const Graph g = t % 2 ? erdos_renyi(n, 0.1 + 0.4 * rng.uniform01(), rng) : watts_strogatz(n, 4, 0.3, rng);
      const int lb = cardinality_lower_bound(g, params);
      const int k = exact.solve(g).cardinality;
      ASSERT_LE(lb, k) << "n " << n << " graph " << t;
      ASSERT_GE(lb, g.n_components());
      tight += lb == k;
    }
  }
  EXPECT_GT(tight, 0);
  // Analytic cases: N isolated agents need N pins; the complete graph K_n has eigenvalues 0, n, ..., n, so with
  // mu* <= n one pin per ceil(mu* n / C) is the bound.
  EXPECT_EQ(cardinality_lower_bound(Graph(7), params), 7);
  Graph k8(8);
  for (int i = 0; i < 8; ++i)
    for (int j = i + 1; j < 8; ++j) k8.add_edge(i, j);
  EXPECT_EQ(cardinality_lower_bound(k8, params), 3);  // ceil(8 / 3)
  EXPECT_EQ(cardinality_lower_bound(k8, RateParams(30, 1, 30 * 0.5)), 4);  // mu* = 1/2: ceil(8 / 2)
}
