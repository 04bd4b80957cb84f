// The paper's case studies on cases/mg38.json through simulate(): Case 1 settling and power
// sharing, Case 2 with fixed / dnn / exact pinning, the measured decay rate against Gc lambda_min(L + C Psi).
// Reference numbers (copied from ../shared/data/README.md, "The paper's communication graph", Gc = 30, C = 1,
// rho* = 10): G^b with the old set {1,2,6,9}: rate 8.4387 (infeasible); optimal sets Psi^b = {2,6,7,8,10},
// Psi^c = {3,4,6,9,10}.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/simulation/run_file.hpp"
#include "pdma/simulation/simulate.hpp"

namespace ps = pdma::simulation;
namespace fs = std::filesystem;

namespace {

const std::string kSrc = PDMA_SOURCE_DIR;
const fs::path kTmp = [] {
  // One folder per test process: ctest runs the tests of one binary in parallel processes (two Case 1 tests
  // wrote the same cached run file at once).
  const fs::path dir = fs::path(PDMA_TEST_TMP) / ("cases-" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir;
}();

struct CaseRun {
  ps::SimulateReport report;
  ps::RunData data;
};

// One run per (scenario, policy, until, inverter), cached for the whole test program.
const CaseRun& run(const std::string& scenario, ps::PolicyKind policy, double until = 0.0,
                   pdma::microgrid::InverterModel inv = pdma::microgrid::InverterModel::Pogaku) {
  static std::map<std::string, CaseRun> cache;
  const std::string key = scenario + "-" + std::string(ps::to_string(policy)) + "-" + std::to_string(until) + "-" +
                          pdma::microgrid::to_string(inv);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  ps::SimulateOptions o;
  o.case_path = kSrc + "/cases/mg38.json";
  o.scenario_path = kSrc + "/cases/scenarios/" + scenario + ".json";
  o.out = kTmp / ("cases-" + key + ".h5");
  o.policy = policy;
  if (policy == ps::PolicyKind::dnn) o.model_path = kSrc + "/models/n10-ws-k4.json";
  o.until = until;
  o.inverter = inv;
  CaseRun r;
  r.report = ps::simulate(o);
  r.data = ps::read_run(o.out);
  return cache.emplace(key, std::move(r)).first->second;
}

// Samples with t0 <= t < t1.
std::vector<Eigen::Index> rows_in(const ps::RunData& d, double t0, double t1) {
  std::vector<Eigen::Index> r;
  for (Eigen::Index i = 0; i < d.time.size(); ++i)
    if (d.time(i) >= t0 - 1e-12 && d.time(i) < t1 - 1e-12) r.push_back(i);
  return r;
}

}  // namespace

TEST(Case1, EveryDgSettlesWithin1p5sAfterEachEventAndSharesPower) {
  const CaseRun& r = run("case1", ps::PolicyKind::exact);
  ASSERT_TRUE(r.data.complete);
  EXPECT_EQ(r.data.status, "complete");
  const double events[] = {0.5, 2.5, 4.5}, ends[] = {2.5, 4.5, 6.5 + 1e-9};
  for (int e = 0; e < 3; ++e) {
    const auto rows = rows_in(r.data, events[e] + 1.5, ends[e]);
    ASSERT_GT(rows.size(), 400u);
    double w = 0.0, v = 0.0, share = 0.0;
    for (Eigen::Index i : rows) {
      w = std::max(w, (r.data.omega.row(i).array() - 1.0).abs().maxCoeff());
      v = std::max(v, (r.data.v.row(i).array() - 1.0).abs().maxCoeff());
      const Eigen::ArrayXd mpP = r.data.meta.mp.array() * r.data.p.row(i).transpose().array();
      share = std::max(share, (mpP.maxCoeff() - mpP.minCoeff()) / mpP.abs().mean());
    }
    EXPECT_LE(w, 1e-4) << "event at " << events[e] << " s";
    EXPECT_LE(v, 1e-3) << "event at " << events[e] << " s";
    EXPECT_LE(share, 0.01) << "event at " << events[e] << " s";
    // The load change is visible: the frequency left the band right after the event.
    const auto early = rows_in(r.data, events[e], events[e] + 0.1);
    double dev = 0.0;
    for (Eigen::Index i : early) dev = std::max(dev, (r.data.omega.row(i).array() - 1.0).abs().maxCoeff());
    EXPECT_GT(dev, 1e-4) << "event at " << events[e] << " s";
  }
  // The summary agrees: settled (omega within 1e-4, V within 1e-3) within 1.5 s of every event.
  ASSERT_EQ(r.report.summary.events.size(), 3u);
  for (const auto& e : r.report.summary.events) {
    ASSERT_TRUE(e.settling_omega.has_value());
    ASSERT_TRUE(e.settling_v.has_value());
    EXPECT_LE(*e.settling_omega, 1.5);
    EXPECT_LE(*e.settling_v, 1.5);
    // The summary's power-sharing spread is the settled one (at the end of the event window).
    EXPECT_TRUE(e.sharing_after_settling);
    EXPECT_LE(e.sharing_spread_rel, 0.01);
  }
}

TEST(Case2, FixedPinningFallsBelowRhoStarAfterTheFirstDisruption) {
  const CaseRun& r = run("case2", ps::PolicyKind::fixed);
  ASSERT_TRUE(r.data.complete);
  for (Eigen::Index i : rows_in(r.data, 1.6, 2.4)) {
    EXPECT_NEAR(r.data.rate(i), 8.4387, 5e-4);
    EXPECT_LT(r.data.rate(i), 10.0);
  }
  for (Eigen::Index i : rows_in(r.data, 0.0, 1.5)) EXPECT_NEAR(r.data.rate(i), 10.7657, 5e-4);
}

TEST(Case2, EveryDnnDecisionMeetsRhoStar) {
  const CaseRun& r = run("case2", ps::PolicyKind::dnn);
  ASSERT_TRUE(r.data.complete);
  ASSERT_EQ(r.data.decisions.size(), 3u);
  for (std::size_t k = 0; k < r.data.decisions.size(); ++k) {
    const auto& d = r.data.decisions[k];
    EXPECT_EQ(d.policy, ps::PolicyKind::dnn);
    EXPECT_TRUE(d.feasible) << "decision " << k;
    // Independent check of the recorded rate: Gc lambda_min(L + C Psi) on the graph in force at that time.
    std::size_t stage = 0;
    for (std::size_t s = 0; s < r.data.graph_time.size(); ++s)
      if (r.data.graph_time[s] <= d.time + 1e-12) stage = s;
    const Eigen::MatrixXd L = r.data.graphs[stage].laplacian();
    Eigen::MatrixXd M = L;
    for (int i : d.set) M(i, i) += 1.0;
    const double rate = 30.0 * Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M).eigenvalues()(0);
    EXPECT_NEAR(rate, d.rate, 1e-9);
    EXPECT_GE(rate, 10.0) << "decision " << k;
  }
  // In force after the disruptions (the rate time series): >= rho* once each re-pinning took effect.
  for (Eigen::Index i : rows_in(r.data, 1.53, 3.5)) EXPECT_GE(r.data.rate(i), 10.0);
  for (Eigen::Index i : rows_in(r.data, 3.53, 6.5)) EXPECT_GE(r.data.rate(i), 10.0);
}

