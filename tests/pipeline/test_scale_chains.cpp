// The shipped scale chains (cases/pipeline-n30.json, -n50, -n100) run end to end, scaled down to a few hundred
// samples: the configs parse as shipped, each chain writes a model for its N and an evaluation whose certified
// decisions all meet rho* (checked independently here: the Laplacian of each test graph, the decided set, a
// symmetric eigen-solve), compared with the optimum where the labels are proven (N = 30, exact) and against the
// labeller and the proven lower bound on k* where they are not (GA test sets).
#include <Eigen/Eigenvalues>

#include "pdma/infer/decide.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"
#include "test_support.hpp"

using namespace pipeline_test;

namespace {

/// The shipped config with its dataset, test set and trainer configs inlined and shrunk (a short training).
json scaled_down(const std::string& name, int topologies, int test_topologies, bool ga) {
  json c = json::parse(slurp(fs::path(kRoot) / "cases" / name));
  for (const char* key : {"dataset", "test_set"}) {
    json& sub = c[key]["config"];
    if (sub.is_string()) sub = json::parse(slurp(fs::path(kRoot) / sub.get<std::string>()));
    sub["n_topologies"] = std::string(key) == "dataset" ? topologies : test_topologies;
    sub["chunk_size"] = 2;
    if (ga) sub["ga"] = {{"population", 12}, {"generations", 6}, {"stall_generations", 3}, {"elites", 1}};
    if (sub.value("exact_node_limit", 0) > 0) sub["exact_node_limit"] = 20000;
  }
  if (c.contains("proven_test_set")) {  // one topology, its exact labels under a node budget (some unproven)
    json& sub = c["proven_test_set"]["config"];
    if (sub.is_string()) sub = json::parse(slurp(fs::path(kRoot) / sub.get<std::string>()));
    sub["n_topologies"] = 1;
    sub["chunk_size"] = 1;
    sub["exact_node_limit"] = 20000;
  }
  c["threads"] = 2;
  json& t = c["train"]["config"];
  if (t.is_string()) t = json::parse(slurp(fs::path(kRoot) / t.get<std::string>()));
  t["epochs"] = 2;
  t["hidden"] = {32};
  t["early_stopping"]["patience"] = 0;
  t["split"] = {{"validation", 0.2}, {"test", 0.1}};
  c["evaluate"]["latency_samples"] = 40;
  c["evaluate"]["solver_samples"] = ga ? 0 : 10;
  c["evaluate"]["ga_samples"] = ga ? 2 : 0;
  return c;
}

/// Runs the scaled-down chain and checks it; returns its output folder.
fs::path run_chain(const std::string& name, int n, int topologies, int test_topologies, bool ga) {
  const fs::path dir = scratch(name.substr(0, name.find('.')));
  const fs::path out = dir / "out";
  const fs::path cfg = write_config(dir, scaled_down(name, topologies, test_topologies, ga));
  std::string o;
  EXPECT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  if (!fs::exists(out / "model/model.json")) return out;
  const auto model = pdma::infer::load_model(out / "model/model.json");
  EXPECT_EQ(model.n_agents(), n);
  const json eval = json::parse(slurp(out / "eval/evaluation.json"));
  const pdma::dataset::DatasetReader test(out / "data/test.h5");
  const auto samples = static_cast<long>(test.n_samples());
  EXPECT_GE(samples, 30) << name;
  EXPECT_EQ(eval.at("raw").at("samples").get<long>(), samples);
  EXPECT_EQ(eval.at("certified").at("feasible").get<double>(), 1.0);
  EXPECT_EQ(eval.at("reference").get<std::string>(), ga ? "labeller" : "optimum");
  EXPECT_EQ(eval.at("labels_proven").get<long>(), ga ? 0 : samples);
  const json& lb = eval.at("lower_bound");
  EXPECT_EQ(lb.at("samples").get<long>(), samples);
  EXPECT_GE(lb.at("label_mean").get<double>(), lb.at("bound_mean").get<double>());
  EXPECT_GE(lb.at("certified_mean").get<double>(), lb.at("bound_mean").get<double>());
  if (!ga) {
    EXPECT_GT(eval.at("latency").at("exact_solver").at("samples").get<long>(), 0);
  }

  // Independent check of the certified decisions on the first test graphs: lambda_min(L + C Psi) >= mu*.
  pdma::infer::Decider decider(model);
  const auto data = test.read(0, std::min<long>(samples, 25));
  const int d = n * (n + 1) / 2;
  const double mu = model.decision().mu_star();
  for (long s = 0; s < std::min<long>(samples, 25); ++s) {
    std::vector<float> v(data.laplacian.begin() + s * d, data.laplacian.begin() + (s + 1) * d);
    const auto decision = decider.decide(std::span<const float>(v));
    std::vector<double> v64(v.begin(), v.end());
    Eigen::MatrixXd m = pdma::pinning::graph_from_laplacian_vector(v64.data(), v64.size()).laplacian();
    for (int a : decision.pinning) m(a, a) += model.decision().pinning_gain;
    const double lam = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m, Eigen::EigenvaluesOnly).eigenvalues()(0);
    EXPECT_GE(lam, mu * (1 - 1e-9)) << name << " sample " << s;
  }
  const std::string report = slurp(out / "report.md");
  EXPECT_NE(report.find("## Evaluation on the independent test set"), std::string::npos);
  if (fs::exists(out / "data/test-proven.h5")) {  // the chain's test set with exact labels
    const json pe = json::parse(slurp(out / "eval/evaluation-proven.json"));
    const long ps = static_cast<long>(pdma::dataset::DatasetReader(out / "data/test-proven.h5").n_samples());
    EXPECT_EQ(pe.at("raw").at("samples").get<long>(), ps);
    EXPECT_EQ(pe.at("certified").at("feasible").get<double>(), 1.0);
    const long proven = pe.at("labels_proven").get<long>();
    EXPECT_LE(proven, ps);
    EXPECT_EQ(pe.at("reference").get<std::string>(), proven == ps ? "optimum" : "labeller");
    EXPECT_NE(report.find("## Evaluation on the test set with exact labels"), std::string::npos);
  }
  return out;
}

}  // namespace

TEST(ScaleChains, N30ExactLabels) { run_chain("pipeline-n30.json", 30, 10, 6, false); }
TEST(ScaleChains, N50BudgetedExactLabels) {
  // The shipped N = 50 chain: budgeted exact labels for training, a GA-labelled test set, and the test set with
  // exact labels.
  EXPECT_TRUE(fs::exists(run_chain("pipeline-n50.json", 50, 6, 4, true) / "data/test-proven.h5"));
}
TEST(ScaleChains, N100BudgetedExactLabels) { run_chain("pipeline-n100.json", 100, 2, 1, true); }
