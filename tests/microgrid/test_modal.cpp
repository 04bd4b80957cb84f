// Small-signal analysis: every eigenvalue of the shipped cases in the left half-plane, the reference-angle mode
// removed explicitly, eigen-decomposition identities, participation factors, sweeps and the figure.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "helpers.hpp"
#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/report.hpp"

using namespace pdma::microgrid;

namespace {
ModalAnalysis analyse(const OperatingPoint& op) {
  ModalAnalysis ma(*op.model, op.equilibrium.x);
  ma.compute();
  return ma;
}
}  // namespace

TEST(MicrogridModes, ShippedCasesAreSmallSignalStable) {
  // Each case under both control modes with the default (Pogaku) inverter. mg38 under primary control alone is
  // stable with it; with the bus-regulated variant it is not (next test and docs/cases.md).
  const std::pair<const char*, ControlMode> runs[] = {
      {"mg38", ControlMode::Secondary}, {"mg38", ControlMode::Primary}, {"mg38-5dg", ControlMode::Secondary},
      {"mg38-5dg", ControlMode::Primary}, {"dg4", ControlMode::Primary}, {"dg4", ControlMode::Secondary}};
  for (const auto& [name, mode] : runs) {
    SCOPED_TRACE(std::string(name) + " " + to_string(mode));
    const OperatingPoint op = operating_point(load_case(mgtest::case_path(name)), mode);
    ASSERT_TRUE(op.ok());
    const ModalAnalysis ma = analyse(op);
    EXPECT_LT(ma.max_real_part(), -1.0);  // every eigenvalue in the open left half-plane, with margin
    // No eigenvalue near zero: the reference-angle mode was removed, nothing else is marginal.
    EXPECT_GT(ma.eigenvalues().cwiseAbs().minCoeff(), 1e-2);
  }
}

TEST(MicrogridModes, Mg38PrimaryDroopModeAndItsLocus) {
  // Under primary control only, with the bus-regulated inverter, Table I's droops destabilise a DG1/DG4
  // power-sharing mode (~11.7 Hz); halving every mp restores stability. The root locus must show the crossing.
  // With Pogaku's inverter the same mode is damped (-10.1 +- j57.3 1/s, 9.12 Hz): the negative output impedance
  // of the bus-regulated reference is what destabilises it.
  const Case c = with_inverter_model(load_case(mgtest::case_path("mg38")), InverterModel::BusRegulated);
  const ModalAnalysis full = analyse(operating_point(c, ControlMode::Primary));
  EXPECT_GT(full.max_real_part(), 0.0);
  EXPECT_NEAR(full.frequencies_hz()(0), 11.7, 0.5);
  SweepOptions o;
  o.parameter = SweepParameter::mp;
  o.mode = ControlMode::Primary;
  o.from = 0.5;
  o.to = 1.0;
  o.steps = 3;
  const auto pts = sweep_modes(c, o);
  ASSERT_EQ(pts.size(), 3u);
  for (const auto& p : pts) ASSERT_TRUE(p.ok) << p.message;
  EXPECT_LT(pts[0].max_real, 0.0);
  EXPECT_GT(pts[2].max_real, 0.0);
  EXPECT_NEAR(pts[2].max_real, full.max_real_part(), 1e-6);  // factor 1 = the case itself
  const ModalAnalysis pogaku = analyse(operating_point(load_case(mgtest::case_path("mg38")), ControlMode::Primary));
  EXPECT_NEAR(pogaku.max_real_part(), -10.08, 0.05);
  EXPECT_NEAR(pogaku.frequencies_hz()(0), 9.12, 0.05);
  EXPECT_EQ(pogaku.dominant_states(0, 1).front().first, "DG1.P");  // the same DG1 power-sharing mode
}

