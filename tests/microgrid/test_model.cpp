// Dynamic model: under the bus-regulated inverter x0 from the power flow is an equilibrium that agrees with the power
// flow; under Pogaku's inverter the equilibrium is the model's own (Newton) and meets Pogaku's steady-state
// identities; the exact Jacobian matches finite differences of rhs under both; frame identities hold; parameter
// updates act.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <set>

#include "helpers.hpp"
#include "pdma/microgrid/frame.hpp"
#include "pdma/microgrid/model.hpp"

using namespace pdma::microgrid;

namespace {
struct Named {
  const char* name;
  ControlMode mode;
};
const Named kAll[] = {{"mg38", ControlMode::Secondary}, {"mg38", ControlMode::Primary},
                      {"mg38-5dg", ControlMode::Secondary}, {"mg38-5dg", ControlMode::Primary},
                      {"dg4", ControlMode::Primary}, {"dg4", ControlMode::Secondary}};
}  // namespace

TEST(MicrogridModel, StateLayoutAndNames) {
  const Case c = load_case(mgtest::case_path("mg38"));
  const OperatingPoint op = operating_point(c, ControlMode::Secondary);
  ASSERT_TRUE(op.ok());
  const Model& m = *op.model;
  EXPECT_EQ(m.size(), 13 * 10 + 2 * 37 + 2 * 27 + 2 * 10);
  EXPECT_EQ(m.state_names()[static_cast<std::size_t>(m.dg_state(2, DgState::il_d))], "DG3.il_d");
  EXPECT_EQ(m.state_names()[static_cast<std::size_t>(m.line_state(0, 1))], "line1(1-2).i_Q");
  EXPECT_EQ(m.state_names()[static_cast<std::size_t>(m.load_state(0, 0))], "load1(bus 2).i_D");
  EXPECT_EQ(m.state_names()[static_cast<std::size_t>(m.omega_nl_state(9))], "DG10.omega_nl");
  EXPECT_EQ(m.frozen_states(), (std::vector<int>{m.dg_state(0, DgState::delta)}));
  std::set<std::string> unique(m.state_names().begin(), m.state_names().end());
  EXPECT_EQ(unique.size(), m.state_names().size());
}

TEST(MicrogridModel, BusRegulatedInitialStateIsAnEquilibriumAgreeingWithThePowerFlow) {
  for (const Named& n : kAll) {
    SCOPED_TRACE(std::string(n.name) + " " + to_string(n.mode));
    const Case c = with_inverter_model(load_case(mgtest::case_path(n.name)), InverterModel::BusRegulated);
    const OperatingPoint op = operating_point(c, n.mode);
    ASSERT_TRUE(op.ok()) << op.equilibrium.message;
    const Model& m = *op.model;
    // The closed-form state from the power flow, before any Newton polishing, already meets the bound.
    const Eigen::VectorXd x0 = m.state_from_power_flow(op.power_flow);
    EXPECT_LE(scaled_residual(m, x0), 1e-9);
    EXPECT_LE(op.equilibrium.residual, 1e-9);
    const DgOutputs o = m.outputs(op.equilibrium.x);
    for (int k = 0; k < c.n_dgs(); ++k) {
      const DgFlow& f = op.power_flow.dg[static_cast<std::size_t>(k)];
      EXPECT_NEAR(o.P(k), f.P_G, 1e-8);
      EXPECT_NEAR(o.Q(k), f.Q_G, 1e-8);
      EXPECT_NEAR(o.V(k), op.power_flow.V(f.bus), 1e-8);
      EXPECT_NEAR(o.omega(k), op.power_flow.omega, 1e-10);
      EXPECT_NEAR(o.omega_nl(k), f.omega_nl, 1e-8);
      EXPECT_NEAR(o.V_nl(k), f.V_nl, 1e-8);
    }
    // Every node voltage: magnitude and angle relative to the reference DG's bus as in the power flow.
    const Eigen::MatrixXd v = m.bus_voltages(op.equilibrium.x);
    const int rb = c.dgs[static_cast<std::size_t>(c.reference_dg)].bus;
    const double a0 = std::atan2(v(rb, 1), v(rb, 0));
    for (int b = 0; b < c.n_buses(); ++b) {
      EXPECT_NEAR(std::hypot(v(b, 0), v(b, 1)), op.power_flow.V(b), 1e-8);
      EXPECT_NEAR(std::remainder(std::atan2(v(b, 1), v(b, 0)) - a0 - op.power_flow.theta(b), 2 * std::numbers::pi),
                  0.0, 1e-8);
    }
  }
}

