// The `pdma decide` and `pdma topology` commands: output, and exit code 2 with a one-line message on bad input.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"

namespace {

struct CliRun {
  int code = -1;
  std::string out;
  std::string err;
};

// Runs `pdma <args>` through the shell, capturing stdout and stderr.
CliRun run_pdma(const std::string& args) {
  static int counter = 0;
  const std::string err_file = std::string(PDMA_TEST_TMP) + "/cli_err_" + std::to_string(::getpid()) + "_" +
                               std::to_string(counter++) + ".txt";
  std::filesystem::create_directories(PDMA_TEST_TMP);
  const std::string cmd = std::string("\"") + PDMA_EXE + "\" " + args + " 2>\"" + err_file + "\"";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_file);
  r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
  std::filesystem::remove(err_file);
  return r;
}

std::string src(const std::string& rel) { return std::string("\"") + PDMA_SOURCE_DIR + "/" + rel + "\""; }

std::string write_tmp(const std::string& name, const std::string& text) {
  const std::string path = std::string(PDMA_TEST_TMP) + "/" + name;
  std::filesystem::create_directories(PDMA_TEST_TMP);
  std::ofstream(path) << text;
  return path;
}

void expect_input_error(const CliRun& r, const std::string& fragment) {
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // one line
  EXPECT_TRUE(r.out.empty()) << r.out;
}

}  // namespace

TEST(Cli, DecideJsonOnThePaperGraph) {
  const CliRun r = run_pdma("decide --graph " + src("cases/comm/paper-ga.json") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("pinning"), nlohmann::json({1, 2, 6, 9}));
  EXPECT_EQ(j.at("cardinality"), 4);
  EXPECT_NEAR(j.at("rate").get<double>(), 10.7657, 5e-5);
  EXPECT_NEAR(j.at("lambda_min").get<double>() * 30.0, j.at("rate").get<double>(), 1e-9);
  EXPECT_EQ(j.at("feasible"), true);
  EXPECT_EQ(j.at("optimal"), true);
  EXPECT_EQ(j.at("solver"), "exact");
  EXPECT_GE(j.at("elapsed_us").get<double>(), 0.0);
  // Proven: the bounds close on the answer.
  EXPECT_EQ(j.at("cardinality_lower_bound"), 4);
  EXPECT_EQ(j.at("lambda_upper_bound"), j.at("lambda_min"));
  EXPECT_EQ(j.at("stopped"), false);
  EXPECT_EQ(j.size(), 11u);
}

