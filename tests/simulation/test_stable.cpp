// Stability-constrained pinning on mg38 (Pogaku inverters, secondary control): the candidate order is the exact
// solver's, the shared linearisation gives the same slowest mode as a fresh operating point and modal analysis of
// each set, and the decision returns the first set in that order meeting rho* and the damping margin.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/core/error.hpp"
#include "pdma/simulation/policy.hpp"
#include "pdma/simulation/stable_pinning.hpp"

namespace ps = pdma::simulation;
namespace pm = pdma::microgrid;
namespace pp = pdma::pinning;

namespace {

const std::string kSrc = PDMA_SOURCE_DIR;

pp::Graph graph(const std::string& name) { return pp::read_graph_file(kSrc + "/cases/comm/" + name + ".json"); }

pm::Case mg38() { return pm::load_case(kSrc + "/cases/mg38.json"); }

// Independent reference: the case with g's links and `set` pinned, its own operating point and modal analysis.
double fresh_slowest(const pp::Graph& g, const pp::PinSet& set) {
  pm::Case c = mg38();
  c.secondary.links.clear();
  for (const pp::Edge& e : g.edges()) c.secondary.links.emplace_back(std::min(e.u, e.v), std::max(e.u, e.v));
  c.secondary.pinned = std::vector<int>(set.begin(), set.end());
  const pm::OperatingPoint op = pm::operating_point(c, pm::ControlMode::Secondary);
  EXPECT_TRUE(op.ok());
  pm::ModalAnalysis ma(*op.model, op.equilibrium.x);
  ma.compute();
  return ma.max_real_part();
}

}  // namespace

TEST(StablePinning, CandidateOrderIsTheExactSolversOrder) {
  const pp::RateParams params;  // Gc = 30, C = 1, rho* = 10
  for (const char* name : {"paper-ga", "paper-gb", "paper-gc"}) {
    SCOPED_TRACE(name);
    const pp::Graph g = graph(name);
    const auto cands = ps::ordered_feasible_sets(g, params);
    ASSERT_FALSE(cands.empty());
    const pp::PinningResult exact = pp::ExactSolver(params).solve(g);
    EXPECT_EQ(cands.front().set, exact.pinning);
    EXPECT_NEAR(cands.front().rate, exact.rate, 1e-9);
    for (std::size_t i = 1; i < cands.size(); ++i) {
      EXPECT_GE(cands[i].set.size(), cands[i - 1].set.size());
      if (cands[i].set.size() == cands[i - 1].set.size()) {
        EXPECT_LE(cands[i].rate, cands[i - 1].rate * (1 + 1e-12));
      }
      EXPECT_GE(cands[i].rate, 10.0 * (1 - 1e-12));
    }
  }
}

TEST(StablePinning, SharedLinearisationMatchesAFreshModalAnalysis) {
  const pp::Graph gb = graph("paper-gb");
  const ps::StabilityScreen screen(mg38(), gb);
  for (const pp::PinSet& s : {pp::PinSet{1, 5, 6, 7, 9}, pp::PinSet{0, 1, 5, 8}, pp::PinSet{0, 1, 4, 7, 9}}) {
    // Tolerance: the eigenvalues of these state matrices (entries up to ~1e9) are accurate to a few 1e-6 1/s, and
    // the two equilibria (all DGs pinned / this set) agree only to Newton's tolerance; a wrong B_k would be off by
    // O(0.1..1) 1/s.
    const double fresh = fresh_slowest(gb, s), shared = screen.slowest_real_part(s);
    EXPECT_NEAR(shared, fresh, 2e-5 * std::max(1.0, std::abs(fresh)));
  }
}

TEST(StablePinning, Mg38GbDecisionSkipsTheUnstableRateOptimalSet) {
  const pp::RateParams params;
  const pp::Graph gb = graph("paper-gb");
  const ps::StabilityScreen screen(mg38(), gb);
  ps::StableOptions o;
  o.min_damping = 1.0;
  const ps::StableDecision d = ps::decide_stable(screen, gb, params, o);
  ASSERT_TRUE(d.found);
  EXPECT_EQ(d.k_star, 5);
  ASSERT_GE(d.checked.size(), 2u);
  // The rate-optimal Psi^b = {2,6,7,8,10} comes first and is unstable (+0.76 1/s); every candidate before the
  // chosen one misses the margin, the chosen one meets it and rho*.
  EXPECT_EQ(d.checked.front().set, (pp::PinSet{1, 5, 6, 7, 9}));
  EXPECT_GT(d.checked.front().slowest_real, 0.0);
  for (std::size_t i = 0; i + 1 < d.checked.size(); ++i) EXPECT_GT(d.checked[i].slowest_real, -1.0);
  EXPECT_EQ(d.checked.back().set, d.set);
  EXPECT_LE(d.slowest_real, -1.0);
  EXPECT_GE(d.rate, 10.0);
  EXPECT_NEAR(fresh_slowest(gb, d.set), d.slowest_real, 2e-5 * std::max(1.0, std::abs(d.slowest_real)));
  // An unreachable margin: every set meeting rho* is checked and none is returned.
  o.min_damping = 1000.0;
  o.max_candidates = 40;
  const ps::StableDecision none = ps::decide_stable(screen, gb, params, o);
  EXPECT_FALSE(none.found);
  EXPECT_TRUE(none.set.empty());
  EXPECT_EQ(none.checked.size(), std::min<std::size_t>(40, ps::ordered_feasible_sets(gb, params).size()));
  o.min_damping = -1.0;
  EXPECT_THROW(ps::decide_stable(screen, gb, params, o), std::invalid_argument);
}

TEST(StablePinning, DnnScreenKeepsAStableSetAndReplacesAnUnstableOne) {
  // The screened dnn decider on G^b: a stand-in network that returns the unstable Psi^b is overruled by the
  // exact-stable search ({1,2,5,8,10}); one that returns the stable old set {1,2,6,9} is kept.
  const pp::RateParams params;
  const pm::Case c = mg38();
  const pp::Graph gb = graph("paper-gb");
  ps::PolicySpec spec;
  spec.kind = ps::PolicyKind::dnn;
  spec.stability_screen = true;
  spec.min_damping = 1.0;
  std::vector<int> ids(10);
  for (int i = 0; i < 10; ++i) ids[static_cast<std::size_t>(i)] = i + 1;
  auto unstable = ps::make_decider(spec, params, [](const pp::Graph&) { return pp::PinSet{1, 5, 6, 7, 9}; }, &c);
  EXPECT_EQ(unstable->decide(gb, ids, 0), (pp::PinSet{0, 1, 4, 7, 9}));
  auto stable = ps::make_decider(spec, params, [](const pp::Graph&) { return pp::PinSet{0, 1, 5, 8}; }, &c);
  EXPECT_EQ(stable->decide(gb, ids, 0), (pp::PinSet{0, 1, 5, 8}));
  // exact-stable needs the case.
  spec.kind = ps::PolicyKind::exact_stable;
  EXPECT_THROW(ps::make_decider(spec, params, {}, nullptr), pdma::InputError);
  EXPECT_EQ(ps::make_decider(spec, params, {}, &c)->decide(gb, ids, 0), (pp::PinSet{0, 1, 4, 7, 9}));
}