TEST(MicrogridModel, PogakuEquilibriumIsTheModelsOwnSteadyState) {
  // The default inverter: the equilibrium (Newton on f = 0 seeded by the power flow) meets Pogaku's steady-state
  // identities (eqs. 1-3 with the derivatives zero), which the power flow of the bus-regulated model does not.
  for (const Named& n : kAll) {
    SCOPED_TRACE(std::string(n.name) + " " + to_string(n.mode));
    const Case c = load_case(mgtest::case_path(n.name));
    ASSERT_TRUE(all_inverters(c, InverterModel::Pogaku));
    const OperatingPoint op = operating_point(c, n.mode);
    ASSERT_TRUE(op.ok()) << op.equilibrium.message;
    EXPECT_LE(op.equilibrium.residual, 1e-12);
    const Model& m = *op.model;
    const Eigen::VectorXd& x = op.equilibrium.x;
    const DgOutputs o = m.outputs(x);
    double off_power_flow = 0.0;
    for (int k = 0; k < c.n_dgs(); ++k) {
      const Dg& d = c.dgs[static_cast<std::size_t>(k)];
      const Pair<double> vo{x(m.dg_state(k, DgState::vo_d)), x(m.dg_state(k, DgState::vo_q))};
      const Pair<double> io{x(m.dg_state(k, DgState::io_d)), x(m.dg_state(k, DgState::io_q))};
      const Pair<double> s = power(vo, io);  // eq. (1) at the capacitor
      EXPECT_NEAR(o.P(k), s.d, 1e-9);
      EXPECT_NEAR(o.Q(k), s.q, 1e-9);
      EXPECT_NEAR(vo.q, 0.0, 1e-9);                          // vo_q* = 0
      EXPECT_NEAR(vo.d, o.V_nl(k) - d.nq * o.Q(k), 1e-9);   // vo_d* = V_nl - nq Q
      EXPECT_NEAR(o.omega(k), o.omega(0), 1e-10);            // one frequency
      if (n.mode == ControlMode::Primary) {
        EXPECT_DOUBLE_EQ(o.omega_nl(k), d.omega_nl);
        EXPECT_DOUBLE_EQ(o.V_nl(k), d.V_nl);
      } else {
        EXPECT_NEAR(o.omega(k), c.secondary.omega_ref, 1e-10);  // (24) restores the frequency
        EXPECT_NEAR(o.V(k), c.secondary.V_ref, 1e-9);            // (22) the bus voltage
        EXPECT_NEAR(d.mp * o.P(k), c.dgs[0].mp * o.P(0), 1e-9);  // (24) shares by droop
      }
      const DgFlow& f = op.power_flow.dg[static_cast<std::size_t>(k)];
      off_power_flow = std::max(off_power_flow, std::abs(o.P(k) - f.P_G) + std::abs(o.Q(k) - f.Q_G));
    }
    EXPECT_GT(off_power_flow, 1e-4);  // not the power flow's state: the variant's own equilibrium
  }
}

