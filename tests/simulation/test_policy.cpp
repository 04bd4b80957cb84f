// The pinning policy engine on the paper's Case 2 communication graphs.
#include <algorithm>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "pdma/core/error.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/simulation/policy.hpp"

namespace ps = pdma::simulation;
namespace pp = pdma::pinning;

namespace {

// G^a: cases/comm/paper-ga.json (the reconstruction of the paper's Fig. 6a in ../shared/data/paper_comm_graph.json).
pp::Graph graph_a() { return pp::read_graph_file(std::string(PDMA_SOURCE_DIR) + "/cases/comm/paper-ga.json"); }
pp::Graph graph_b() {
  pp::Graph g = graph_a();
  for (auto [u, v] : std::vector<std::pair<int, int>>{{1, 3}, {1, 5}, {1, 10}, {2, 3}, {2, 10}, {4, 5}, {6, 8}})
    g.remove_edge(u - 1, v - 1);
  return g;
}
pp::Graph graph_c() {
  pp::Graph g = graph_b();
  g.remove_edge(0, 6);
  return g;
}

// Expected optimal sets and rates on that graph (Gc = 30, C = 1, rho* = 10), from the table in
// ../shared/data/README.md ("The paper's communication graph"): the paper's Psi^a, Psi^b, Psi^c.
const pp::PinSet kPsiA{0, 1, 5, 8};      // {DG1, DG2, DG6, DG9}, rate 10.7657
const pp::PinSet kPsiB{1, 5, 6, 7, 9};   // {DG2, DG6, DG7, DG8, DG10}, rate 12.2270
const pp::PinSet kPsiC{2, 3, 5, 8, 9};   // {DG3, DG4, DG6, DG9, DG10}, rate 11.3895

pp::RateParams paper() { return pp::RateParams(30.0, 1.0, 10.0); }

// lambda_min(L + C Psi) by a dense eigen-solve, independent of pdma::pinning.
double lambda_min_ref(const pp::Graph& g, const pp::PinSet& pins, double c) {
  Eigen::MatrixXd m = g.laplacian();
  for (int p : pins) m(p, p) += c;
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m).eigenvalues().minCoeff();
}

}  // namespace

TEST(Policy, ExactRepinsToThePapersSetsThroughCase2) {
  ps::PolicySpec spec;
  spec.kind = ps::PolicyKind::exact;
  ps::PolicyEngine engine(ps::make_decider(spec, paper()), paper(), 0.02);
  const auto& d0 = engine.decide(0.0, graph_a(), {}, true);
  EXPECT_EQ(d0.set, kPsiA);
  EXPECT_DOUBLE_EQ(d0.effective_time, 0.0);
  EXPECT_NEAR(d0.rate, 10.7657, 1e-4);
  EXPECT_TRUE(d0.feasible);
  EXPECT_EQ(d0.n_links, 20);
  // After the first disruption the old set is no longer feasible (the paper: 10.8318 -> 8.4479; here 8.4387).
  const ps::RateInForce old = engine.evaluate(graph_b(), kPsiA);
  EXPECT_NEAR(old.rate, 8.4387, 1e-4);
  EXPECT_FALSE(old.feasible);
  const auto& d1 = engine.decide(1.5, graph_b());
  EXPECT_EQ(d1.set, kPsiB);
  EXPECT_DOUBLE_EQ(d1.effective_time, 1.52);
  EXPECT_NEAR(d1.rate, 12.2270, 1e-4);
  EXPECT_TRUE(d1.feasible);
  const auto& d2 = engine.decide(3.5, graph_c());
  EXPECT_EQ(d2.set, kPsiC);
  EXPECT_NEAR(d2.rate, 11.3895, 1e-4);
  EXPECT_NEAR(d2.rate, 30.0 * lambda_min_ref(graph_c(), kPsiC, 1.0), 1e-9);
  ASSERT_EQ(engine.decisions().size(), 3u);
  for (const auto& d : engine.decisions()) {
    EXPECT_EQ(d.policy, ps::PolicyKind::exact);
    EXPECT_GE(d.latency_us, 0.0);
  }
}

TEST(Policy, FixedKeepsItsSetAndReportsTheRateDrop) {
  ps::PolicySpec spec;
  spec.kind = ps::PolicyKind::fixed;
  spec.set = kPsiA;
  ps::PolicyEngine engine(ps::make_decider(spec, paper()), paper(), 0.0);
  EXPECT_EQ(engine.decide(0.0, graph_a(), {}, true).set, kPsiA);
  const auto& d = engine.decide(1.5, graph_b());
  EXPECT_EQ(d.set, kPsiA);
  EXPECT_FALSE(d.feasible);
  EXPECT_NEAR(d.rate, 30.0 * lambda_min_ref(graph_b(), kPsiA, 1.0), 1e-9);
  EXPECT_LT(d.rate, 10.0);
}

