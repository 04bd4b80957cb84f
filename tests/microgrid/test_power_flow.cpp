// Power flow: a hand-solvable one-DG case, the paper's Table II node by node, the analytic Jacobian against
// finite differences, and non-convergence reported as data.
#include <gtest/gtest.h>

#include <complex>
#include <fstream>
#include <numbers>
#include <sstream>

#include "helpers.hpp"
#include "pdma/microgrid/power_flow.hpp"

using namespace pdma::microgrid;
using cd = std::complex<double>;

namespace {
constexpr double kDeg = 180.0 / std::numbers::pi;
const double R1 = 0.02, X1 = 0.05, R2 = 1.6, X2 = 0.9, RN = 500.0;

/// The one-DG circuit solved by hand: DG bus voltage V1, frequency w -> S_G, V2.
void solve_circuit(cd V1, double w, cd& SG, cd& V2) {
  const cd y1 = 1.0 / cd(R1, w * X1), y2 = 1.0 / cd(R2, w * X2) + 1.0 / RN;
  V2 = V1 * y1 / (y1 + y2);
  SG = V1 * std::conj(y1 * (V1 - V2)) + std::norm(V1) / RN;
}
}  // namespace

TEST(MicrogridPowerFlow, OneDgSecondaryByHand) {
  const Case c = parse_case(mgtest::one_dg_case(R1, X1, R2, X2, RN), "one-dg");
  const PowerFlowResult r = solve_power_flow(c, {PowerFlowMode::Secondary});
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LE(r.residual, 1e-10);
  cd SG, V2;
  solve_circuit(1.0, 1.0, SG, V2);
  EXPECT_NEAR(r.omega, 1.0, 1e-15);
  EXPECT_NEAR(r.V(0), 1.0, 1e-15);
  EXPECT_NEAR(r.V(1), std::abs(V2), 1e-10);
  EXPECT_NEAR(r.theta(1), std::arg(V2), 1e-10);
  EXPECT_NEAR(r.dg[0].P_G, SG.real(), 1e-10);
  EXPECT_NEAR(r.dg[0].Q_G, SG.imag(), 1e-10);
  EXPECT_NEAR(r.dg[0].omega_nl, 1.0 + 0.003 * SG.real(), 1e-12);  // (12)
  EXPECT_NEAR(r.dg[0].V_nl, 1.0 + 0.03 * SG.imag(), 1e-12);
  const double z2 = R2 * R2 + X2 * X2;
  EXPECT_NEAR(r.P(1), std::norm(V2) * R2 / z2, 1e-10);  // load positive
  EXPECT_NEAR(r.Q(1), std::norm(V2) * X2 / z2, 1e-10);
  EXPECT_NEAR(r.P(0), -SG.real(), 1e-10);               // generation negative
  // Balance: generation = load + line losses + rN dissipation.
  EXPECT_NEAR(r.P_generation, r.P_demand + r.P_loss_lines + r.P_loss_shunt, 1e-10);
}

TEST(MicrogridPowerFlow, OneDgPrimaryByHand) {
  const Case c = parse_case(mgtest::one_dg_case(R1, X1, R2, X2, RN), "one-dg");
  const PowerFlowResult r = solve_power_flow(c, {PowerFlowMode::Primary});
  ASSERT_TRUE(r.converged) << r.message;
  // The circuit at the solved frequency and DG voltage must give the droop outputs (12).
  cd SG, V2;
  solve_circuit(r.voltage(0), r.omega, SG, V2);
  EXPECT_NEAR(SG.real(), (1.0 - r.omega) / 0.003, 1e-9);
  EXPECT_NEAR(SG.imag(), (1.02 - r.V(0)) / 0.03, 1e-9);
  EXPECT_NEAR(r.V(1), std::abs(V2), 1e-10);
  EXPECT_LT(r.omega, 1.0);  // a loaded droop grid runs below its no-load frequency
  EXPECT_NEAR(r.dg[0].P_G, SG.real(), 1e-9);
}

namespace {
struct TableRow {
  int node;
  double V, theta, P, Q, Vnl;
  bool has_pq, has_vnl;
};
std::vector<TableRow> read_table2() {
  std::ifstream in(std::string(PDMA_SOURCE_DIR) + "/tests/data/microgrid/table2_loadflow.csv");
  EXPECT_TRUE(in.good());
  std::vector<TableRow> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    while (f.size() < 6) f.emplace_back();
    TableRow r{};
    r.node = std::stoi(f[0]);
    r.V = std::stod(f[1]);
    r.theta = std::stod(f[2]);
    r.has_pq = !f[3].empty();
    if (r.has_pq) {
      r.P = std::stod(f[3]);
      r.Q = std::stod(f[4]);
    }
    r.has_vnl = !f[5].empty();
    if (r.has_vnl) r.Vnl = std::stod(f[5]);
    rows.push_back(r);
  }
  return rows;
}
}  // namespace

