// Certified decoding: every decision meets rho* (checked here by an independent symmetric eigen-solve), on more
// than 10,000 random graphs including disconnected ones; local minimality; raw decoding; errors; batches; threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cmath>
#include <span>
#include <thread>
#include <utility>
#include <vector>

#include "pdma/core/error.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_util.hpp"

using namespace pdma;
using namespace pdma::infer;

namespace {

/// Random graphs on n agents: Watts-Strogatz with random rewiring and their disruption paths (first disconnected
/// graph kept), Erdos-Renyi over a range of densities (many disconnected), and the empty graph.
std::vector<pinning::Graph> graph_zoo(int n, std::size_t count, std::uint64_t seed) {
  std::vector<pinning::Graph> out;
  pinning::Rng rng(seed);
  out.emplace_back(n);  // no links at all: every agent must be pinned
  while (out.size() < count) {
    if (rng.bernoulli(0.5)) {
      const auto base = pinning::watts_strogatz(n, 4, rng.uniform01() * 0.5, rng);
      for (auto& g : pinning::disruption_sequence(base, rng, true)) out.push_back(std::move(g));
    } else {
      out.push_back(pinning::erdos_renyi(n, 0.05 + 0.6 * rng.uniform01(), rng));
    }
  }
  out.resize(count);
  return out;
}

pinning::PinSet without(const pinning::PinSet& s, int drop) {
  pinning::PinSet r;
  for (int a : s)
    if (a != drop) r.push_back(a);
  return r;
}

/// The largest lambda_min over the exchange neighbourhood of s (every single drop and every "two pins out, one other
/// agent in"), each by an independent symmetric eigen-solve.
double best_exchange(const pinning::Graph& g, const pinning::PinSet& s, double pinning_gain) {
  std::vector<std::uint8_t> in(g.n_agents(), 0);
  for (int x : s) in[x] = 1;
  double best = -1.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const pinning::PinSet one = without(s, s[i]);
    best = std::max(best, pinning::lambda_min(g, one, pinning_gain));
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      const pinning::PinSet two = without(one, s[j]);
      for (int x = 0; x < g.n_agents(); ++x) {
        if (in[x]) continue;
        pinning::PinSet t = two;
        t.insert(std::upper_bound(t.begin(), t.end(), x), x);
        best = std::max(best, pinning::lambda_min(g, t, pinning_gain));
      }
    }
  }
  return best;
}

}  // namespace

TEST(CertifiedDecoding, MeetsRhoStarOnTenThousandRandomGraphsIncludingDisconnected) {
  const int n = 10;
  const Model model = test::random_model(n, {32, 32}, 21);
  const pinning::RateParams params = model.decision();
  const double mu = params.mu_star();
  // Three thresholds: scores of an untrained net thresholded low (too many pins) and high (too few).
  std::vector<Decider> deciders;
  for (float thr : {0.2f, 0.5f, 0.8f}) {
    DecideOptions o;
    o.threshold = thr;
    deciders.emplace_back(model, o);
  }
  const auto graphs = graph_zoo(n, 10500, 1234);
  std::size_t disconnected = 0, repaired = 0;
  for (std::size_t k = 0; k < graphs.size(); ++k) {
    const auto& g = graphs[k];
    disconnected += !g.is_connected();
    Decider& dec = deciders[k % deciders.size()];
    const Decision& d = dec.decide(g);
    ASSERT_TRUE(d.feasible && d.certified) << "graph " << k;
    repaired += d.repaired;
    const double lam = pinning::lambda_min(g, d.pinning, params.pinning_gain);
    ASSERT_GE(lam, mu * (1 - 1e-9)) << "graph " << k << ": " << pinning::graph_to_json(g);
    EXPECT_NEAR(d.rate, params.control_gain * lam, 1e-9 * params.control_gain);
    // At least one pin per connected component (a necessary condition of lambda_min > 0).
    std::vector<int> comp = g.component_labels();
    std::vector<int> pinned_in(g.n_components(), 0);
    for (int a : d.pinning) pinned_in[comp[a]]++;
    for (int c : pinned_in) ASSERT_GT(c, 0);
    // Locally minimal: no single pin can be dropped.
    if (k % 10 == 0 && d.pinning.size() > 1) {
      for (int a : d.pinning) {
        EXPECT_LT(pinning::lambda_min(g, without(d.pinning, a), params.pinning_gain), mu * (1 + 1e-9));
      }
    }
  }
  EXPECT_GT(disconnected, 1000u);
  EXPECT_GT(repaired, 1000u);
}