TEST(Policy, GaIsDeterministicAndFeasible) {
  ps::PolicySpec spec;
  spec.kind = ps::PolicyKind::ga;
  spec.ga.seed = 42;
  auto run = [&] {
    ps::PolicyEngine engine(ps::make_decider(spec, paper()), paper(), 0.0);
    engine.decide(0.0, graph_a(), {}, true);
    engine.decide(1.5, graph_b());
    engine.decide(3.5, graph_c());
    return engine.decisions();
  };
  const auto a = run();
  const auto b = run();
  ASSERT_EQ(a.size(), 3u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].set, b[i].set);
    EXPECT_EQ(a[i].rate, b[i].rate);
    EXPECT_TRUE(a[i].feasible) << "decision " << i;
    EXPECT_EQ(a[i].policy, ps::PolicyKind::ga);
  }
}

TEST(Policy, DnnGoesThroughThePluggableFunction) {
  ps::PolicySpec spec;
  spec.kind = ps::PolicyKind::dnn;
  spec.model = "models/n10-ws-k4.json";
  EXPECT_THROW(ps::make_decider(spec, paper()), pdma::InputError);  // no inference function plugged in
  int calls = 0;
  ps::DnnFunction f = [&](const pp::Graph& g) {
    ++calls;
    EXPECT_EQ(g.n_agents(), 10);
    return pp::PinSet{9, 1, 5, 6, 7};  // unsorted on purpose: the engine sorts
  };
  ps::PolicyEngine engine(ps::make_decider(spec, paper(), f), paper(), 0.05);
  const auto& d = engine.decide(1.5, graph_b());
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(d.set, kPsiB);
  EXPECT_EQ(d.policy, ps::PolicyKind::dnn);
  EXPECT_DOUBLE_EQ(d.effective_time, 1.55);
  EXPECT_TRUE(d.feasible);
  // A decider that returns garbage is caught.
  ps::PolicyEngine bad(ps::make_decider(spec, paper(), [](const pp::Graph&) { return pp::PinSet{3, 3}; }), paper(), 0.0);
  EXPECT_THROW(bad.decide(0.0, graph_a()), std::runtime_error);
  ps::PolicyEngine out(ps::make_decider(spec, paper(), [](const pp::Graph&) { return pp::PinSet{10}; }), paper(), 0.0);
  EXPECT_THROW(out.decide(0.0, graph_a()), std::runtime_error);
}

TEST(Policy, DisconnectedDgIsLeftOutOfDecisionAndRate) {
  std::vector<bool> active(10, true);
  active[5] = false;  // DG6 disconnected
  std::vector<int> ids;
  const pp::Graph sub = ps::induced_subgraph(graph_a(), active, ids);
  EXPECT_EQ(sub.n_agents(), 9);
  EXPECT_EQ(ids, (std::vector<int>{0, 1, 2, 3, 4, 6, 7, 8, 9}));
  EXPECT_EQ(sub.n_edges(), 20 - graph_a().degree(5));
  ps::PolicySpec spec;
  spec.kind = ps::PolicyKind::exact;
  ps::PolicyEngine engine(ps::make_decider(spec, paper()), paper(), 0.0);
  const auto& d = engine.decide(2.0, graph_a(), active);
  EXPECT_TRUE(std::find(d.set.begin(), d.set.end(), 5) == d.set.end());
  pp::PinSet local;
  for (int p : d.set) local.push_back(static_cast<int>(std::find(ids.begin(), ids.end(), p) - ids.begin()));
  EXPECT_NEAR(d.rate, 30.0 * lambda_min_ref(sub, local, 1.0), 1e-9);
  EXPECT_TRUE(d.feasible);
  // A fixed set that pins the disconnected DG keeps only its other pins.
  ps::PolicySpec fx;
  fx.kind = ps::PolicyKind::fixed;
  fx.set = kPsiA;
  ps::PolicyEngine fixed(ps::make_decider(fx, paper()), paper(), 0.0);
  EXPECT_EQ(fixed.decide(2.0, graph_a(), active).set, (pp::PinSet{0, 1, 8}));
  EXPECT_THROW(ps::PolicyEngine(nullptr, paper(), 0.0), std::invalid_argument);
  EXPECT_THROW(ps::PolicyEngine(ps::make_decider(fx, paper()), paper(), -1.0), std::invalid_argument);
}