TEST(Case2, ExactRepinsToThePapersSets) {
  // The exact run only to just after the second decision: with Psi^b on G^b the full model of mg38 loses
  // stability after the load rise at 2.5 s (reported in docs/simulation.md), which makes the rest very slow.
  const CaseRun& r = run("case2", ps::PolicyKind::exact, 3.55);
  ASSERT_EQ(r.data.decisions.size(), 3u);
  EXPECT_EQ(r.data.decisions[0].set, (pdma::pinning::PinSet{0, 1, 5, 8}));     // Psi^a {1,2,6,9}
  EXPECT_EQ(r.data.decisions[1].set, (pdma::pinning::PinSet{1, 5, 6, 7, 9}));  // Psi^b {2,6,7,8,10}
  EXPECT_EQ(r.data.decisions[2].set, (pdma::pinning::PinSet{2, 3, 5, 8, 9}));  // Psi^c {3,4,6,9,10}
  EXPECT_NEAR(r.data.decisions[1].rate, 12.2270, 5e-4);
  EXPECT_NEAR(r.data.decisions[2].rate, 11.3895, 5e-4);
  EXPECT_NEAR(r.data.decisions[1].effective_time, 1.52, 1e-12);  // the scenario's 20 ms decision delay
}

// Slowest mode of the full model on graph g with `set` pinned (0-based DGs).
double slowest_on(const pdma::pinning::Graph& g, const std::vector<int>& set, pdma::microgrid::InverterModel inv) {
  pdma::microgrid::Case c = pdma::microgrid::with_inverter_model(pdma::microgrid::load_case(kSrc + "/cases/mg38.json"), inv);
  c.secondary.links.clear();
  for (int u = 0; u < g.n_agents(); ++u)
    for (int v = u + 1; v < g.n_agents(); ++v)
      if (g.has_edge(u, v)) c.secondary.links.emplace_back(u, v);
  c.secondary.pinned = set;
  const auto op = pdma::microgrid::operating_point(c, pdma::microgrid::ControlMode::Secondary);
  pdma::microgrid::ModalAnalysis ma(*op.model, op.equilibrium.x);
  ma.compute();
  return ma.max_real_part();
}

