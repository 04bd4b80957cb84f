// simulate() and `pdma simulate` on small inputs: cases/dg4.json from the zero state settling to its primary power
// flow, the Plant's event semantics, DG disconnection in the model, bad input, solver failure, interruption,
// restart from a stored state and a SIGKILLed run.
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "pdma/core/error.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/microgrid/power_flow.hpp"
#include "pdma/simulation/microgrid_plant.hpp"
#include "pdma/simulation/run_file.hpp"
#include "pdma/simulation/simulate.hpp"

namespace ps = pdma::simulation;
namespace pm = pdma::microgrid;
namespace fs = std::filesystem;

namespace {

const std::string kSrc = PDMA_SOURCE_DIR;
const fs::path kTmp = [] {
  // One folder per test process: ctest runs the tests of one binary in parallel processes.
  const fs::path dir = fs::path(PDMA_TEST_TMP) / ("simulate-" + std::to_string(getpid()));
  fs::create_directories(dir);
  return dir;
}();

fs::path write_file(const std::string& name, const std::string& text) {
  const fs::path p = kTmp / name;
  std::ofstream(p) << text;
  return p;
}

// A small scenario on dg4 (4 DGs; node ids 1..n as in cases/dg4.json).
std::string dg4_scenario(const std::string& events, double duration = 0.3, const std::string& extra = "") {
  return R"({"format": "pdma-scenario", "version": 1, "name": "t", "case": "dg4", "duration": )" +
         std::to_string(duration) + R"(, "output_step": 0.001, "policy": {"kind": "exact", "rho_star": 1.0})" + extra +
         R"(, "events": [)" + events + "]}";
}

ps::SimulateOptions dg4_options(const std::string& name) {
  ps::SimulateOptions o;
  o.case_path = kSrc + "/cases/dg4.json";
  o.out = kTmp / (name + ".h5");
  return o;
}

}  // namespace

TEST(Simulate, Dg4FromZeroSettlesToItsPrimarySteadyState) {
  ps::SimulateOptions o = dg4_options("dg4-zero");
  o.start = ps::StartKind::zero;
  o.mode = pm::ControlMode::Primary;
  o.until = 1.0;
  const ps::SimulateReport r = ps::simulate(o);
  ASSERT_TRUE(r.complete);
  const ps::RunData d = ps::read_run(o.out);
  EXPECT_EQ(d.status, "complete");
  EXPECT_EQ(d.meta.control_mode, "primary");
  EXPECT_EQ(d.meta.start, "zero");
  EXPECT_DOUBLE_EQ(d.time(d.time.size() - 1), 1.0);
  // The independent expectation: the steady state of the same case found by Newton on f(x) = 0 (seeded by the
  // primary-mode power flow), not by integrating.
  const pm::Case c = pm::load_case(o.case_path);
  const pm::OperatingPoint op = pm::operating_point(c, pm::ControlMode::Primary);
  ASSERT_TRUE(op.ok()) << op.equilibrium.message;
  const pm::DgOutputs ss = op.model->outputs(op.equilibrium.x);
  // Tolerances: the slowest primary-mode eigenvalue of dg4 has real part -7.28 1/s (docs/microgrid.md), so at
  // t = 1 s about e^-7.28 = 0.07 % of the initial deviation remains: P, Q within 1 %, omega within 5e-5 p.u.; and the
  // error shrinks at least 5x between 0.5 s and 1 s (it is converging to this steady state, not another).
  const Eigen::Index last = d.time.size() - 1, half = 500;
  ASSERT_NEAR(d.time(half), 0.5, 1e-12);
  for (int k = 0; k < c.n_dgs(); ++k) {
    EXPECT_NEAR(d.omega(last, k), ss.omega(k), 5e-5) << "DG" << k + 1;
    EXPECT_NEAR(d.v(last, k), ss.V(k), 1e-3) << "DG" << k + 1;
    EXPECT_NEAR(d.p(last, k), ss.P(k), 1e-2 * std::abs(ss.P(k))) << "DG" << k + 1;
    EXPECT_NEAR(d.q(last, k), ss.Q(k), 1e-2 * std::max(0.1, std::abs(ss.Q(k)))) << "DG" << k + 1;
    EXPECT_LT(std::abs(d.p(last, k) - ss.P(k)), 0.2 * std::abs(d.p(half, k) - ss.P(k))) << "DG" << k + 1;
  }
  // Really from zero: the first sample has no power.
  EXPECT_NEAR(d.p.row(0).cwiseAbs().maxCoeff(), 0.0, 1e-12);
}

