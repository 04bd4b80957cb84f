// The segment loop, the run file and the summary, end to end on the secondary-control fixture (whose answers are
// analytic: see secondary_plant.hpp), plus the run file's crash behaviour and CSV export.
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>
#include <gtest/gtest.h>

#include "pdma/core/error.hpp"
#include "pdma/simulation/simulation.hpp"
#include "pdma/simulation/summary.hpp"
#include "secondary_plant.hpp"

namespace ps = pdma::simulation;
namespace pp = pdma::pinning;
using ps::testing::SecondaryPlant;

namespace {

const std::string kTmp = [] {
  // One folder per test process: ctest runs the tests of one binary in parallel processes.
  const std::string dir = std::string(PDMA_TEST_TMP) + "/run-" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  return dir;
}();
const std::string kSrc = PDMA_SOURCE_DIR;

// Table I of the paper (../shared/data/table1_droop.csv): mp, nq of DG1..DG10.
Eigen::VectorXd mp10() {
  Eigen::VectorXd v(10);
  v << 5.102e-3, 1.502e-3, 4.506e-3, 2.253e-3, 2.253e-3, 5.102e-3, 1.502e-3, 4.506e-3, 2.253e-3, 2.253e-3;
  return v;
}
Eigen::VectorXd nq10() {
  Eigen::VectorXd v(10);
  v << 0.02, 1.0 / 30, 0.02, 0.05, 0.05, 0.02, 1.0 / 30, 0.02, 0.05, 0.05;
  return v;
}

// Loads at nodes 2..10 (the ones the paper's events scale) plus node 11, p.u.: Table II's P and Q at those nodes
// (../shared/data/table2_loadflow.csv), rounded.
SecondaryPlant make_plant() {
  std::vector<int> nodes{2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  Eigen::VectorXd p(10), q(10);
  p << 0.0989, 0.0898, 0.1181, 0.0598, 0.0592, 0.1981, 0.1979, 0.0592, 0.0593, 0.0442;
  q << 0.0571, 0.0373, 0.0772, 0.0297, 0.0197, 0.0988, 0.0987, 0.0197, 0.0197, 0.0296;
  return SecondaryPlant(mp10(), nq10(), nodes, p, q);
}

pp::Graph graph_a() { return pp::read_graph_file(kSrc + "/cases/comm/paper-ga.json"); }

ps::RunMetadata meta_for(const ps::Scenario& s, const std::string& policy) {
  ps::RunMetadata m;
  m.case_name = "secondary-fixture";
  m.scenario_json = ps::to_json(s).dump();
  m.seed = s.seed;
  m.policy = policy;
  m.n_dg = 10;
  m.node_ids = {2, 3, 4, 5, 6, 7, 8, 9, 10, 11};
  m.mp = mp10();
  m.nq = nq10();
  return m;
}

ps::Scenario scenario_with(const std::string& file, ps::PolicyKind kind) {
  ps::Scenario s = ps::read_scenario_file(kSrc + "/cases/scenarios/" + file);
  s.case_name.clear();
  s.policy.kind = kind;
  s.policy.model.clear();
  if (kind == ps::PolicyKind::fixed) s.policy.set = {0, 1, 5, 8};  // Psi^a
  // Tight tolerances, so that the decay tail (down to 1e-3 of the peak error, ~1e-7 p.u.) is above solver noise.
  s.solver.rtol = 1e-10;
  s.solver.atol = 1e-12;
  return s;
}

// Fit the tail from 10% down to 0.1% of the peak error: the faster modes of Gc (L + C Psi) have died out.
ps::SummarySettings tail_fit() {
  ps::SummarySettings t;
  t.fit_upper = 0.1;
  t.fit_lower = 1e-3;
  return t;
}

ps::SimulationResult run(const ps::Scenario& s, const std::string& out, double until = 0.0) {
  SecondaryPlant plant = make_plant();
  const pp::RateParams params(30.0, 1.0, s.policy.rho_star);
  ps::PolicyEngine engine(ps::make_decider(s.policy, params), params, s.decision_delay);
  ps::RunWriter writer(out, meta_for(s, std::string(ps::to_string(s.policy.kind))));
  return ps::run_simulation(plant, plant.steady_state(), s, graph_a(), engine, writer, ps::integrator_settings(s.solver),
                            until);
}

}  // namespace

TEST(Simulation, Case1OnTheSecondaryLayerMatchesTheMatrixExponential) {
  const ps::Scenario s = scenario_with("case1.json", ps::PolicyKind::exact);
  const std::string path = kTmp + "/sim_case1.h5";
  const ps::SimulationResult r = run(s, path);
  EXPECT_EQ(r.samples, 6501);
  EXPECT_DOUBLE_EQ(r.t_end, 6.5);
  EXPECT_EQ(r.segments, 4);
  EXPECT_EQ(r.stats.reinits, 3);
  const ps::RunData d = ps::read_run(path);
  ASSERT_TRUE(d.complete);
  ASSERT_EQ(d.time.size(), 6501);
  EXPECT_EQ(d.stats.steps, r.stats.steps);
  // Analytic: mp_k P_k = lambda(t) = P_L / sum(1/mp); after each load step omega = omega_ref - dlambda e^{-Gc M t} 1.
  SecondaryPlant plant = make_plant();
  plant.set_communication(graph_a());
  plant.set_pinning({1, 1, 0, 0, 0, 1, 0, 0, 1, 0});  // Psi^a = {DG1, DG2, DG6, DG9}, as exact decides
  const Eigen::MatrixXd M = plant.M();
  const double inv_sum = 1.0 / mp10().cwiseInverse().sum();
  const double p_nodes = 0.0989 + 0.0898 + 0.1181 + 0.0598 + 0.0592 + 0.1981 + 0.1979 + 0.0592 + 0.0593;
  const double p_total = p_nodes + 0.0442;
  auto lambda = [&](double mult) { return (p_total - p_nodes + mult * p_nodes) * inv_sum; };
  // Superpose the three steps (the system is linear): e(t) = sum_k -(dlambda_k) exp(-Gc M (t - t_k)) 1.
  const double tk[3] = {0.5, 2.5, 4.5};
  const double dl[3] = {lambda(0.5) - lambda(1.0), lambda(2.0) - lambda(0.5), lambda(1.0) - lambda(2.0)};
  double worst = 0.0;
  for (Eigen::Index i = 0; i < d.time.size(); i += 37) {
    Eigen::VectorXd e = Eigen::VectorXd::Zero(10);
    for (int k = 0; k < 3; ++k)
      if (d.time[i] > tk[k] + 1e-12)
        e -= dl[k] * ((-30.0 * (d.time[i] - tk[k])) * M).exp() * Eigen::VectorXd::Ones(10);
    worst = std::max(worst, (d.omega.row(i).transpose() - (Eigen::VectorXd::Ones(10) + e)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-8) << "largest deviation of omega from the analytic solution";
  // Pinning and rate in force: Psi^a throughout, rate 10.7657 (../shared/data/README.md).
  for (Eigen::Index i = 0; i < d.time.size(); i += 500) {
    EXPECT_EQ(d.pinned.row(i).cast<int>().sum(), 4);
    EXPECT_NEAR(d.rate[i], 10.7657, 1e-4);
  }
  ASSERT_EQ(d.decisions.size(), 1u);
  EXPECT_EQ(d.decisions[0].set, (pp::PinSet{0, 1, 5, 8}));
  ASSERT_EQ(d.graphs.size(), 1u);
  EXPECT_EQ(d.graphs[0], graph_a());

  // Summary: settles within the band, decay rate = Gc lambda_min, sharing equal.
  const ps::RunSummary sum = ps::summarize(d, tail_fit());
  ASSERT_EQ(sum.events.size(), 3u);
  const double rate = 30.0 * Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M).eigenvalues().minCoeff();
  for (const auto& ev : sum.events) {
    ASSERT_TRUE(ev.settling_omega.has_value()) << ev.time;
    EXPECT_LT(*ev.settling_omega, 1.5);
    EXPECT_TRUE(ev.sharing_after_settling);
    EXPECT_LT(ev.sharing_spread_rel, 1e-6);
    EXPECT_NEAR(ev.rate_in_force, rate, 1e-9);
    ASSERT_TRUE(ev.decay_omega.ok);
    EXPECT_NEAR(ev.decay_omega.rate, rate, 0.03 * rate) << "measured decay after t = " << ev.time;
  }
  // The first event lowers the load: frequency rises (peak), the second raises it: a nadir below 1.
  EXPECT_GT(sum.events[0].omega_peak, 1.0 + 1e-4);
  EXPECT_LT(sum.events[1].omega_nadir, 1.0 - 1e-4);
  EXPECT_NEAR(sum.events[1].omega_nadir, 1.0 - (lambda(2.0) - lambda(0.5)), 1e-6);  // the jump at the step
  const nlohmann::json j = ps::to_json(sum);
  EXPECT_EQ(j["events"].size(), 3u);
  EXPECT_TRUE(j["events"][0]["settling_time_omega"].is_number());
}

TEST(Simulation, Case2FixedRecoversSlowerThanExactRepinning) {
  const std::string pf = kTmp + "/sim_case2_fixed.h5", pe = kTmp + "/sim_case2_exact.h5";
  run(scenario_with("case2.json", ps::PolicyKind::fixed), pf);
  run(scenario_with("case2.json", ps::PolicyKind::exact), pe);
  const ps::RunData f = ps::read_run(pf), e = ps::read_run(pe);
  const ps::RunSummary sf = ps::summarize(f, tail_fit()), se = ps::summarize(e, tail_fit());
  ASSERT_EQ(sf.events.size(), 5u);
  ASSERT_EQ(se.events.size(), 5u);
  // After the first disruption (t = 1.5 s) the fixed set Psi^a is infeasible: rate 8.4387 < rho* = 10.
  EXPECT_NEAR(sf.events[2].rate_in_force, 8.4387, 1e-4);
  // exact re-pins (after the 0.02 s delay) to Psi^b, then Psi^c (../shared/data/README.md).
  EXPECT_NEAR(se.events[2].rate_in_force, 12.2270, 1e-4);
  EXPECT_NEAR(se.events[4].rate_in_force, 11.3895, 1e-4);
  EXPECT_NEAR(se.events[1].rate_min, 8.4387, 1e-4);  // the old set on G^b during the decision delay
  ASSERT_EQ(e.decisions.size(), 3u);
  EXPECT_EQ(e.decisions[1].set, (pp::PinSet{1, 5, 6, 7, 9}));
  EXPECT_EQ(e.decisions[2].set, (pp::PinSet{2, 3, 5, 8, 9}));
  EXPECT_DOUBLE_EQ(e.decisions[1].effective_time, 1.52);
  EXPECT_EQ(e.graphs.size(), 3u);
  // The load steps at 2.5 s and 4.5 s: slower decay and later settling with the fixed set.
  for (int k : {2, 4}) {
    ASSERT_TRUE(sf.events[k].decay_omega.ok && se.events[k].decay_omega.ok);
    EXPECT_LT(sf.events[k].decay_omega.rate, 0.85 * se.events[k].decay_omega.rate);
    EXPECT_NEAR(sf.events[k].decay_omega.rate, sf.events[k].rate_in_force, 0.03 * sf.events[k].rate_in_force);
    EXPECT_NEAR(se.events[k].decay_omega.rate, se.events[k].rate_in_force, 0.03 * se.events[k].rate_in_force);
    ASSERT_TRUE(sf.events[k].settling_omega && se.events[k].settling_omega);
    EXPECT_GT(*sf.events[k].settling_omega, *se.events[k].settling_omega);
  }
  // The pinning set in force over time switches at 1.52 s.
  const auto i = static_cast<Eigen::Index>(1.51 / 0.001 + 0.5), j = static_cast<Eigen::Index>(1.53 / 0.001 + 0.5);
  EXPECT_EQ(e.pinned.row(i).cast<int>().sum(), 4);
  EXPECT_EQ(e.pinned.row(j).cast<int>().sum(), 5);
  EXPECT_NEAR(e.rate[i], 8.4387, 1e-4);
}

TEST(Simulation, SolverFailureKeepsTheResultsSoFar) {
  class Failing final : public ps::Plant {
   public:
    SecondaryPlant inner = make_plant();
    int size() const override { return inner.size(); }
    std::vector<std::string> state_names() const override { return inner.state_names(); }
    int n_dg() const override { return 10; }
    void apply_load_change(const ps::Event& e) override { inner.apply_load_change(e); }
    void set_communication(const pp::Graph& g) override { inner.set_communication(g); }
    void set_pinning(const std::vector<std::uint8_t>& p) override { inner.set_pinning(p); }
    void disconnect_dg(int k) override { inner.disconnect_dg(k); }
    void outputs(double t, ps::ConstVectorMap x, ps::PlantOutputs& o) override { inner.outputs(t, x, o); }
    void rhs(double t, ps::ConstVectorMap x, ps::VectorMap dx) override {
      if (t > 3.0) throw std::runtime_error("inverter model left its domain");
      inner.rhs(t, x, dx);
    }
    void jacobian(double t, ps::ConstVectorMap x, ps::MatrixMap J) override { inner.jacobian(t, x, J); }
  };
  Failing plant;
  ps::Scenario s = scenario_with("case1.json", ps::PolicyKind::exact);
  s.case_name.clear();
  const std::string path = kTmp + "/sim_fail.h5";
  const pp::RateParams params(30.0, 1.0, 10.0);
  ps::PolicyEngine engine(ps::make_decider(s.policy, params), params, 0.0);
  {
    ps::RunWriter writer(path, meta_for(s, "exact"));
    try {
      ps::run_simulation(plant, plant.inner.steady_state(), s, graph_a(), engine, writer, ps::integrator_settings(s.solver));
      FAIL() << "expected a SolverError";
    } catch (const ps::SolverError& e) {
      EXPECT_NE(std::string(e.what()).find("inverter model left its domain"), std::string::npos);
      EXPECT_GT(e.time(), 2.5);  // the last successful step before the model threw (t > 3 s)
      EXPECT_LE(e.time(), 3.0);
    }
  }
  const ps::RunData d = ps::read_run(path);
  EXPECT_FALSE(d.complete);
  EXPECT_NE(d.error.find("t = "), std::string::npos) << d.error;
  ASSERT_GT(d.time.size(), 2500);
  EXPECT_LE(d.time[d.time.size() - 1], 3.0);
  EXPECT_GT(d.stats.steps, 0);
}

TEST(RunFile, KilledRunIsReadableUpToItsLastFlush) {
  const std::string path = kTmp + "/killed.h5";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ps::Scenario s = scenario_with("case1.json", ps::PolicyKind::fixed);
    class Killer final : public ps::Plant {
     public:
      SecondaryPlant inner = make_plant();
      int size() const override { return inner.size(); }
      std::vector<std::string> state_names() const override { return inner.state_names(); }
      int n_dg() const override { return 10; }
      void apply_load_change(const ps::Event& e) override { inner.apply_load_change(e); }
      void set_communication(const pp::Graph& g) override { inner.set_communication(g); }
      void set_pinning(const std::vector<std::uint8_t>& p) override { inner.set_pinning(p); }
      void disconnect_dg(int k) override { inner.disconnect_dg(k); }
      void outputs(double t, ps::ConstVectorMap x, ps::PlantOutputs& o) override {
        if (t > 3.0) std::raise(SIGKILL);  // killed in the middle of the third segment
        inner.outputs(t, x, o);
      }
      void rhs(double t, ps::ConstVectorMap x, ps::VectorMap dx) override { inner.rhs(t, x, dx); }
      void jacobian(double t, ps::ConstVectorMap x, ps::MatrixMap J) override { inner.jacobian(t, x, J); }
    };
    Killer plant;
    const pp::RateParams params(30.0, 1.0, 10.0);
    ps::PolicyEngine engine(ps::make_decider(s.policy, params), params, 0.0);
    ps::RunWriter writer(path, meta_for(s, "fixed"));
    ps::run_simulation(plant, plant.inner.steady_state(), s, graph_a(), engine, writer, ps::integrator_settings(s.solver));
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the child was meant to be killed";
  const ps::RunData d = ps::read_run(path);
  EXPECT_FALSE(d.complete);
  // Flushed at every segment end and every 0.1 s of simulated time (RunControl::flush_interval): killed at
  // t > 3.0 s, the file holds samples 0 .. t_last with 2.9 <= t_last <= 3.0, all series equally long.
  ASSERT_GE(d.time.size(), 2901);
  ASSERT_LE(d.time.size(), 3001);
  EXPECT_GE(d.time[d.time.size() - 1], 2.9 - 1e-9);
  EXPECT_EQ(d.omega.rows(), d.time.size());
  EXPECT_EQ(d.status, "running");
  const ps::StateSnapshot st = ps::read_state(path);  // the state of the last flush
  EXPECT_NEAR(st.time, d.time[d.time.size() - 1], 1e-12);
  EXPECT_EQ(d.decisions.size(), 1u);
  EXPECT_NO_THROW(ps::summarize(d));
}

TEST(RunFile, CsvExportAndBadFiles) {
  const std::string h5 = kTmp + "/sim_csv.h5", csv = kTmp + "/sim_csv.csv";
  run(scenario_with("case1.json", ps::PolicyKind::exact), h5, 1.0);  // --until 1
  const ps::RunData d = ps::read_run(h5);
  ASSERT_EQ(d.time.size(), 1001);
  EXPECT_TRUE(d.complete);
  ps::write_run_csv(d, csv);
  std::ifstream in(csv);
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("time,omega_DG1,omega_DG2", 0), 0u);
  EXPECT_NE(header.find(",V_node11,rate,lambda_min,pinned_DG1"), std::string::npos);
  int rows = 0;
  std::string last;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 1001);
  EXPECT_EQ(last.rfind("1,", 0), 0u);
  // Not a run file / no file: clear errors.
  EXPECT_THROW(ps::read_run(kTmp + "/does-not-exist.h5"), pdma::InputError);
  { std::ofstream(kTmp + "/not-hdf5.h5") << "hello"; }
  try {
    ps::read_run(kTmp + "/not-hdf5.h5");
    FAIL();
  } catch (const pdma::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not an HDF5 file"), std::string::npos);
  }
}