TEST(Case2, ExactStableKeepsTheClosedLoopStableThroughTheRun) {
  // The stability-constrained policy (Pogaku's inverter, margin 0): on G^b it passes over the rate-optimal
  // Psi^b = {2,6,7,8,10} (unstable, +0.76 1/s) and on G^c over Psi^c = {3,4,6,9,10} (+0.84); every set meets rho*
  // and the run settles after every load event (the exact policy's run does not: docs/simulation.md).
  const CaseRun& r = run("case2", ps::PolicyKind::exact_stable);
  ASSERT_TRUE(r.data.complete);
  ASSERT_EQ(r.data.decisions.size(), 3u);
  EXPECT_EQ(r.data.decisions[0].set, (pdma::pinning::PinSet{0, 1, 5, 8}));  // Psi^a is stable on G^a
  EXPECT_NE(r.data.decisions[1].set, (pdma::pinning::PinSet{1, 5, 6, 7, 9}));
  EXPECT_NE(r.data.decisions[2].set, (pdma::pinning::PinSet{2, 3, 5, 8, 9}));
  for (const auto& d : r.data.decisions) EXPECT_GE(d.rate, 10.0);
  for (int k = 1; k <= 2; ++k) {
    std::vector<int> set(r.data.decisions[k].set.begin(), r.data.decisions[k].set.end());
    EXPECT_LT(slowest_on(r.data.graphs[k], set, pdma::microgrid::InverterModel::Pogaku), 0.0) << "decision " << k;
  }
  const auto& ev = r.report.summary.events;
  ASSERT_EQ(ev.size(), 5u);
  for (int e : {0, 2, 4}) {
    ASSERT_TRUE(ev[e].settling_omega.has_value()) << "event " << e;
    EXPECT_LE(*ev[e].settling_omega, 1.5) << "event " << e;
    EXPECT_LT(ev[e].sharing_spread_rel, 0.01) << "event " << e;
  }
  const CaseRun& x = run("case2", ps::PolicyKind::exact);  // the unscreened policy, for contrast
  EXPECT_FALSE(x.report.summary.events[4].settling_omega.has_value());
}