TEST(CertifiedDecoding, SearchNeverIncreasesTheCardinality) {
  const int n = 10;
  const Model model = test::random_model(n, {16}, 5);
  DecideOptions plain, search;
  plain.search_budget = 0;
  plain.rate_candidates = 0;
  search.search_budget = 64;
  search.rate_candidates = 0;
  Decider a(model, plain), b(model, search);
  for (const auto& g : graph_zoo(n, 1500, 77)) {
    const Decision& da = a.decide(g);
    const Decision& db = b.decide(g);
    ASSERT_TRUE(db.feasible);
    EXPECT_LE(db.pinning.size(), da.pinning.size());
    EXPECT_GE(pinning::lambda_min(g, db.pinning, 1.0), model.decision().mu_star() * (1 - 1e-9));
  }
}

TEST(CertifiedDecoding, RateSearchKeepsTheCardinalityAndNeverLowersTheRate) {
  const int n = 10;
  const Model model = test::random_model(n, {16}, 6);
  DecideOptions plain, rated;
  plain.search_budget = 0;
  plain.rate_candidates = 0;
  rated.search_budget = 0;
  rated.rate_candidates = 8;
  Decider a(model, plain), b(model, rated);
  for (const auto& g : graph_zoo(n, 1500, 78)) {
    const Decision& da = a.decide(g);
    const Decision& db = b.decide(g);
    ASSERT_TRUE(db.feasible && db.certified);
    // The rate search keeps the cardinality, except that a winning set may lose a pin in the final drop pass.
    EXPECT_LE(db.pinning.size(), da.pinning.size());
    if (db.pinning.size() == da.pinning.size()) {
      EXPECT_GE(db.rate, da.rate * (1 - 1e-9));
    }
    const double lam = pinning::lambda_min(g, db.pinning, 1.0);
    EXPECT_GE(lam, model.decision().mu_star() * (1 - 1e-9));
    EXPECT_NEAR(db.rate, model.decision().control_gain * lam, 1e-9 * model.decision().control_gain);
  }
}

TEST(CertifiedDecoding, SchurTestsGiveTheDecisionsOfTheNByNTests) {
  // decode_fast (Schur complements on the unpinned agents) against the reference path (an N x N LDL^T per test):
  // the same sets, verdicts and rates, at N = 10, 30 (fixed-size kernels) and N = 7, 13, 20 (run-time size; past 16
  // agents the add and drop passes are Schur complements too), with the thresholds too low and too high, the
  // default budgets, exhaustive budgets and the searches off.
  for (const int n : {10, 7, 13, 20, 30}) {
    const Model model = test::random_model(n, {24}, 40 + n);
    std::size_t compared = 0, searched = 0;
    for (const float thr : {0.2f, 0.5f, 0.8f})
      for (const auto& [budget, rates] : {std::pair{128, 12}, std::pair{4096, 4096}, std::pair{0, 0}}) {
        DecideOptions fast, ref;
        fast.threshold = ref.threshold = thr;
        fast.search_budget = ref.search_budget = budget;
        fast.rate_candidates = ref.rate_candidates = rates;
        fast.exchange_pairs = 0;  // past 16 agents: searches the reference path does not have (tested below)
        fast.rate_swaps = 0;
        ref.schur_tests = false;
        Decider a(model, fast), b(model, ref);
        for (const auto& g : graph_zoo(n, n == 10 ? 1500 : n > 16 ? 120 : 300, 900 + n)) {
          const Decision& da = a.decide(g);
          const Decision& db = b.decide(g);
          ASSERT_EQ(da.pinning, db.pinning) << "n " << n << " threshold " << thr << " budget " << budget;
          EXPECT_EQ(da.feasible, db.feasible);
          EXPECT_EQ(da.certified, db.certified);
          EXPECT_EQ(da.repaired, db.repaired);
          EXPECT_NEAR(da.rate, db.rate, 1e-9 * std::max(1.0, std::abs(db.rate)));
          ++compared;
          searched += budget > 0 && da.repaired;
        }
      }
    EXPECT_GT(searched, compared / 10) << "n " << n;
  }
}