TEST(MicrogridModes, ReferenceAngleModeIsRemovedExplicitly) {
  const OperatingPoint op = operating_point(load_case(mgtest::case_path("dg4")), ControlMode::Primary);
  ASSERT_TRUE(op.ok());
  const Model& m = *op.model;
  const int N = m.size();
  Eigen::MatrixXd J(N, N);
  m.jacobian(0.0, op.equilibrium.x, J);
  // The reference DG's delta has an identically zero row: kept, it is an exact zero eigenvalue.
  EXPECT_EQ(J.row(m.dg_state(0, DgState::delta)).cwiseAbs().maxCoeff(), 0.0);
  const ModalAnalysis ma = analyse(op);
  // Primary control: the reference delta and the 2 x 4 constant set points are removed.
  EXPECT_EQ(ma.size(), N - 1 - 8);
  EXPECT_EQ(ma.removed_state_names().front(), "DG1.delta");
  const Eigen::VectorXcd full = balanced_eigenvalues(J);
  int zeros = 0;
  for (int i = 0; i < full.size(); ++i) zeros += std::abs(full(i)) < 1e-6 ? 1 : 0;
  EXPECT_EQ(zeros, 9);
}

TEST(MicrogridModes, DecompositionIdentitiesAndParticipation) {
  const OperatingPoint op = operating_point(load_case(mgtest::case_path("mg38-5dg")), ControlMode::Secondary);
  ASSERT_TRUE(op.ok());
  const ModalAnalysis ma = analyse(op);
  const int n = ma.size();
  const Eigen::MatrixXcd A = ma.state_matrix().cast<std::complex<double>>();
  const Eigen::MatrixXcd& V = ma.right_eigenvectors();
  const Eigen::MatrixXcd& W = ma.left_eigenvectors();
  // W V = I, and A v_i = lambda_i v_i to backward-stable accuracy: ||A v - lambda v|| <= 1e-12 ||A||_1 ||v||
  // (||A||_1 ~ 1e10 here: rN / L of the shortest lines).
  EXPECT_LT((W * V - Eigen::MatrixXcd::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-6);
  const double norm1 = ma.state_matrix().cwiseAbs().colwise().sum().maxCoeff();
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXcd r = A * V.col(i) - ma.eigenvalues()(i) * V.col(i);
    EXPECT_LT(r.norm(), 1e-12 * norm1) << "mode " << i;
  }
  // Trace = sum of eigenvalues.
  const std::complex<double> s = ma.eigenvalues().sum();
  EXPECT_NEAR(s.real(), ma.state_matrix().trace(), 1e-9 * std::abs(ma.state_matrix().trace()));
  EXPECT_NEAR(s.imag(), 0.0, 1e-9 * std::abs(ma.state_matrix().trace()));
  // Participation: columns sum to 1; the slowest modes are dominated by power/droop/secondary states, the
  // fastest by network currents (rN / L).
  for (int i = 0; i < n; ++i) EXPECT_NEAR(ma.participation_factors().col(i).sum(), 1.0, 1e-12);
  const auto slow = ma.dominant_states(0, 1).front().first;
  EXPECT_TRUE(slow.find(".P") != std::string::npos || slow.find(".Q") != std::string::npos ||
              slow.find("_nl") != std::string::npos || slow.find("delta") != std::string::npos)
      << slow;
  const auto fast = ma.dominant_states(n - 1, 1).front().first;
  EXPECT_TRUE(fast.find("line") == 0 || fast.find("load") == 0 || fast.find(".io_") != std::string::npos) << fast;
  // Frequency and damping follow from the eigenvalue.
  const Eigen::VectorXd f = ma.frequencies_hz(), z = ma.damping_ratios();
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(f(i), std::abs(ma.eigenvalues()(i).imag()) / (2 * std::numbers::pi), 1e-12);
    EXPECT_NEAR(z(i), -ma.eigenvalues()(i).real() / std::abs(ma.eigenvalues()(i)), 1e-12);
  }
}

TEST(MicrogridModes, SweepSettingsAreValidated) {
  SweepOptions o;
  o.steps = 1;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o.steps = 3;
  o.from = -1.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  EXPECT_THROW((void)parse_sweep_parameter("Kpv"), std::invalid_argument);
  EXPECT_EQ(parse_sweep_parameter("mp"), SweepParameter::mp);
}

TEST(MicrogridModes, PlotWritesAPng) {
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) GTEST_SKIP() << "gnuplot not installed";
  const OperatingPoint op = operating_point(load_case(mgtest::case_path("dg4")), ControlMode::Primary);
  const ModalAnalysis ma = analyse(op);
  SweepOptions o;
  o.mode = ControlMode::Primary;
  o.steps = 3;
  const auto pts = sweep_modes(load_case(mgtest::case_path("dg4")), o);
  const auto png = mgtest::tmp_file("dg4_modes.png");
  std::filesystem::remove(png);
  plot_modes(png, ma, pts, "dg4 test");
  std::ifstream in(png, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
}