TEST(Case2, RecoveryWithFixedPinningIsNotSlowerOnThisModel) {
  // One would expect a measurably slower recovery with the fixed set (rate 8.44 < rho*) than with dnn re-pinning
  // (12.11). On this model it is not, under either inverter, and the linearisation says why: after a load step the
  // slowest mode is a power-sharing oscillation (CP loop), not the consensus mode, and on G^b it is nearly the same
  // for both sets (Pogaku: -4.74 and -4.75 1/s; bus-regulated: -2.47 and -2.51; docs/simulation.md). Asserted:
  // the rates in force differ as designed; both runs settle within 1.5 s of each load event; the slowest real parts
  // are within 10 % of each other; on the voltage channel (where Gc lambda_min acts: the decay rate of
  // ||V - V_ref||, log-linear fit, after each load step under disruption) fixed is not slower than dnn by more
  // than 15 %; with the bus-regulated inverter also the frequency settling after 2.5 s agrees within 15 %.
  using pdma::microgrid::InverterModel;
  for (const InverterModel inv : {InverterModel::Pogaku, InverterModel::BusRegulated}) {
    SCOPED_TRACE(pdma::microgrid::to_string(inv));
    const CaseRun& f = run("case2", ps::PolicyKind::fixed, 0.0, inv);
    const CaseRun& d = run("case2", ps::PolicyKind::dnn, 0.0, inv);
    ASSERT_EQ(f.report.summary.events.size(), 5u);
    ASSERT_EQ(d.report.summary.events.size(), 5u);
    for (int e : {2, 4}) {
      const auto& fe = f.report.summary.events[e];
      const auto& de = d.report.summary.events[e];
      ASSERT_TRUE(fe.settling_omega.has_value());
      ASSERT_TRUE(de.settling_omega.has_value());
      EXPECT_LE(*fe.settling_omega, 1.5);
      EXPECT_LE(*de.settling_omega, 1.5);
      EXPECT_LT(fe.rate_in_force, 10.0);
      EXPECT_GE(de.rate_in_force, 10.0);
      ASSERT_TRUE(fe.decay_v.ok);
      ASSERT_TRUE(de.decay_v.ok);
      EXPECT_GT(fe.decay_v.rate, 0.85 * de.decay_v.rate) << "event " << e;
    }
    EXPECT_GT(d.report.summary.events[2].rate_in_force / f.report.summary.events[2].rate_in_force, 1.3);
    ASSERT_EQ(f.data.graphs.size(), 3u);
    ASSERT_EQ(f.data.graphs[1].n_edges(), 13);  // the stage after the first disruption (G^b)
    const std::vector<int> fixed_set(f.data.decisions[0].set.begin(), f.data.decisions[0].set.end());
    const std::vector<int> dnn_set(d.data.decisions[1].set.begin(), d.data.decisions[1].set.end());
    const double sf = slowest_on(f.data.graphs[1], fixed_set, inv), sd = slowest_on(f.data.graphs[1], dnn_set, inv);
    EXPECT_LT(sf, -1.0);
    EXPECT_LT(sd, -1.0);
    EXPECT_NEAR(sf / sd, 1.0, 0.1);
    if (inv == InverterModel::BusRegulated) {
      const double tf = *f.report.summary.events[2].settling_omega, td = *d.report.summary.events[2].settling_omega;
      EXPECT_NEAR(tf / td, 1.0, 0.15);
    }
  }
}

TEST(Case1, MeasuredDecayRateIsSetByTheSharingModeNotGcLambdaMin) {
  // Both figures are in the summary. On the full model the measured decay of ||omega - 1|| after a load step is not
  // Gc lambda_min = 10.77 1/s: the frequency error is driven by the power-sharing term and decays with the
  // least-damped mode of the linearisation (docs/simulation.md): with Pogaku's inverter 8.33, 8.34, 8.33 1/s
  // against the mode -7.21 +- j42.3; with the bus-regulated one 4.70, 4.64, 4.68 against -4.11 +- j39.5. Asserted:
  // the measured rate is within 20 % of that mode's decay (the log-linear fit runs over an oscillation) and below
  // the consensus rate (bus-regulated: well below, < 0.6 x); the voltage-consensus mode's agreement with
  // Gc lambda_min (bus-regulated) is checked in tests/microgrid (MicrogridModes.Mg38VoltageConsensusModeIsGcLambdaMin).
  using pdma::microgrid::InverterModel;
  for (const InverterModel inv : {InverterModel::Pogaku, InverterModel::BusRegulated}) {
    SCOPED_TRACE(pdma::microgrid::to_string(inv));
    const CaseRun& r = run("case1", ps::PolicyKind::exact, 0.0, inv);
    const auto op = pdma::microgrid::operating_point(
        pdma::microgrid::with_inverter_model(pdma::microgrid::load_case(kSrc + "/cases/mg38.json"), inv),
        pdma::microgrid::ControlMode::Secondary);
    pdma::microgrid::ModalAnalysis ma(*op.model, op.equilibrium.x);
    ma.compute();
    const double sigma = -ma.max_real_part();
    ASSERT_GT(sigma, 0.0);
    ASSERT_EQ(r.report.summary.events.size(), 3u);
    for (const auto& e : r.report.summary.events) {
      ASSERT_TRUE(e.decay_omega.ok);
      EXPECT_NEAR(e.decay_omega.rate, sigma, 0.2 * sigma);
      EXPECT_LT(e.decay_omega.rate, (inv == InverterModel::Pogaku ? 0.85 : 0.6) * e.rate_in_force);
      EXPECT_NEAR(e.rate_in_force, 10.7657, 5e-4);
    }
  }
}