TEST(CertifiedDecoding, ExchangeSearchAgreesWithABruteForceNeighbourhood) {
  // Past 16 agents. From the add/drop set S (exchange off), every single drop and every move "two pins out, one
  // other agent in" is checked by an independent symmetric eigen-solve: when one meets rho* clearly, the exchange
  // decision has fewer pins than S; when none comes near, it keeps S's cardinality. Each decision meets rho*.
  std::size_t improved = 0, kept = 0;
  for (const int n : {20, 24}) {
    const Model model = test::random_model(n, {24}, 60 + n);
    const pinning::RateParams params = model.decision();
    const double mu = params.mu_star();
    DecideOptions plain, exchange;
    plain.search_budget = exchange.search_budget = 0;
    plain.rate_candidates = exchange.rate_candidates = 0;
    plain.exchange_pairs = 0;
    exchange.exchange_pairs = 1 << 20;
    plain.rate_swaps = exchange.rate_swaps = 0;
    Decider a(model, plain), b(model, exchange);
    for (const auto& g : graph_zoo(n, 120, 500 + n)) {
      const Decision& da = a.decide(g);
      const Decision& db = b.decide(g);
      ASSERT_TRUE(da.certified && db.certified);
      ASSERT_GE(pinning::lambda_min(g, db.pinning, params.pinning_gain), mu * (1 - 1e-9)) << pinning::graph_to_json(g);
      const pinning::PinSet& s = da.pinning;
      const double best = best_exchange(g, s, params.pinning_gain);
      if (best > mu * (1 + 1e-7)) {
        EXPECT_LT(db.pinning.size(), s.size()) << "n " << n << ": " << pinning::graph_to_json(g);
        ++improved;
      } else if (best < mu * (1 - 1e-7)) {
        EXPECT_EQ(db.pinning.size(), s.size()) << "n " << n << ": " << pinning::graph_to_json(g);
        ++kept;
      }
    }
  }
  EXPECT_GT(improved, 20u);
  EXPECT_GT(kept, 20u);
}

TEST(CertifiedDecoding, SwapSearchEndsAtALocalMaximumOfTheRate) {
  // Past 16 agents, swaps until none raises lambda_min: against the same decoder without swaps, the cardinality never
  // grows and at equal cardinality the rate never falls; when the swaps ran to their end at that cardinality, no
  // swap of one pin for another agent (all checked by an independent eigen-solve) beats the decided set by more than
  // 1e-6 relative (the margin the swaps are tested at). Every decision meets rho*.
  std::size_t raised = 0, checked = 0;
  for (const int n : {20, 30}) {
    const Model model = test::random_model(n, {24}, 80 + n);
    const pinning::RateParams params = model.decision();
    DecideOptions plain, swaps;
    plain.search_budget = swaps.search_budget = 0;
    plain.rate_candidates = swaps.rate_candidates = 0;
    plain.exchange_pairs = swaps.exchange_pairs = 0;
    plain.rate_swaps = 0;
    swaps.rate_swaps = 1 << 20;
    swaps.swap_min_gain = 0.0;
    Decider a(model, plain), b(model, swaps);
    for (const auto& g : graph_zoo(n, 80, 700 + n)) {
      const Decision& da = a.decide(g);
      const Decision& db = b.decide(g);
      ASSERT_TRUE(da.certified && db.certified);
      const double lam = pinning::lambda_min(g, db.pinning, params.pinning_gain);
      ASSERT_GE(lam, params.mu_star() * (1 - 1e-9)) << pinning::graph_to_json(g);
      EXPECT_NEAR(db.rate, params.control_gain * lam, 1e-9 * params.control_gain);
      ASSERT_LE(db.pinning.size(), da.pinning.size());
      if (db.pinning.size() != da.pinning.size()) continue;  // a drop after the swaps
      EXPECT_GE(db.rate, da.rate * (1 - 1e-9));
      raised += db.rate > da.rate * (1 + 1e-9);
      std::vector<std::uint8_t> in(n, 0);
      for (int x : db.pinning) in[x] = 1;
      for (int p : db.pinning)
        for (int x = 0; x < n; ++x) {
          if (in[x]) continue;
          pinning::PinSet t = without(db.pinning, p);
          t.insert(std::upper_bound(t.begin(), t.end(), x), x);
          EXPECT_LE(pinning::lambda_min(g, t, params.pinning_gain), lam * (1 + 1e-6)) << pinning::graph_to_json(g);
        }
      ++checked;
    }
  }
  EXPECT_GT(raised, 20u);
  EXPECT_GT(checked, 40u);
}