TEST(MicrogridModel, JacobianMatchesFiniteDifferences) {
  for (const Named& n : kAll)
   for (const InverterModel inv : {InverterModel::Pogaku, InverterModel::BusRegulated}) {
    SCOPED_TRACE(std::string(n.name) + " " + to_string(n.mode) + " " + to_string(inv));
    const OperatingPoint op = operating_point(with_inverter_model(load_case(mgtest::case_path(n.name)), inv), n.mode);
    ASSERT_TRUE(op.ok());
    const Model& m = *op.model;
    const int N = m.size();
    Eigen::VectorXd x = op.equilibrium.x;
    for (int i = 0; i < N; ++i) x(i) *= 1.0 + 0.01 * std::sin(1.0 + i);  // off the equilibrium: all terms active
    Eigen::MatrixXd J(N, N);
    m.jacobian(0.0, x, J);
    Eigen::VectorXd f1(N), f2(N), f3(N), f4(N);
    double worst = 0.0;
    for (int j = 0; j < N; ++j) {
      const double h = 1e-5 * std::max(1.0, std::abs(x(j)));
      Eigen::VectorXd y = x;
      y(j) = x(j) + h;
      m.rhs(0.0, y, f1);
      y(j) = x(j) - h;
      m.rhs(0.0, y, f2);
      y(j) = x(j) + 2 * h;
      m.rhs(0.0, y, f3);
      y(j) = x(j) - 2 * h;
      m.rhs(0.0, y, f4);
      const Eigen::VectorXd col = (8.0 * (f1 - f2) - (f3 - f4)) / (12.0 * h);  // 4th-order central difference
      for (int i = 0; i < N; ++i) {
        const double scale = J.row(i).cwiseAbs().maxCoeff();
        if (scale > 0.0) worst = std::max(worst, std::abs(col(i) - J(i, j)) / scale);
        else EXPECT_EQ(col(i), 0.0);
      }
    }
    EXPECT_LT(worst, 1e-6);
  }
}

TEST(MicrogridModel, FrameTransformationIdentities) {
  for (double delta : {0.0, 0.3, -1.2, 2.9, 10.0}) {
    const double c = std::cos(delta), s = std::sin(delta);
    const Pair<double> v{0.97, -0.12}, i{0.41, 0.23};
    const Pair<double> V = to_common(c, s, v.d, v.q), I = to_common(c, s, i.d, i.q);
    const Pair<double> back = to_local(c, s, V.d, V.q);  // T^T T = I
    EXPECT_NEAR(back.d, v.d, 1e-15);
    EXPECT_NEAR(back.q, v.q, 1e-15);
    EXPECT_NEAR(std::hypot(V.d, V.q), std::hypot(v.d, v.q), 1e-15);  // a rotation keeps magnitudes
    const std::complex<double> z = std::complex<double>(v.d, v.q) * std::polar(1.0, delta);  // = e^{j delta} v
    EXPECT_NEAR(V.d, z.real(), 1e-15);
    EXPECT_NEAR(V.q, z.imag(), 1e-15);
    const Pair<double> s1 = power(v, i), s2 = power(V, I);  // p, q are frame invariant (eq. 1)
    EXPECT_NEAR(s1.d, s2.d, 1e-15);
    EXPECT_NEAR(s1.q, s2.q, 1e-15);
    const std::complex<double> S = std::complex<double>(v.d, v.q) * std::conj(std::complex<double>(i.d, i.q));
    EXPECT_NEAR(s1.d, S.real(), 1e-15);
    EXPECT_NEAR(s1.q, S.imag(), 1e-15);
    // Composition: T(a) T(b) = T(a + b).
    const double b = 0.7;
    const Pair<double> ab = to_common(std::cos(b), std::sin(b), V.d, V.q);
    const Pair<double> direct = to_common(std::cos(delta + b), std::sin(delta + b), v.d, v.q);
    EXPECT_NEAR(ab.d, direct.d, 1e-14);
    EXPECT_NEAR(ab.q, direct.q, 1e-14);
  }
  // In the model: at x0 each inverter's vo lies on its own d axis, and its delta is the angle of vo in the common
  // frame, i.e. T(delta) maps the local terminal voltage onto the common-frame phasor. The measured power, seen
  // from the common frame: vo conj(io) under Pogaku's inverter, vb conj(io) under the bus-regulated one.
  for (const InverterModel inv : {InverterModel::Pogaku, InverterModel::BusRegulated}) {
    SCOPED_TRACE(to_string(inv));
    const OperatingPoint op =
        operating_point(with_inverter_model(load_case(mgtest::case_path("dg4")), inv), ControlMode::Primary);
    ASSERT_TRUE(op.ok());
    const Model& m = *op.model;
    const Eigen::MatrixXd v = m.bus_voltages(op.equilibrium.x);
    for (int k = 0; k < 4; ++k) {
      const auto& x = op.equilibrium.x;
      EXPECT_NEAR(x(m.dg_state(k, DgState::vo_q)), 0.0, 1e-9);
      const double d = x(m.dg_state(k, DgState::delta));
      const double cd = std::cos(d), sd = std::sin(d);
      const Pair<double> io = to_common(cd, sd, x(m.dg_state(k, DgState::io_d)), x(m.dg_state(k, DgState::io_q)));
      const Pair<double> vo = to_common(cd, sd, x(m.dg_state(k, DgState::vo_d)), x(m.dg_state(k, DgState::vo_q)));
      const Pair<double> vb{v(k, 0), v(k, 1)};
      const Pair<double> s = power(inv == InverterModel::Pogaku ? vo : vb, io);
      EXPECT_NEAR(s.d, x(m.dg_state(k, DgState::P)), 1e-9);
      EXPECT_NEAR(s.q, x(m.dg_state(k, DgState::Q)), 1e-9);
    }
  }
}

