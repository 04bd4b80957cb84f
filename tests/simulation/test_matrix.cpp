// Every shipped scenario with every policy runs: cases/scenarios/case1.json and case2.json on cases/mg38.json with
// the policies fixed, exact, ga, dnn (models/n10-ws-k4.json) and exact-stable, each to just after its first event (Case 1: the
// load drop at 0.5 s; Case 2: the first disruption at 1.5 s and its re-pinning 20 ms later). Asserted per run:
// it completes, the run file's recorded scenario reads back (the summary re-parses it) naming the policy that ran,
// and every decision is what that policy promises: fixed keeps the case's set, the others meet rho* = 10 on the
// graph in force, checked here by Gc lambda_min(L + C Psi) computed independently.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pdma/microgrid/case.hpp"
#include "pdma/simulation/run_file.hpp"
#include "pdma/simulation/scenario.hpp"
#include "pdma/simulation/simulate.hpp"
#include "pdma/simulation/summary.hpp"

namespace ps = pdma::simulation;
namespace fs = std::filesystem;

namespace {

const std::string kSrc = PDMA_SOURCE_DIR;
const fs::path kTmp = [] {
  const fs::path dir = fs::path(PDMA_TEST_TMP) / ("matrix-" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir;
}();

struct Cell {
  const char* scenario;
  ps::PolicyKind policy;
  double until;
};

class ScenarioPolicy : public ::testing::TestWithParam<Cell> {};

std::string cell_name(const ::testing::TestParamInfo<Cell>& i) {
  std::string p(ps::to_string(i.param.policy));
  std::replace(p.begin(), p.end(), '-', '_');  // gtest names: letters, digits, underscores
  return std::string(i.param.scenario) + "_" + p;
}

}  // namespace

TEST_P(ScenarioPolicy, RunsAndEveryDecisionKeepsItsPromise) {
  const Cell& cell = GetParam();
  ps::SimulateOptions o;
  o.case_path = kSrc + "/cases/mg38.json";
  o.scenario_path = kSrc + "/cases/scenarios/" + cell.scenario + ".json";
  o.out = kTmp / (std::string(cell.scenario) + "-" + std::string(ps::to_string(cell.policy)) + ".h5");
  o.policy = cell.policy;
  if (cell.policy == ps::PolicyKind::dnn) o.model_path = kSrc + "/models/n10-ws-k4.json";
  o.until = cell.until;
  const ps::SimulateReport r = ps::simulate(o);
  ASSERT_TRUE(r.complete);
  EXPECT_EQ(r.policy, cell.policy);
  const ps::RunData d = ps::read_run(o.out);
  EXPECT_EQ(d.status, "complete");
  EXPECT_EQ(d.meta.policy, std::string(ps::to_string(cell.policy)));
  // The recorded scenario is a valid scenario of the policy that ran (the summary of the file re-parses it).
  const ps::Scenario rec = ps::parse_scenario_text(d.meta.scenario_json, "recorded scenario");
  EXPECT_EQ(rec.policy.kind, cell.policy);
  if (cell.policy == ps::PolicyKind::dnn) {
    EXPECT_NE(rec.policy.model.find("n10-ws-k4.json"), std::string::npos);
  }
  EXPECT_NO_THROW(ps::summarize(d));
  const bool case2 = std::string(cell.scenario) == "case2";
  ASSERT_EQ(d.decisions.size(), case2 ? 2u : 1u);  // the initial decision (+ the first disruption's)
  const pdma::microgrid::Case c = pdma::microgrid::load_case(o.case_path);
  for (std::size_t k = 0; k < d.decisions.size(); ++k) {
    const auto& dec = d.decisions[k];
    std::size_t stage = 0;
    for (std::size_t s = 0; s < d.graph_time.size(); ++s)
      if (d.graph_time[s] <= dec.time + 1e-12) stage = s;
    Eigen::MatrixXd M = d.graphs[stage].laplacian();
    for (int i : dec.set) M(i, i) += c.secondary.Cg_omega;
    const double rate = c.secondary.C_omega * Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M).eigenvalues()(0);
    EXPECT_NEAR(rate, dec.rate, 1e-9) << "decision " << k;
    if (cell.policy == ps::PolicyKind::fixed) {
      EXPECT_EQ(std::vector<int>(dec.set.begin(), dec.set.end()), c.secondary.pinned) << "decision " << k;
    } else {
      EXPECT_GE(rate, 10.0) << "decision " << k;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shipped, ScenarioPolicy,
    ::testing::Values(Cell{"case1", ps::PolicyKind::fixed, 0.6}, Cell{"case1", ps::PolicyKind::exact, 0.6},
                      Cell{"case1", ps::PolicyKind::ga, 0.6}, Cell{"case1", ps::PolicyKind::dnn, 0.6},
                      Cell{"case2", ps::PolicyKind::fixed, 1.6}, Cell{"case2", ps::PolicyKind::exact, 1.6},
                      Cell{"case2", ps::PolicyKind::ga, 1.6}, Cell{"case2", ps::PolicyKind::dnn, 1.6},
                      Cell{"case1", ps::PolicyKind::exact_stable, 0.6},
                      Cell{"case2", ps::PolicyKind::exact_stable, 1.6}),
    cell_name);
