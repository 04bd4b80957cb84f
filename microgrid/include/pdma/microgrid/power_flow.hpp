// Islanded-microgrid power flow (paper Section III-A, eqs. 10-21), Newton's method with an analytic Jacobian.
//
// Two modes:
// - Secondary: the PDMA steady state. omega = omega_ref and every DG bus at V_ref; unknowns the angles (all buses
//   but the reference DG's), the load-bus voltage magnitudes and one common lambda = mp_k P_G,k (the power-sharing
//   constraint (17) makes omega_nl,k = omega_ref + lambda the same for every DG). This is the paper's unknown vector
//   (11) with (17) eliminated; V_nl,k = V_ref + nq_k Q_G,k follows from (12) once Q_G,k is known.
// - Primary: droop only (Mumtaz et al., IEEE Trans. Sustain. Energy 2016, "modified Newton-Raphson"): omega and
//   every voltage unknown; DG outputs P_G = (omega_nl - omega)/mp, Q_G = (V_nl - V)/nq (eq. 12) with each DG's fixed
//   no-load set points.
// Line and RL-load reactances are evaluated at the system frequency omega (x * omega); the virtual resistance rN is
// a shunt conductance 1/rN at every node (eq. 8). Powers in p.u. of S_base; angles in radians.
#pragma once

#include <complex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pdma/microgrid/case.hpp"

namespace pdma::microgrid {

/// Which steady state the power flow computes.
enum class PowerFlowMode { Secondary, Primary };

/// "secondary" / "primary".
std::string to_string(PowerFlowMode m);
/// Parses "secondary" / "primary"; throws std::invalid_argument otherwise.
PowerFlowMode parse_power_flow_mode(const std::string& s);

/// Newton settings. validate() throws std::invalid_argument naming the field.
struct PowerFlowOptions {
  PowerFlowMode mode = PowerFlowMode::Secondary;
  double tolerance = 1e-10;   ///< on the largest power mismatch [p.u.]
  int max_iterations = 30;
  void validate() const;
};

/// Per-DG output of the power flow.
struct DgFlow {
  int id = 0;            ///< file DG id
  int bus = 0;           ///< bus index
  double omega_nl = 0.0; ///< no-load frequency (p.u.)
  double V_nl = 0.0;     ///< no-load voltage (p.u.)
  double P_G = 0.0;      ///< generated active power (positive = generation)
  double Q_G = 0.0;      ///< generated reactive power
};

/// The result. Non-convergence is data (converged = false, message says why), never an exception.
struct PowerFlowResult {
  PowerFlowMode mode = PowerFlowMode::Secondary;
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;       ///< largest |mismatch| at the last iterate [p.u.]
  double tolerance = 0.0;
  std::string message;
  double omega = 1.0;          ///< system frequency (p.u.)
  Eigen::VectorXd V;           ///< per bus: voltage magnitude
  Eigen::VectorXd theta;       ///< per bus: angle [rad], reference DG bus = 0
  Eigen::VectorXd P;           ///< per bus: load minus generation (generation negative, as in Table II)
  Eigen::VectorXd Q;
  Eigen::VectorXd P_load;      ///< per bus: load demand at the solved voltage (and omega)
  Eigen::VectorXd Q_load;
  std::vector<DgFlow> dg;
  double P_generation = 0.0, Q_generation = 0.0;   ///< totals
  double P_demand = 0.0, Q_demand = 0.0;           ///< total load
  double P_loss_lines = 0.0, Q_loss_lines = 0.0;   ///< series losses in the lines, eq. (21)
  double P_loss_shunt = 0.0;                       ///< dissipated in the virtual resistances rN
  /// Complex bus voltage V e^{j theta}.
  std::complex<double> voltage(int bus) const;
};

/// Solves the power flow of a validated case.
PowerFlowResult solve_power_flow(const Case& c, const PowerFlowOptions& opt = {});

/// The Newton problem itself (unknown vector, mismatch, Jacobian), exposed for tests and diagnostics.
class PowerFlowProblem {
 public:
  PowerFlowProblem(const Case& c, PowerFlowMode mode);
  /// Number of unknowns (= number of mismatch equations).
  int size() const { return n_unknowns_; }
  /// The flat start: angles 0, voltages at V_ref (secondary) or 1, lambda 0 / omega at the mean set point.
  Eigen::VectorXd flat_start() const;
  /// Mismatch F(w) = S_generation - S_load - S_injected, stacked [P at every bus; Q at the unknown-V buses].
  void mismatch(const Eigen::VectorXd& w, Eigen::VectorXd& F) const;
  /// Analytic dF/dw.
  void jacobian(const Eigen::VectorXd& w, Eigen::MatrixXd& J) const;
  /// Fills a result from a solution vector.
  void fill(const Eigen::VectorXd& w, PowerFlowResult& r) const;
  /// Human names of the unknowns, e.g. "theta[bus 3]", "V[bus 5]", "lambda", "omega".
  std::vector<std::string> unknown_names() const;

 private:
  struct State {
    Eigen::VectorXd V, th;
    double omega = 1.0, lambda = 0.0;
  };
  State unpack(const Eigen::VectorXd& w) const;
  Eigen::MatrixXcd admittance(double omega, bool derivative) const;

  const Case* c_;
  PowerFlowMode mode_;
  int n_ = 0, m_ = 0, ref_bus_ = 0, n_unknowns_ = 0;
  std::vector<int> theta_col_;  ///< per bus: column of theta, or -1 (reference)
  std::vector<int> v_col_;      ///< per bus: column of V, or -1 (fixed)
  std::vector<int> q_row_;      ///< per bus: row of the Q mismatch, or -1
  int extra_col_ = 0;           ///< lambda (secondary) or omega (primary)
  std::vector<int> dg_of_bus_;
};

/// The case with every exponential load replaced by the series RL impedance that draws the same P, Q at the
/// solved voltage and frequency (Z = V^2 / conj(S), X at f_base = Im Z / omega): what the dynamic model uses.
Case with_impedance_loads(const Case& c, const PowerFlowResult& pf);

}  // namespace pdma::microgrid