TEST(MicrogridModel, ZeroStateIsFiniteAndParameterUpdatesAct) {
  const OperatingPoint op = operating_point(load_case(mgtest::case_path("dg4")), ControlMode::Primary);
  ASSERT_TRUE(op.ok());
  Model m = *op.model;
  const int N = m.size();
  Eigen::VectorXd f(N), g(N);
  Eigen::MatrixXd J(N, N);
  const Eigen::VectorXd z = m.zero_state();
  m.rhs(0.0, z, f);
  m.jacobian(0.0, z, J);
  EXPECT_TRUE(f.allFinite());
  EXPECT_TRUE(J.allFinite());
  EXPECT_GT(f.cwiseAbs().maxCoeff(), 0.0);  // the inverters start to build up their voltage
  // A load step is a parameter update: the equilibrium stops being one, and a new equilibrium exists.
  const Eigen::VectorXd x0 = op.equilibrium.x;
  EXPECT_LT(scaled_residual(m, x0), 1e-12);
  m.scale_load(0, 0.5);
  m.rhs(0.0, x0, g);
  EXPECT_GT(g.cwiseAbs().maxCoeff(), 1.0);
  const Equilibrium e = find_equilibrium(m, x0);
  EXPECT_TRUE(e.converged) << e.message;
  EXPECT_LT(m.outputs(e.x).P.sum(), m.outputs(x0).P.sum());  // less load, less generation
  EXPECT_THROW(m.set_communication({{0, 0}}), std::invalid_argument);
  EXPECT_THROW(m.set_pinned({9}), std::invalid_argument);
  EXPECT_THROW(m.scale_load(0, -1.0), std::invalid_argument);
  // Secondary control restores omega_ref after the load step; primary does not.
  Model s = *operating_point(load_case(mgtest::case_path("dg4")), ControlMode::Secondary).model;
  const Eigen::VectorXd xs = s.state_from_power_flow(solve_power_flow(s.case_data(), {PowerFlowMode::Secondary}));
  s.scale_load(1, 0.7);
  const Equilibrium es = equilibrium_from_power_flow(s);
  ASSERT_TRUE(es.converged) << es.message;
  EXPECT_GT((es.x - xs).cwiseAbs().maxCoeff(), 1e-3);  // it moved
  const DgOutputs os = s.outputs(es.x);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(os.omega(k), 1.0, 1e-9);
    EXPECT_NEAR(os.V(k), 1.0, 1e-9);
    EXPECT_NEAR(s.case_data().dgs[static_cast<std::size_t>(k)].mp * os.P(k),
                s.case_data().dgs[0].mp * os.P(0), 1e-9);  // (24): power shared by droop
  }
  EXPECT_THROW(Model(load_case(mgtest::case_path("mg38")), ControlMode::Primary), std::invalid_argument);
}