TEST(Simulate, RunFileCarriesStateAndRestartContinuesFromIt) {
  ps::SimulateOptions o = dg4_options("dg4-a");
  o.until = 0.2;
  const ps::SimulateReport a = ps::simulate(o);
  ASSERT_TRUE(a.complete);
  const ps::StateSnapshot st = ps::read_state(o.out);
  EXPECT_DOUBLE_EQ(st.time, 0.2);
  // From that state, the steady state holds (it started at the power-flow steady state).
  ps::SimulateOptions b = dg4_options("dg4-b");
  b.start = ps::StartKind::state_file;
  b.state_file = o.out;
  b.until = 0.1;
  const ps::SimulateReport rb = ps::simulate(b);
  const ps::RunData db = ps::read_run(b.out);
  const ps::RunData da = ps::read_run(o.out);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(db.p(0, k), da.p(da.time.size() - 1, k), 1e-12);
  EXPECT_NE(db.meta.start.find("file:"), std::string::npos);
  // Summary JSON next to the run file.
  std::ifstream js(rb.summary_path);
  ASSERT_TRUE(js.good());
  const nlohmann::json j = nlohmann::json::parse(js);
  EXPECT_EQ(j.at("status"), "complete");
}

TEST(Simulate, StopFlagInterruptsAtTheNextStepAndKeepsTheFile) {
  std::atomic<bool> stop{true};
  ps::SimulateOptions o = dg4_options("dg4-stop");
  o.until = 0.3;
  o.stop = &stop;
  const ps::SimulateReport r = ps::simulate(o);
  EXPECT_TRUE(r.interrupted);
  EXPECT_FALSE(r.complete);
  const ps::RunData d = ps::read_run(o.out);
  EXPECT_FALSE(d.complete);
  EXPECT_EQ(d.status, "interrupted");
  EXPECT_LT(d.time(d.time.size() - 1), 0.3);
  EXPECT_GE(d.time.size(), 2);
  const ps::StateSnapshot st = ps::read_state(o.out);
  EXPECT_NEAR(st.time, d.time(d.time.size() - 1), 1e-12);
}

TEST(Simulate, SolverFailureNamesTimeAndStatesAndKeepsResults) {
  ps::SimulateOptions o = dg4_options("dg4-fail");
  o.start = ps::StartKind::zero;
  o.mode = pm::ControlMode::Primary;
  o.until = 0.5;
  o.max_steps = 3;  // far too few steps between two output times from the zero state
  try {
    ps::simulate(o);
    FAIL() << "expected a solver failure";
  } catch (const ps::SolverError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("t = "), std::string::npos) << msg;
    EXPECT_NE(msg.find("DG"), std::string::npos) << msg;  // a worst state is named
    EXPECT_FALSE(e.worst_states().empty());
    EXPECT_GE(e.time(), 0.0);
  }
  const ps::RunData d = ps::read_run(o.out);
  EXPECT_FALSE(d.complete);
  EXPECT_EQ(d.status, "failed");
  EXPECT_FALSE(d.error.empty());
  EXPECT_GE(d.time.size(), 1);
  EXPECT_TRUE(fs::exists(ps::sibling_path(o.out, ".summary.json")));
}