TEST(CertifiedDecoding, ExchangeSearchAfterTheSwapsLeavesNoClearMove) {
  // Past 16 agents with both searches on (the exchange search runs again after the swaps, from the inverse it kept
  // through them): no single drop and no "two pins out, one other agent in" of the decided set (all checked by an
  // independent eigen-solve) meets rho* by more than 1e-7 relative. Every decision meets rho*; on enough graphs the
  // swaps changed the set (the decision differs from the one without swaps).
  std::size_t checked = 0, swapped = 0;
  for (const int n : {20, 30}) {
    const Model model = test::random_model(n, {24}, 90 + n);
    const pinning::RateParams params = model.decision();
    const double mu = params.mu_star();
    DecideOptions both, no_swaps;
    both.search_budget = no_swaps.search_budget = 0;
    both.rate_candidates = no_swaps.rate_candidates = 0;
    both.exchange_pairs = no_swaps.exchange_pairs = 1 << 20;
    no_swaps.rate_swaps = 0;
    Decider a(model, both), b(model, no_swaps);
    for (const auto& g : graph_zoo(n, 60, 800 + n)) {
      const Decision& da = a.decide(g);
      ASSERT_TRUE(da.certified);
      ASSERT_GE(pinning::lambda_min(g, da.pinning, params.pinning_gain), mu * (1 - 1e-9)) << pinning::graph_to_json(g);
      swapped += b.decide(g).pinning != da.pinning;
      EXPECT_LT(best_exchange(g, da.pinning, params.pinning_gain), mu * (1 + 1e-7))
          << "n " << n << ": " << pinning::graph_to_json(g);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 120u);
  EXPECT_GT(swapped, 20u);
}

TEST(CertifiedDecoding, DecisionsAreTheSameBitsOnEveryInstructionSet) {
  // The decoder's inverses run on the model's instruction set (generic, AVX2, AVX-512 where this CPU has them): past
  // 16 agents, with the N = 30 fixed-size kernels and the run-time-size ones (N = 20, 41), the same sets and
  // bit-identical rates as the generic copy, with the searches on and off.
  std::size_t compared = 0;
  for (const int n : {30, 20, 41}) {
    const Model model = test::random_model(n, {24}, 110 + n);
    const Model generic = model.with_forward_kernel(ForwardKernel::generic);
    for (const ForwardKernel k : {ForwardKernel::avx2, ForwardKernel::avx512}) {
      if (!forward_kernel_supported(k)) continue;
      const Model wide = model.with_forward_kernel(k);
      for (const int swaps : {0, 4}) {
        DecideOptions o;
        o.rate_swaps = swaps;
        Decider a(generic, o), b(wide, o);
        for (const auto& g : graph_zoo(n, 60, 1000 + n)) {
          const Decision& da = a.decide(g);
          const Decision& db = b.decide(g);
          ASSERT_EQ(da.pinning, db.pinning) << "n " << n << " " << to_string(k);
          EXPECT_EQ(std::bit_cast<std::uint64_t>(da.rate), std::bit_cast<std::uint64_t>(db.rate)) << "n " << n;
          EXPECT_EQ(da.feasible, db.feasible);
          ++compared;
        }
      }
    }
  }
  if (compared == 0) GTEST_SKIP() << "this CPU has neither AVX2 nor AVX-512";
}

TEST(CertifiedDecoding, SwapSearchStopsAfterASwapBelowTheMinimumGain) {
  // A swap keeps the cardinality k, and every k-set has lambda_min <= C k / N (the all-ones Rayleigh quotient), while
  // the swaps start from a feasible set (lambda_min >= mu*): where C k / N < (1 + g) mu*, every swap gains less than
  // g, so with swap_min_gain = g the search stops after its first swap, and decides as rate_swaps = 1 does. (The
  // set before the swaps is the one the decoder without swaps returns.)
  std::size_t checked = 0, swapped = 0;
  for (const int n : {20, 30}) {
    const Model model = test::random_model(n, {24}, 90 + n);
    const pinning::RateParams params = model.decision();
    DecideOptions one, stop, none;
    for (DecideOptions* o : {&one, &stop, &none}) {
      o->search_budget = o->rate_candidates = 0;
      o->swap_min_gain = 0.0;
    }
    one.rate_swaps = 1;
    none.rate_swaps = 0;
    stop.rate_swaps = 1 << 20;
    stop.swap_min_gain = 0.999999;
    Decider a(model, one), b(model, stop), c(model, none);
    for (const auto& g : graph_zoo(n, 80, 900 + n)) {
      const Decision& dc = c.decide(g);
      const double bound = params.pinning_gain * static_cast<double>(dc.pinning.size()) / n;
      if (!(bound < (1.0 + stop.swap_min_gain) * params.mu_star())) continue;
      const Decision& da = a.decide(g);
      const Decision& db = b.decide(g);
      EXPECT_EQ(da.pinning, db.pinning) << pinning::graph_to_json(g);
      EXPECT_EQ(da.rate, db.rate);
      swapped += da.pinning != dc.pinning;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100u);
  EXPECT_GT(swapped, 20u);
}

TEST(CertifiedDecoding, ExhaustiveBudgetsReachTheExactOptimum) {
  // With budgets covering every subset (N = 10: all ranks are searched), the cardinality search (stopped early at
  // the component lower bound) and the rate search must reproduce the exact solver's optimum of (34): the same
  // cardinality and the same rate, whatever the (untrained) network's scores.
  const int n = 10;
  const Model model = test::random_model(n, {16}, 9);
  DecideOptions o;
  o.search_budget = 1 << 12;
  o.rate_candidates = 1 << 12;
  Decider dec(model, o);
  const pinning::ExactSolver exact(model.decision());
  for (const auto& g : graph_zoo(n, 400, 79)) {
    const Decision& d = dec.decide(g);
    const auto r = exact.solve(g);
    ASSERT_TRUE(d.certified);
    EXPECT_EQ(static_cast<int>(d.pinning.size()), r.cardinality) << pinning::graph_to_json(g);
    EXPECT_NEAR(d.rate, r.rate, 1e-9 * r.rate) << pinning::graph_to_json(g);
  }
}

TEST(GuidedExactDecoding, EqualsTheExactSolverOnRandomGraphsIncludingDisconnected) {
  // Decoding::guided_exact hands the scores (priority) and the add/drop set (incumbent) to pinning::ExactSolver;
  // the result must be the unhinted solver's optimum (same set, same rate), certified by the decoder's own test.
  const int n = 10;
  for (const std::uint64_t seed : {21u, 22u}) {
    const Model model = test::random_model(n, {32, 16}, seed);
    DecideOptions o;
    o.decoding = Decoding::guided_exact;
    Decider dec(model, o);
    const pinning::ExactSolver exact(model.decision());
    int infeasible = 0;
    for (const auto& g : graph_zoo(n, 1500, 90 + seed)) {
      const Decision& d = dec.decide(g);
      const auto r = exact.solve(g);
      ASSERT_EQ(d.pinning, r.pinning) << pinning::graph_to_json(g);
      EXPECT_NEAR(d.rate, r.rate, 1e-12 * std::max(1.0, r.rate));
      EXPECT_EQ(d.feasible, r.feasible);
      EXPECT_EQ(d.certified, r.feasible);
      infeasible += !r.feasible;
      if (d.feasible) {
        const double lam = pinning::lambda_min(g, d.pinning, model.decision().pinning_gain);
        EXPECT_GE(lam, model.decision().mu_star() * (1 - 1e-9));
      }
    }
    EXPECT_LT(infeasible, 1500);
  }
}

TEST(GuidedExactDecoding, BeyondTwentyFourAgents) {
  // N = 30 (degraded WS paths, the scale dataset's distribution): the guided search reaches the solver's optimum.
  const int n = 30;
  const Model model = test::random_model(n, {16}, 31);
  DecideOptions o;
  o.decoding = Decoding::guided_exact;
  Decider dec(model, o);
  const pinning::ExactSolver exact(model.decision());
  pinning::Rng rng(3030);
  for (int t = 0; t < 3; ++t) {
    const auto base = pinning::connected_watts_strogatz(n, 4, 0.2, rng);
    const auto path = pinning::disruption_sequence(base, rng, false);
    for (std::size_t k = 0; k < path.size(); k += 4) {
      const Decision& d = dec.decide(path[k]);
      const auto r = exact.solve(path[k]);
      ASSERT_EQ(d.pinning, r.pinning) << pinning::graph_to_json(path[k]);
      EXPECT_TRUE(d.certified);
      EXPECT_NEAR(d.rate, r.rate, 1e-12 * std::max(1.0, r.rate));
    }
  }
}

TEST(GuidedExactDecoding, VectorAndBatchPathsAgreeWithTheGraphPath) {
  const int n = 10;
  const Model model = test::random_model(n, {24}, 31);
  DecideOptions o;
  o.decoding = Decoding::guided_exact;
  Decider one(model, o), batch(model, o, 7);
  const auto graphs = graph_zoo(n, 60, 32);
  std::vector<Decision> out(graphs.size());
  batch.decide_batch(std::span<const pinning::Graph>(graphs), out);
  for (std::size_t k = 0; k < graphs.size(); ++k) {
    std::vector<float> v(model.input_size());
    pinning::vectorize_laplacian(graphs[k], v.data());
    const Decision& a = one.decide(std::span<const float>(v));
    EXPECT_EQ(a.pinning, out[k].pinning);
    EXPECT_EQ(a.rate, out[k].rate);
  }
}

TEST(RawDecoding, IsTheThresholdedSet) {
  const Model model = test::random_model(10, {16}, 8);
  DecideOptions o;
  o.decoding = Decoding::raw;
  Decider dec(model, o);
  for (const auto& g : graph_zoo(10, 300, 4)) {
    const Decision& d = dec.decide(g);
    pinning::PinSet expect;
    for (int i = 0; i < 10; ++i)
      if (d.scores[i] >= 0.5f) expect.push_back(i);
    EXPECT_EQ(d.pinning, expect);
    EXPECT_FALSE(d.certified);
    EXPECT_FALSE(d.repaired);
    const double lam = pinning::lambda_min(g, d.pinning, 1.0);
    if (std::abs(lam - model.decision().mu_star()) > 1e-9) {
      EXPECT_EQ(d.feasible, lam >= model.decision().mu_star());
    }
  }
}

TEST(RawDecoding, RateIsTheEigenSolversOnFeasibleAndInfeasibleSets) {
  // The rate of a thresholded set, feasible or not (lambda_min = 0 when a component has no pin), against the
  // symmetric eigen-solver of the pinning library; N = 30 takes the size-specialised kernels.
  for (const int n : {10, 30}) {
    const Model model = test::random_model(n, {16}, 8 + n);
    DecideOptions o;
    o.decoding = Decoding::raw;
    Decider dec(model, o);
    int infeasible = 0;
    for (const auto& g : graph_zoo(n, 200, 5)) {
      const Decision& d = dec.decide(g);
      const double lam = pinning::lambda_min(g, d.pinning, model.decision().pinning_gain);
      EXPECT_NEAR(d.rate, model.decision().control_gain * lam, 1e-9 * model.decision().control_gain) << "N = " << n;
      infeasible += !d.feasible;
    }
    EXPECT_GT(infeasible, 10) << "N = " << n;
  }
}

TEST(Decider, ScoresAreTheForwardPassOfTheVectorisedLaplacian) {
  const Model model = test::random_model(10, {16}, 8);
  Decider dec(model);
  for (const auto& g : graph_zoo(10, 50, 6)) {
    const Decision& d = dec.decide(g);
    std::vector<float> v(model.input_size());
    pinning::vectorize_laplacian(g, v.data());
    const auto ref = test::reference_forward(model, v);
    for (int i = 0; i < 10; ++i) EXPECT_NEAR(d.scores[i], ref[i], 2e-6);
  }
}

TEST(Decider, RefusesAGraphOfAnotherN) {
  const Model model = test::random_model(10, {8}, 1);
  Decider dec(model);
  try {
    dec.decide(pinning::Graph(12));
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("N = 12"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("N = 10"), std::string::npos) << e.what();
  }
  std::vector<double> v(54, 0.0);
  EXPECT_THROW(dec.decide(std::span<const double>(v)), InputError);
}

TEST(Decider, RefusesAVectorThatIsNotALaplacian) {
  const Model model = test::random_model(4, {8}, 1);
  Decider dec(model);
  // N = 4: (1,1) (1,2) (1,3) (1,4) (2,2) (2,3) (2,4) (3,3) (3,4) (4,4)
  std::vector<double> ok{1, -1, 0, 0, 2, -1, 0, 2, -1, 1};
  EXPECT_NO_THROW(dec.decide(std::span<const double>(ok)));
  auto bad = ok;
  bad[2] = 0.5;
  try {
    dec.decide(std::span<const double>(bad));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(1, 3)"), std::string::npos) << e.what();
  }
  bad = ok;
  bad[4] = 3;
  try {
    dec.decide(std::span<const double>(bad));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(2, 2)"), std::string::npos) << e.what();
  }
}

TEST(Decider, VectorGraphAndBatchPathsAgree) {
  const Model model = test::random_model(10, {24}, 3);
  const auto graphs = graph_zoo(10, 700, 19);
  Decider single(model), batch(model, {}, 64);
  std::vector<Decision> out(graphs.size());
  batch.decide_batch(std::span<const pinning::Graph>(graphs), out);
  std::vector<float> v(model.input_size());
  for (std::size_t k = 0; k < graphs.size(); ++k) {
    const Decision& a = single.decide(graphs[k]);
    EXPECT_EQ(a.pinning, out[k].pinning) << k;
    pinning::vectorize_laplacian(graphs[k], v.data());
    const Decision& b = single.decide(std::span<const float>(v));
    EXPECT_EQ(b.pinning, out[k].pinning) << k;
    EXPECT_EQ(b.feasible, out[k].feasible);
  }
}

TEST(Decider, OneDeciderPerThreadOnASharedConstModel) {
  const Model model = test::random_model(10, {24}, 3);
  const auto graphs = graph_zoo(10, 2000, 23);
  std::vector<pinning::PinSet> expect;
  {
    Decider d(model);
    for (const auto& g : graphs) expect.push_back(d.decide(g).pinning);
  }
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> pool;
  for (int t = 0; t < 4; ++t)
    pool.emplace_back([&, t] {
      Decider d(model);
      for (std::size_t k = t; k < graphs.size(); k += 2)
        if (d.decide(graphs[k]).pinning != expect[k]) ++mismatches[t];
    });
  for (auto& th : pool) th.join();
  for (int m : mismatches) EXPECT_EQ(m, 0);
}

TEST(Decider, CopiesOwnTheirWorkspaceAndDecideOnThreadsOfTheirOwn) {
  const Model model = test::random_model(10, {24}, 5);
  const auto graphs = graph_zoo(10, 1500, 29);
  std::vector<Decision> expect;
  {
    Decider d(model);
    for (const auto& g : graphs) expect.push_back(d.decide(g));
  }
  const Decider original(model);
  std::vector<Decider> copies(4, original);  // copy construction
  const Model other_model = test::random_model(10, {8}, 6);
  Decider assigned(other_model);
  assigned = original;  // copy assignment replaces the model too
  copies.push_back(std::move(assigned));
  std::vector<int> mismatches(copies.size(), 0);
  std::vector<std::thread> pool;
  for (std::size_t t = 0; t < copies.size(); ++t)
    pool.emplace_back([&, t] {
      for (std::size_t k = t; k < graphs.size(); k += 2) {
        const Decision& d = copies[t].decide(graphs[k]);
        if (d.pinning != expect[k].pinning || !(d.rate == expect[k].rate) || d.certified != expect[k].certified)
          ++mismatches[t];
      }
    });
  for (auto& th : pool) th.join();
  for (int m : mismatches) EXPECT_EQ(m, 0);
  EXPECT_EQ(&copies.back().model(), &model);
}

TEST(Decider, RankWindowSearchesDefaultToOnUpToSixteenAgentsAndOffBeyond) {
  // Unset: 128 / 12 up to 16 agents, 0 / 0 past them; a value given is kept at any N. Past 16 agents the unset
  // decoder decides exactly as one given 0 / 0 (and, on some graph, unlike one given 128 / 12).
  for (const int n : {10, 16}) {
    const Decider d(test::random_model(n, {8}, 3));
    EXPECT_EQ(d.options().search_budget, 128) << n;
    EXPECT_EQ(d.options().rate_candidates, 12) << n;
  }
  const Model model = test::random_model(20, {24}, 80);
  DecideOptions off, on, given;
  off.search_budget = off.rate_candidates = 0;
  on.search_budget = 128;
  on.rate_candidates = 12;
  given.search_budget = 5;
  Decider unset(model), zero(model, off), windows(model, on), five(model, given);
  EXPECT_EQ(unset.options().search_budget, 0);
  EXPECT_EQ(unset.options().rate_candidates, 0);
  EXPECT_EQ(five.options().search_budget, 5);
  EXPECT_EQ(five.options().rate_candidates, 0);
  EXPECT_EQ(infer::resolved({}, 17).search_budget, 0);
  EXPECT_EQ(infer::resolved({}, 16).search_budget, 128);
  std::size_t differs = 0;
  for (const auto& g : graph_zoo(20, 60, 77)) {
    const Decision& du = unset.decide(g);
    const Decision& dz = zero.decide(g);
    ASSERT_EQ(du.pinning, dz.pinning) << pinning::graph_to_json(g);
    ASSERT_EQ(du.rate, dz.rate);
    differs += windows.decide(g).pinning != du.pinning;
  }
  EXPECT_GT(differs, 0u);
}

TEST(Decider, BadOptionsThrow) {
  const Model model = test::random_model(10, {8}, 1);
  DecideOptions o;
  o.threshold = 1.5f;
  EXPECT_THROW(Decider(model, o), std::invalid_argument);
  o = {};
  o.search_budget = -1;
  EXPECT_THROW(Decider(model, o), std::invalid_argument);
  o = {};
  o.rate_candidates = -2;
  EXPECT_THROW(Decider(model, o), std::invalid_argument);
  for (const double gain : {-0.1, 1.0, std::nan("")}) {
    o = {};
    o.swap_min_gain = gain;
    EXPECT_THROW(Decider(model, o), std::invalid_argument) << gain;
  }
}