namespace {
// The paper's communication graphs as shipped in cases/comm (1-based DG ids) -> 0-based links for Secondary.
std::vector<std::pair<int, int>> comm_links(const std::string& name) {
  const nlohmann::json j = pdma::io::read_json_file(std::filesystem::path(PDMA_SOURCE_DIR) / "cases" / "comm" / (name + ".json"));
  std::vector<std::pair<int, int>> links;
  for (const auto& e : j.at("edges")) links.emplace_back(e.at(0).get<int>() - 1, e.at(1).get<int>() - 1);
  return links;
}

// mg38 under secondary control with the given communication links and pinned DGs (1-based ids).
Case mg38_with(const std::string& graph, const std::vector<int>& pinned_1based,
               InverterModel inv = InverterModel::Pogaku) {
  Case c = with_inverter_model(load_case(mgtest::case_path("mg38")), inv);
  c.secondary.links = comm_links(graph);
  c.secondary.pinned.clear();
  for (int k : pinned_1based) c.secondary.pinned.push_back(k - 1);
  return c;
}

// Gc lambda_min(L + C Psi) computed here from the links (independent of pdma::pinning).
double consensus_rate(const Case& c, double gain, double pin_gain) {
  const int m = c.n_dgs();
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(m, m);
  for (const auto& [u, v] : c.secondary.links) {
    M(u, v) -= 1.0;
    M(v, u) -= 1.0;
    M(u, u) += 1.0;
    M(v, v) += 1.0;
  }
  for (int k : c.secondary.pinned) M(k, k) += pin_gain;
  return gain * Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M).eigenvalues()(0);
}

bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}
}  // namespace

TEST(MicrogridModes, Mg38VoltageConsensusModeIsGcLambdaMin) {
  // Eq. (30) on the full model with the bus-regulated inverter: the slowest voltage-consensus mode is a real
  // eigenvalue at -Cv lambda_min(L + Cgv Psi) (V* = V_nl - nq Q integrates the consensus error of |vb|, which that
  // inverter's inner loops make |vb| track exactly; Pogaku's makes vo track V*, so |vb| differs by the coupling
  // drop and the mode is only near that value). Checked on the
  // paper's Case 1/Case 2 graphs and sets, and with Cv halved (the mode must move with the gain).
  struct Run {
    const char* graph;
    std::vector<int> pinned;
    double cv_scale;
  };
  const Run runs[] = {{"paper-ga", {1, 2, 6, 9}, 1.0},     {"paper-gb", {1, 2, 6, 9}, 1.0},
                      {"paper-gb", {1, 2, 5, 8, 10}, 1.0}, {"paper-gb", {2, 6, 7, 8, 10}, 1.0},
                      {"paper-gc", {3, 4, 6, 9, 10}, 1.0}, {"paper-ga", {1, 2, 6, 9}, 0.5}};
  for (const Run& r : runs) {
    Case c = mg38_with(r.graph, r.pinned, InverterModel::BusRegulated);
    c.secondary.Cv *= r.cv_scale;
    const double rate = consensus_rate(c, c.secondary.Cv, c.secondary.Cgv);
    SCOPED_TRACE(std::string(r.graph) + ", Cv = " + std::to_string(c.secondary.Cv) + ", rate " + std::to_string(rate));
    const OperatingPoint op = operating_point(c, ControlMode::Secondary);
    ASSERT_TRUE(op.ok());
    const ModalAnalysis ma = analyse(op);
    int best = -1;
    for (int i = 0; i < ma.size(); ++i)
      if (std::abs(ma.eigenvalues()(i).imag()) < 1e-6 &&
          (best < 0 || std::abs(ma.eigenvalues()(i).real() + rate) < std::abs(ma.eigenvalues()(best).real() + rate)))
        best = i;
    ASSERT_GE(best, 0);
    EXPECT_NEAR(-ma.eigenvalues()(best).real(), rate, 2e-3 * rate);
    // It is a voltage mode: the set points V_nl and the filtered Q carry most of its participation.
    double pv = 0.0;
    for (int s = 0; s < ma.size(); ++s)
      if (ends_with(ma.state_names()[static_cast<std::size_t>(s)], ".V_nl") ||
          ends_with(ma.state_names()[static_cast<std::size_t>(s)], ".Q"))
        pv += ma.participation_factors()(s, best);
    EXPECT_GT(pv, 0.5);
  }
}