TEST(Simulate, BadInputIsAnInputErrorNamingTheField) {
  auto expect_error = [](const std::string& scenario, const std::string& needle) {
    ps::SimulateOptions o = dg4_options("dg4-bad");
    o.scenario_path = write_file("bad-scenario.json", scenario);
    try {
      ps::simulate(o);
      ADD_FAILURE() << "no error for " << scenario;
    } catch (const pdma::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(dg4_scenario(R"({"time": 0.1, "kind": "load", "nodes": [99], "multiplier": 2})"), "events[0].nodes");
  expect_error(dg4_scenario(R"({"time": 0.1, "kind": "link_failure", "links": [[1, 9]]})"), "events[0].links");
  expect_error(dg4_scenario(R"({"time": 0.2, "kind": "load", "nodes": [1], "multiplier": 2},
                               {"time": 0.1, "kind": "load", "nodes": [1], "multiplier": 2})"),
               "events[1]");
  {
    std::string s = dg4_scenario("");
    s.replace(s.find("\"dg4\""), 5, "\"mg38\"");
    expect_error(s, "mg38");
  }
  // Options.
  ps::SimulateOptions o = dg4_options("dg4-opt");
  o.until = -1.0;
  EXPECT_THROW(ps::simulate(o), pdma::InputError);
  o = dg4_options("dg4-opt");
  o.start = ps::StartKind::state_file;
  o.state_file = write_file("not-hdf5.h5", "plain text");
  EXPECT_THROW(ps::simulate(o), pdma::InputError);
  o = dg4_options("dg4-opt");
  o.policy = ps::PolicyKind::dnn;
  o.model_path = kSrc + "/models/n10-ws-k4.json";  // N = 10, dg4 has 4 DGs
  EXPECT_THROW(ps::simulate(o), pdma::InputError);
  o = dg4_options("dg4-opt");
  o.case_path = kTmp / "no-such-case.json";
  EXPECT_THROW(ps::simulate(o), pdma::InputError);
}

TEST(MicrogridPlant, LoadEventsSetTheImpedanceTheyDescribe) {
  const pm::Case c = pm::load_case(kSrc + "/cases/dg4.json");
  pm::OperatingPoint op = pm::operating_point(c, pm::ControlMode::Primary);
  ASSERT_TRUE(op.ok());
  const double r0 = op.model->case_data().loads[0].r, x0 = op.model->case_data().loads[0].x;
  ps::MicrogridPlant plant(std::move(*op.model));
  const int node = c.buses[c.loads[0].bus].id;
  ps::Event e;
  e.kind = ps::EventKind::load_change;
  e.nodes = {node};
  e.multiplier = 0.5;
  plant.apply_load_change(e);
  EXPECT_NEAR(plant.model().case_data().loads[0].r, 2.0 * r0, 1e-14);
  EXPECT_NEAR(plant.model().case_data().loads[0].x, 2.0 * x0, 1e-14);
  // New P and Q at V0 = 1 p.u.: S = V0^2 / conj(Z).
  e.multiplier.reset();
  e.p = {0.3};
  e.q = {0.1};
  plant.apply_load_change(e);
  const double r = plant.model().case_data().loads[0].r, x = plant.model().case_data().loads[0].x;
  EXPECT_NEAR(r / (r * r + x * x), 0.3, 1e-12);
  EXPECT_NEAR(x / (r * r + x * x), 0.1, 1e-12);
  e.q = {0.0};  // not an RL load
  EXPECT_THROW(plant.apply_load_change(e), pdma::InputError);
}

TEST(MicrogridModel, DisconnectedDgInjectsNothingAndIsHeld) {
  const pm::Case c = pm::load_case(kSrc + "/cases/dg4.json");
  pm::OperatingPoint op = pm::operating_point(c, pm::ControlMode::Secondary);
  ASSERT_TRUE(op.ok());
  pm::Model& m = *op.model;
  const Eigen::VectorXd x = op.equilibrium.x;
  const int k = 1;
  const Eigen::MatrixXd vb_before = m.bus_voltages(x);
  m.set_dg_connected(k, false);
  EXPECT_FALSE(m.dg_connected(k));
  Eigen::VectorXd f(m.size());
  m.rhs(0.0, x, f);
  for (int s = 0; s < pm::kDgStates; ++s) EXPECT_EQ(f(m.dg_state(k, static_cast<pm::DgState>(s))), 0.0);
  EXPECT_EQ(f(m.omega_nl_state(k)), 0.0);
  EXPECT_EQ(f(m.V_nl_state(k)), 0.0);
  // Its bus loses the DG's current: by eq. (8) the node voltage changes by rN times that current.
  const Eigen::MatrixXd vb_after = m.bus_voltages(x);
  EXPECT_GT((vb_after - vb_before).norm(), 1e-3);
  // The Jacobian still matches finite differences.
  Eigen::MatrixXd J(m.size(), m.size()), Jfd(m.size(), m.size());
  m.jacobian(0.0, x, J);
  for (int j = 0; j < m.size(); ++j) {
    Eigen::VectorXd xp = x, xm = x, fp(m.size()), fm(m.size());
    const double h = 1e-6 * std::max(1.0, std::abs(x(j)));
    xp(j) += h;
    xm(j) -= h;
    m.rhs(0.0, xp, fp);
    m.rhs(0.0, xm, fm);
    Jfd.col(j) = (fp - fm) / (2 * h);
  }
  EXPECT_LE((J - Jfd).cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, J.cwiseAbs().maxCoeff()));
  EXPECT_THROW(m.set_dg_connected(7, false), std::invalid_argument);
}

TEST(Simulate, DgDisconnectionEventRunsAndTheRestSettles) {
  ps::SimulateOptions o = dg4_options("dg4-trip");
  o.mode = pm::ControlMode::Secondary;  // dg4's own default is primary
  o.scenario_path = write_file("dg4-trip.json",
                               dg4_scenario(R"({"time": 0.1, "kind": "dg_disconnection", "dg": 4})", 1.6));
  const ps::SimulateReport r = ps::simulate(o);
  ASSERT_TRUE(r.complete);
  const ps::RunData d = ps::read_run(o.out);
  ASSERT_EQ(d.graph_active.size(), 2u);
  EXPECT_FALSE(d.graph_active[1][3]);
  const Eigen::Index last = d.time.size() - 1;
  // DG4 is held (its filtered power frozen), the others take its load and return to omega_ref.
  EXPECT_NEAR(d.p(last, 3), d.p(100, 3), 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.omega(last, k), 1.0, 1e-4);
  for (int k = 0; k < 3; ++k) EXPECT_GT(d.p(last, k), d.p(0, k));
  for (int i : d.decisions.back().set) EXPECT_NE(i, 3);
}

// ---- the command ---------------------------------------------------------------------------------------------
namespace {
int run_cli(const std::string& args) {
  const std::string cmd = std::string(PDMA_EXE) + " " + args + " > " + (kTmp / "cli.out").string() + " 2>&1";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
}  // namespace

TEST(SimulateCli, ExitCodesAndOutputs) {
  const std::string c = kSrc + "/cases/dg4.json";
  const fs::path out = kTmp / "cli-run.h5";
  EXPECT_EQ(run_cli("simulate --case " + c + " --out " + out.string() + " --until 0.05 --csv -q"), 0);
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(ps::sibling_path(out, ".summary.json")));
  EXPECT_TRUE(fs::exists(ps::sibling_path(out, ".csv")));
  EXPECT_EQ(ps::read_run(out).status, "complete");
  EXPECT_EQ(run_cli("simulate --case " + c + " --out " + out.string() + " --policy nonsense"), 2);
  EXPECT_EQ(run_cli("simulate --case " + c + " --out " + out.string() + " --from " + (kTmp / "none.h5").string()), 2);
  EXPECT_EQ(run_cli("simulate --case " + kSrc + "/cases/mg38.json --scenario " + kSrc +
                    "/cases/scenarios/case1.json --out " + out.string() + " --until 99"),
            2);
  const fs::path bad = write_file("cli-bad.json", dg4_scenario(R"({"time": 0.1, "kind": "load", "nodes": [99], "multiplier": 2})"));
  EXPECT_EQ(run_cli("simulate --case " + c + " --scenario " + bad.string() + " --out " + out.string()), 2);
}

TEST(SimulateCli, SigtermStopsCleanlyAndSigkillLeavesAReadableIncompleteFile) {
  const std::string c = kSrc + "/cases/dg4.json";
  // A long run kept busy by a 0.1 ms step limit (about 10^4 steps per simulated second).
  const fs::path scen = write_file("cli-long.json", dg4_scenario("", 200.0, R"(, "solver": {"max_step": 0.0001})"));
  for (int sig : {SIGTERM, SIGKILL}) {
    const fs::path out = kTmp / ("cli-sig" + std::to_string(sig) + ".h5");
    fs::remove(out);
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string o = out.string(), s = scen.string();
      execl(PDMA_EXE, PDMA_EXE, "simulate", "--case", c.c_str(), "--scenario", s.c_str(), "--out", o.c_str(), "-q",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    // Wait until the run has flushed samples (HDF5 1.10 locks a file open for writing, so the file is not read
    // while the writer lives: its size tells), then a little longer.
    bool started = false;
    std::error_code ec;
    for (int i = 0; i < 600 && !started; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      started = fs::exists(out, ec) && fs::file_size(out, ec) > 40000;
    }
    ASSERT_TRUE(started);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    kill(pid, sig);
    int st = 0;
    waitpid(pid, &st, 0);
    const ps::RunData d = ps::read_run(out);
    EXPECT_FALSE(d.complete);
    if (sig == SIGTERM) {
      ASSERT_TRUE(WIFEXITED(st));
      EXPECT_EQ(WEXITSTATUS(st), 128 + SIGTERM);
      EXPECT_EQ(d.status, "interrupted");
    } else {
      EXPECT_TRUE(WIFSIGNALED(st));
      EXPECT_EQ(d.status, "running");
    }
    EXPECT_GT(d.time.size(), 200);
    EXPECT_EQ(d.omega.rows(), d.time.size());
  }
}
