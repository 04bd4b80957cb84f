// pdma plot on a run file written by the run writer (the secondary-control fixture through Case 2 with exact).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "pdma/simulation/simulation.hpp"
#include "secondary_plant.hpp"

namespace fs = std::filesystem;
namespace ps = pdma::simulation;
namespace pp = pdma::pinning;

namespace {

// One scratch folder per test process: ctest runs the tests of this binary in parallel processes.
const std::string kTmp = [] {
  const std::string d = std::string(PDMA_TEST_TMP) + "/plot-" + std::to_string(getpid());
  fs::create_directories(d);
  return d;
}();

int run_cli(const std::string& args, std::string* err = nullptr) {
  const std::string errfile = kTmp + "/plot_err.txt";
  const int status = std::system((std::string(PDMA_EXE) + " " + args + " > /dev/null 2> " + errfile).c_str());
  if (err) {
    std::ifstream in(errfile);
    err->assign(std::istreambuf_iterator<char>(in), {});
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool is_png(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in && std::string(sig + 1, 3) == "PNG" && fs::file_size(p) > 10000;
}

std::string write_run() {
  Eigen::VectorXd mp(10), nq(10), p(3), q(3);
  mp << 5.102e-3, 1.502e-3, 4.506e-3, 2.253e-3, 2.253e-3, 5.102e-3, 1.502e-3, 4.506e-3, 2.253e-3, 2.253e-3;
  nq << 0.02, 1.0 / 30, 0.02, 0.05, 0.05, 0.02, 1.0 / 30, 0.02, 0.05, 0.05;
  p << 0.4, 0.3, 0.5;
  q << 0.2, 0.1, 0.2;
  ps::testing::SecondaryPlant plant(mp, nq, {2, 3, 4}, p, q);
  ps::Scenario s = ps::read_scenario_file(std::string(PDMA_SOURCE_DIR) + "/cases/scenarios/case2.json");
  s.policy.kind = ps::PolicyKind::exact;
  s.output_step = 0.005;
  for (auto& e : s.events)
    if (e.kind == ps::EventKind::load_change) e.nodes = {2, 3, 4};
  ps::RunMetadata m;
  m.case_name = "fixture";
  m.scenario_json = ps::to_json(s).dump();
  m.policy = "exact";
  m.node_ids = {2, 3, 4};
  m.n_dg = 10;
  m.mp = mp;
  m.nq = nq;
  const std::string path = kTmp + "/plot_run.h5";
  const pp::RateParams params(30.0, 1.0, 10.0);
  ps::PolicyEngine engine(ps::make_decider(s.policy, params), params, s.decision_delay);
  ps::RunWriter writer(path, m);
  ps::run_simulation(plant, plant.steady_state(), s,
                     pp::read_graph_file(std::string(PDMA_SOURCE_DIR) + "/cases/comm/paper-ga.json"), engine, writer,
                     ps::integrator_settings(s.solver));
  return path;
}

}  // namespace

TEST(Plot, DrawsFig7AndFig6) {
  const std::string run = write_run();
  const fs::path out = kTmp + "/plots";
  fs::remove_all(out);
  std::string err;
  ASSERT_EQ(run_cli("plot " + run + " --out " + out.string(), &err), 0) << err;
  EXPECT_TRUE(is_png(out / "plot_run-fig7.png"));
  EXPECT_TRUE(is_png(out / "plot_run-fig6.png"));
  // Without --out, next to the run file.
  ASSERT_EQ(run_cli("plot " + run), 0);
  EXPECT_TRUE(is_png(fs::path(kTmp) / "plot_run-fig7.png"));
}

TEST(Plot, ClearErrors) {
  std::string err;
  EXPECT_EQ(run_cli("plot " + kTmp + "/no-such-run.h5", &err), 2);
  EXPECT_NE(err.find("no such file"), std::string::npos) << err;
  { std::ofstream(kTmp + "/plain.h5") << "not hdf5"; }
  EXPECT_EQ(run_cli("plot " + kTmp + "/plain.h5", &err), 2);
  EXPECT_NE(err.find("not an HDF5 file"), std::string::npos) << err;
  // gnuplot missing from PATH: a clear message and a failure exit.
  const std::string run = kTmp + "/plot_run.h5";
  if (!fs::exists(run)) write_run();
  const int status = std::system(("env PATH=/nonexistent " + std::string(PDMA_EXE) + " plot " + run + " --out " + kTmp +
                                  "/plots-nognuplot > /dev/null 2> " + kTmp + "/plot_err.txt").c_str());
  std::ifstream in(kTmp + "/plot_err.txt");
  err.assign(std::istreambuf_iterator<char>(in), {});
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1);
  EXPECT_NE(err.find("gnuplot is not on PATH"), std::string::npos) << err;
}