TEST(MicrogridModes, Mg38Case2SharingModeStability) {
  // The least-damped modes of mg38 under secondary control are power-sharing oscillations (CP loop through the
  // angles; ~5-6.7 Hz), not the consensus modes above. With the paper's Psi^b = {2,6,7,8,10} on G^b (DG1 unpinned,
  // two links) this mode is unstable at CP = 30 under both inverters (docs/simulation.md): +0.76 1/s with
  // Pogaku's, +3.76 with the bus-regulated one; 10 % less CP stabilises it under Pogaku's (not under the other).
  // dnn's {1,2,5,8,10} and the old set keep it stable, better damped under Pogaku's.
  auto top = [](const Case& c) {
    const OperatingPoint op = operating_point(c, ControlMode::Secondary);
    EXPECT_TRUE(op.ok());
    return analyse(op);
  };
  constexpr InverterModel kBus = InverterModel::BusRegulated;
  // Pogaku (the default).
  const ModalAnalysis a = top(mg38_with("paper-ga", {1, 2, 6, 9}));
  EXPECT_NEAR(a.max_real_part(), -7.21, 0.05);  // Case 1: slowest mode -7.21 +- j42.3
  EXPECT_NEAR(std::abs(a.eigenvalues()(0).imag()), 42.3, 0.5);
  const ModalAnalysis b = top(mg38_with("paper-gb", {2, 6, 7, 8, 10}));
  EXPECT_NEAR(b.max_real_part(), 0.76, 0.05);
  EXPECT_NEAR(b.frequencies_hz()(0), 6.31, 0.05);
  EXPECT_EQ(b.dominant_states(0, 1).front().first, "DG1.P");
  Case cp09 = mg38_with("paper-gb", {2, 6, 7, 8, 10});
  cp09.secondary.CP *= 0.9;
  EXPECT_LT(top(cp09).max_real_part(), -0.2);
  EXPECT_LT(top(mg38_with("paper-gb", {1, 2, 5, 8, 10})).max_real_part(), -4.5);
  EXPECT_LT(top(mg38_with("paper-gb", {1, 2, 6, 9})).max_real_part(), -4.5);
  EXPECT_GT(top(mg38_with("paper-gc", {3, 4, 6, 9, 10})).max_real_part(), 0.5);  // Psi^c on G^c: +0.84
  // Bus-regulated.
  const ModalAnalysis ab = top(mg38_with("paper-ga", {1, 2, 6, 9}, kBus));
  EXPECT_NEAR(ab.max_real_part(), -4.11, 0.05);  // -4.11 +- j39.5
  EXPECT_NEAR(std::abs(ab.eigenvalues()(0).imag()), 39.5, 0.5);
  const ModalAnalysis bb = top(mg38_with("paper-gb", {2, 6, 7, 8, 10}, kBus));
  EXPECT_GT(bb.max_real_part(), 3.0);
  EXPECT_NEAR(bb.frequencies_hz()(0), 5.72, 0.05);
  EXPECT_EQ(bb.dominant_states(0, 1).front().first, "DG1.P");
  Case cp09b = mg38_with("paper-gb", {2, 6, 7, 8, 10}, kBus);
  cp09b.secondary.CP *= 0.9;
  EXPECT_GT(top(cp09b).max_real_part(), 2.0);
  EXPECT_LT(top(mg38_with("paper-gb", {1, 2, 5, 8, 10}, kBus)).max_real_part(), -2.0);
  EXPECT_LT(top(mg38_with("paper-gb", {1, 2, 6, 9}, kBus)).max_real_part(), -2.0);
  Case low_cp = mg38_with("paper-gb", {2, 6, 7, 8, 10}, kBus);
  low_cp.secondary.CP *= 0.5;
  EXPECT_LT(top(low_cp).max_real_part(), -2.0);
}