TEST(MicrogridPowerFlow, Mg38ReproducesTableTwoNodeByNode) {
  // Tolerances of data/mg38/README.md: |dV| <= 1e-4, |dtheta| <= 0.01 deg, |dQ_G| <= 5e-4, |dV_nl| <= 1e-4,
  // omega_nl = 1.000763 +- 2e-6. P is printed to 4 decimals; held to 2e-4.
  const Case c = load_case(mgtest::case_path("mg38"));
  const PowerFlowResult r = solve_power_flow(c, {PowerFlowMode::Secondary});
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LE(r.iterations, 10);
  const auto rows = read_table2();
  ASSERT_EQ(rows.size(), 38u);
  for (const TableRow& t : rows) {
    const int b = c.bus_index(t.node);
    ASSERT_GE(b, 0);
    SCOPED_TRACE("node " + std::to_string(t.node));
    EXPECT_NEAR(r.V(b), t.V, 1e-4);
    EXPECT_NEAR(r.theta(b) * kDeg, t.theta, 0.01);
    if (t.has_pq) {
      EXPECT_NEAR(r.P(b), t.P, 2e-4);
      EXPECT_NEAR(r.Q(b), t.Q, 5e-4);
    }
    const int k = c.dg_at_bus(b);
    EXPECT_EQ(k >= 0, t.has_vnl);
    if (k >= 0) {
      EXPECT_NEAR(r.dg[static_cast<std::size_t>(k)].V_nl, t.Vnl, 1e-4);
      EXPECT_NEAR(-r.dg[static_cast<std::size_t>(k)].Q_G, t.Q, 5e-4);
      EXPECT_NEAR(r.dg[static_cast<std::size_t>(k)].omega_nl, 1.000763, 2e-6);
    }
  }
  // Power sharing (17): mp P_G equal for every DG.
  for (const DgFlow& d : r.dg)
    EXPECT_NEAR(c.dgs[static_cast<std::size_t>(c.dg_at_bus(d.bus))].mp * d.P_G, r.dg[0].omega_nl - 1.0, 1e-12);
  // Totals quoted in data/README.md: generation 3.0060, load 2.9318, losses 0.0742 (rounded).
  EXPECT_NEAR(r.P_generation, 3.0060, 1e-3);
  EXPECT_NEAR(r.P_demand, 2.9318, 1e-3);
  EXPECT_NEAR(r.P_generation - r.P_demand, 0.0742, 1e-3);
}

TEST(MicrogridPowerFlow, PrimaryWithSecondarySetPointsReproducesSecondary) {
  // Droop set points equal to the secondary solution's omega_nl, V_nl must give back the same steady state.
  Case c = load_case(mgtest::case_path("mg38"));
  const PowerFlowResult s = solve_power_flow(c, {PowerFlowMode::Secondary});
  ASSERT_TRUE(s.converged);
  for (std::size_t k = 0; k < c.dgs.size(); ++k) {
    c.dgs[k].omega_nl = s.dg[k].omega_nl;
    c.dgs[k].V_nl = s.dg[k].V_nl;
  }
  const PowerFlowResult p = solve_power_flow(c, {PowerFlowMode::Primary});
  ASSERT_TRUE(p.converged) << p.message;
  EXPECT_NEAR(p.omega, 1.0, 1e-9);
  EXPECT_LE((p.V - s.V).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LE((p.theta - s.theta).cwiseAbs().maxCoeff(), 1e-9);
}

namespace {
void check_jacobian(const Case& c, PowerFlowMode mode) {
  PowerFlowProblem prob(c, mode);
  Eigen::VectorXd w = prob.flat_start();
  // A generic point away from the flat start (the Jacobian is exercised where all terms are non-trivial).
  for (int i = 0; i < w.size(); ++i) w(i) += 0.01 * std::sin(1.3 * i + 0.4);
  Eigen::MatrixXd J;
  prob.jacobian(w, J);
  Eigen::VectorXd fp, fm;
  double worst = 0.0;
  for (int j = 0; j < w.size(); ++j) {
    const double h = 1e-6;
    Eigen::VectorXd wp = w, wm = w;
    wp(j) += h;
    wm(j) -= h;
    prob.mismatch(wp, fp);
    prob.mismatch(wm, fm);
    const Eigen::VectorXd col = (fp - fm) / (2 * h);
    worst = std::max(worst, (col - J.col(j)).cwiseAbs().maxCoeff() / std::max(1.0, J.col(j).cwiseAbs().maxCoeff()));
  }
  EXPECT_LT(worst, 1e-6) << c.name << " " << to_string(mode);
}
}  // namespace

TEST(MicrogridPowerFlow, JacobianMatchesFiniteDifferences) {
  for (const char* name : {"mg38", "mg38-5dg", "dg4"}) {
    const Case c = load_case(mgtest::case_path(name));
    check_jacobian(c, PowerFlowMode::Secondary);
    check_jacobian(c, PowerFlowMode::Primary);
  }
}

TEST(MicrogridPowerFlow, AllShippedCasesConvergeInBothModes) {
  for (const char* name : {"mg38", "mg38-5dg", "dg4"})
    for (PowerFlowMode m : {PowerFlowMode::Secondary, PowerFlowMode::Primary}) {
      const PowerFlowResult r = solve_power_flow(load_case(mgtest::case_path(name)), {m});
      EXPECT_TRUE(r.converged) << name << " " << to_string(m) << ": " << r.message;
      EXPECT_LE(r.residual, 1e-10);
      EXPECT_NEAR(r.P_generation, r.P_demand + r.P_loss_lines + r.P_loss_shunt, 1e-9) << name;
    }
}

TEST(MicrogridPowerFlow, NonConvergenceIsData) {
  const Case c = load_case(mgtest::case_path("mg38"));
  PowerFlowOptions o;
  o.max_iterations = 1;
  const PowerFlowResult r = solve_power_flow(c, o);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_NE(r.message.find("iteration cap"), std::string::npos) << r.message;
  // A load far beyond what the network can carry: no solution, no exception.
  Case heavy = c;
  for (Load& l : heavy.loads) {
    l.P0 *= 200.0;
    l.Q0 *= 200.0;
  }
  const PowerFlowResult h = solve_power_flow(heavy, {});
  EXPECT_FALSE(h.converged);
  EXPECT_FALSE(h.message.empty());
  PowerFlowOptions bad;
  bad.tolerance = 0.0;
  EXPECT_THROW((void)solve_power_flow(c, bad), std::invalid_argument);
}