TEST(Cli, DecideTextAndOtherSolvers) {
  const CliRun r = run_pdma("decide --graph " + src("cases/comm/paper-gb.json"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("{DG2, DG6, DG7, DG8, DG10}"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("feasible:     yes"), std::string::npos) << r.out;
  for (const char* s : {"ga", "greedy", "degree"}) {
    const CliRun q = run_pdma("decide --graph " + src("cases/comm/paper-gc.json") + " --solver " + s + " --seed 3 --json");
    ASSERT_EQ(q.code, 0) << q.err;
    const auto j = nlohmann::json::parse(q.out);
    EXPECT_EQ(j.at("solver"), s);
    EXPECT_EQ(j.at("feasible"), true);
    EXPECT_GE(j.at("cardinality").get<int>(), 5);
  }
}

TEST(Cli, DecideGivenSet) {
  const CliRun r = run_pdma("decide --graph " + src("cases/comm/paper-gb.json") + " --set 1,2,6,9 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("feasible"), false);
  EXPECT_NEAR(j.at("rate").get<double>(), 8.4387, 5e-5);
  EXPECT_EQ(j.at("pinning"), nlohmann::json({1, 2, 6, 9}));
}

TEST(Cli, DecideRefusesBadInput) {
  const std::string ga = " --graph " + src("cases/comm/paper-ga.json");
  expect_input_error(run_pdma("decide --graph /nonexistent.json"), "/nonexistent.json: no such file");
  expect_input_error(run_pdma("decide --graph " + write_tmp("self.json", R"({"n_agents": 3, "edges": [[2, 2]]})")),
                     "field 'edges[0]'");
  expect_input_error(run_pdma("decide --graph " + write_tmp("dup.json", R"({"n_agents": 3, "edges": [[1, 2], [2, 1]]})")),
                     "duplicate link");
  expect_input_error(run_pdma("decide --graph " + write_tmp("range.json", R"({"n_agents": 3, "edges": [[1, 9]]})")),
                     "out of range");
  expect_input_error(run_pdma("decide --graph " + write_tmp("type.json", R"({"n_agents": 3, "edges": [[1, "2"]]})")),
                     "expected an integer");
  expect_input_error(run_pdma("decide --graph " + write_tmp("key.json", R"({"n_agents": 3, "edges": [], "x": 1})")),
                     "field 'x': unknown key");
  expect_input_error(run_pdma("decide --graph " + write_tmp("syntax.json", R"({"n_agents": 3,)")), "not valid JSON");
  expect_input_error(run_pdma("decide" + ga + " --solver simplex"), "solver 'simplex'");
  expect_input_error(run_pdma("decide" + ga + " --control-gain 0"), "--control-gain");
  expect_input_error(run_pdma("decide" + ga + " --pinning-gain -1"), "--pinning-gain");
  expect_input_error(run_pdma("decide" + ga + " --rho-star nan"), "--rho-star");
  expect_input_error(run_pdma("decide" + ga + " --rho-star abc"), "rho-star");
  expect_input_error(run_pdma("decide" + ga + " --set 1,11"), "--set: agent 11 out of range 1..10");
  expect_input_error(run_pdma("decide" + ga + " --set 1,x"), "--set");
  expect_input_error(run_pdma("decide" + ga + " --set 2,2"), "listed twice");
  expect_input_error(run_pdma("decide"), "--graph");
  expect_input_error(run_pdma("decide" + ga + " --bogus"), "--bogus");
  expect_input_error(run_pdma("decide" + ga + " --time-limit -1"), "--time-limit");
  expect_input_error(run_pdma("decide" + ga + " --time-limit inf"), "--time-limit");
  expect_input_error(run_pdma("decide" + ga + " --node-limit -5"), "--node-limit");
  expect_input_error(run_pdma("decide" + ga + " --solver ga --node-limit 100"), "budgets the exact solver");
  expect_input_error(run_pdma("decide" + ga + " --solver greedy --time-limit 1"), "budgets the exact solver");
}

TEST(Cli, DecideExactBeyondTwentyFourAgentsAndUnderATimeLimit) {
  pdma::pinning::Rng rng(1);
  const auto g30 = pdma::pinning::connected_watts_strogatz(30, 4, 0.2, rng);
  const std::string big = write_tmp("big.json", pdma::pinning::graph_to_json(g30));
  const CliRun r = run_pdma("decide --graph " + big + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto e = pdma::pinning::ExactSolver().solve(g30);
  std::vector<int> ids;
  for (int p : e.pinning) ids.push_back(p + 1);
  EXPECT_EQ(j.at("pinning"), nlohmann::json(ids));
  EXPECT_EQ(j.at("optimal"), true);
  EXPECT_EQ(j.at("stopped"), false);
  // N = 64 under a 10 ms limit: a feasible set with bounds that contain it.
  const auto g64 = pdma::pinning::connected_watts_strogatz(64, 4, 0.2, rng);
  const std::string huge = write_tmp("huge.json", pdma::pinning::graph_to_json(g64));
  const CliRun t = run_pdma("decide --graph " + huge + " --json --time-limit 0.01");
  ASSERT_EQ(t.code, 0) << t.err;
  const auto k = nlohmann::json::parse(t.out);
  EXPECT_EQ(k.at("feasible"), true);
  EXPECT_LE(k.at("cardinality_lower_bound").get<int>(), k.at("cardinality").get<int>());
  EXPECT_GE(k.at("lambda_upper_bound").get<double>(), k.at("lambda_min").get<double>());
  EXPECT_EQ(k.at("optimal").get<bool>(), !k.at("stopped").get<bool>());
  const CliRun text = run_pdma("decide --graph " + huge + " --time-limit 0.01");
  ASSERT_EQ(text.code, 0) << text.err;
  if (k.at("stopped").get<bool>()) {
    EXPECT_NE(text.out.find("time limit reached: k* >= "), std::string::npos) << text.out;
  }
  // Under a node limit the answer is the library's (deterministic), stopped, with sound bounds.
  const CliRun nl = run_pdma("decide --graph " + huge + " --json --node-limit 20000");
  ASSERT_EQ(nl.code, 0) << nl.err;
  const auto m = nlohmann::json::parse(nl.out);
  pdma::pinning::ExactBudget budget;
  budget.node_limit = 20000;
  const auto b = pdma::pinning::ExactSolver({}, 64, budget).solve(g64);
  ids.clear();
  for (int p : b.pinning) ids.push_back(p + 1);
  EXPECT_EQ(m.at("pinning"), nlohmann::json(ids));
  EXPECT_EQ(m.at("stopped"), true);
  EXPECT_EQ(m.at("cardinality_lower_bound").get<int>(), b.cardinality_lower_bound);
  const CliRun nt = run_pdma("decide --graph " + huge + " --node-limit 20000");
  ASSERT_EQ(nt.code, 0) << nt.err;
  EXPECT_NE(nt.out.find("node limit reached: k* >= "), std::string::npos) << nt.out;
}

TEST(Cli, TopologyWsWritesTheLibrarysGraph) {
  const CliRun r = run_pdma("topology ws --n 10 --k 4 --p 0.3 --seed 7 --connected");
  ASSERT_EQ(r.code, 0) << r.err;
  pdma::pinning::Rng rng(7);
  const auto expect = pdma::pinning::connected_watts_strogatz(10, 4, 0.3, rng);
  EXPECT_EQ(pdma::pinning::parse_graph_json(r.out, "stdout"), expect);
  const std::string out = std::string(PDMA_TEST_TMP) + "/ws7.json";
  ASSERT_EQ(run_pdma("topology ws --n 10 --k 4 --p 0.3 --seed 7 --connected --output \"" + out + "\"").code, 0);
  EXPECT_EQ(pdma::pinning::read_graph_file(out), expect);
  EXPECT_EQ(run_pdma("topology er --n 12 --p 0.3 --seed 2").code, 0);
  EXPECT_EQ(run_pdma("topology ba --n 12 --m 2 --seed 2").code, 0);
  EXPECT_EQ(run_pdma("topology ws --help").code, 0);
  EXPECT_EQ(run_pdma("decide --help").code, 0);
}

TEST(Cli, TopologyDegradeWritesTheDisruptionSequence) {
  const CliRun r = run_pdma("topology degrade --graph " + src("cases/comm/paper-ga.json") + " --seed 3 --include-disconnected");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  const auto base = pdma::pinning::read_graph_file(std::string(PDMA_SOURCE_DIR) + "/cases/comm/paper-ga.json");
  pdma::pinning::Rng rng(3);
  const auto seq = pdma::pinning::disruption_sequence(base, rng, true);
  ASSERT_EQ(j.at("graphs").size(), seq.size());
  for (std::size_t i = 0; i < seq.size(); ++i)
    EXPECT_EQ(pdma::pinning::parse_graph_json(j.at("graphs")[i].dump(), "graphs"), seq[i]);
  EXPECT_EQ(j.at("failed_links").size(), seq.size() - 1);
  EXPECT_EQ(j.at("seed"), 3);
}

TEST(Cli, TopologyRefusesBadSettings) {
  expect_input_error(run_pdma("topology ws --n 10 --k 3 --p 0.3"), "k = 3");
  expect_input_error(run_pdma("topology ws --n 10 --k 4 --p 1.3"), "p = 1.3");
  expect_input_error(run_pdma("topology ws --n 0 --k 0 --p 0.3"), "n = 0");
  expect_input_error(run_pdma("topology ws --n 10 --k 0 --p 0.3 --connected --max-tries 3"), "no connected graph");
  expect_input_error(run_pdma("topology ws --n ten"), "--n");
  expect_input_error(run_pdma("topology ba --n 5 --m 5"), "m = 5");
  expect_input_error(run_pdma("topology degrade --graph /nonexistent.json"), "no such file");
  expect_input_error(run_pdma("topology"), "");
}
