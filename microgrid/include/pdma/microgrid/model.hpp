// The inverter-based microgrid as an explicit ODE x' = f(t, x) (paper Section II, eqs. 1-8; secondary control
// eqs. 22 and 24), in Pogaku's formulation (docs/microgrid.md has the equations as implemented).
//
// Units: system p.u. (case.hpp), omega in p.u. of omega_b, time in seconds, angles in radians.
// State vector, in this order:
//   per DG k (13 each):  delta, P, Q, phi_d, phi_q, gamma_d, gamma_q, il_d, il_q, vo_d, vo_q, io_d, io_q
//                        (the inverter's own d-q frame; delta = its angle ahead of the common D-Q frame)
//   per line l (2 each): i_D, i_Q  (from -> to, common frame), eq. (6)
//   per load (2 each):   i_D, i_Q  (into the load, common frame), eq. (7)
//   per DG k (2 each):   omega_nl, V_nl  (the no-load set points; constant under primary control, driven by
//                        the consensus laws (22) and (24), differentiated in time, under secondary control)
// The common frame is the reference DG's frame: its delta is identically 0 (derivative 0) and omega_com is its
// omega. Node voltages are algebraic, v_k = rN (sum of currents into node k), eq. (8), and are substituted.
//
// Inverter equations, per DG (InverterParams::model, docs/microgrid.md "Inverter models"):
// - Pogaku (default): p~, q~ (eq. 1) from the capacitor voltage vo and io; vo_d* = V_nl - nq Q, vo_q* = 0;
// - BusRegulated: p~, q~ from the bus voltage vb (the node the DG feeds), so that P, Q are the powers the power flow
//   (12) assigns to the DG, and vo_d* = V* + |vb + (rc + j omega xc) io| - |vb|, V* = V_nl - nq Q, which makes
//   |vb| = V* exactly in steady state and is well defined at vb = 0.
// Under either, the voltage consensus of (22) acts on the DG's bus-voltage magnitude |vb| (Table II's V).
// Deviation from the paper's print, documented in docs/microgrid.md: the power-sharing term of (24) is
// CP sum_j a_kj (mp_j P_j - mp_k P_k): the sign printed in (24) makes it destabilising (a DG above its share would
// speed up and take even more power).
// Thread safety: rhs() and jacobian() use internal work buffers; use one Model per thread.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/power_flow.hpp"

namespace pdma::microgrid {

/// "primary" / "secondary".
std::string to_string(ControlMode m);
/// Parses "primary" / "secondary"; throws std::invalid_argument otherwise.
ControlMode parse_control_mode(const std::string& s);
/// The power-flow mode whose solution is the steady state of a control mode.
PowerFlowMode power_flow_mode(ControlMode m);

/// The 13 per-inverter states, in storage order.
enum class DgState : int {
  delta = 0, P, Q, phi_d, phi_q, gamma_d, gamma_q, il_d, il_q, vo_d, vo_q, io_d, io_q
};
inline constexpr int kDgStates = 13;

/// Instantaneous per-DG quantities derived from a state.
struct DgOutputs {
  Eigen::VectorXd omega;     ///< frequency omega_nl - mp P (p.u.)
  Eigen::VectorXd V;         ///< magnitude of the DG's bus voltage (p.u.)
  Eigen::VectorXd P, Q;      ///< filtered powers (states)
  Eigen::VectorXd omega_nl;  ///< set points (states)
  Eigen::VectorXd V_nl;
};

/// The microgrid ODE. Every load must be an impedance (convert with with_impedance_loads()).
class Model {
 public:
  /// Throws std::invalid_argument if a load is not an impedance load.
  Model(Case c, ControlMode mode);
  ~Model();
  Model(const Model&);
  Model& operator=(const Model&);
  Model(Model&&) noexcept;
  Model& operator=(Model&&) noexcept;

  /// Number of states.
  int size() const { return n_; }
  /// Names of all states, e.g. "DG3.il_d", "line4(3-32).i_Q", "load7(bus 8).i_D", "DG2.omega_nl".
  const std::vector<std::string>& state_names() const { return names_; }
  /// Index of a per-inverter state of DG k (0-based).
  int dg_state(int k, DgState s) const { return kDgStates * k + static_cast<int>(s); }
  /// Index of line l's D (axis 0) or Q (axis 1) current.
  int line_state(int l, int axis) const { return line0_ + 2 * l + axis; }
  /// Index of load l's D or Q current.
  int load_state(int l, int axis) const { return load0_ + 2 * l + axis; }
  /// Index of DG k's omega_nl state.
  int omega_nl_state(int k) const { return sec0_ + 2 * k; }
  /// Index of DG k's V_nl state.
  int V_nl_state(int k) const { return sec0_ + 2 * k + 1; }

  /// dx = f(t, x). No allocation.
  void rhs(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> dx) const;
  /// J = df/dx at (t, x), dense column-major n x n (every entry written). Exact: forward-mode automatic
  /// differentiation of the same code as rhs(). No allocation.
  void jacobian(double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::MatrixXd> J) const;

  /// States whose derivative is identically zero in the current mode (the reference DG's delta; under primary
  /// control also every omega_nl, V_nl). Modal analysis and the equilibrium solve leave them out.
  std::vector<int> frozen_states() const;

  ControlMode mode() const { return mode_; }
  /// Switches control mode (the state layout does not change).
  void set_mode(ControlMode m) { mode_ = m; }
  const Case& case_data() const { return c_; }

  /// Load change as a parameter update: load l's series R and X (p.u., X at f_base).
  void set_load_impedance(int l, double r, double x);
  /// Scales load l's power at a given voltage by `factor` (> 0) relative to the impedance it had at construction.
  void scale_load(int l, double factor);
  /// Replaces the communication graph (DG index pairs, 0-based). Throws std::invalid_argument on a bad link.
  void set_communication(const std::vector<std::pair<int, int>>& links);
  /// Replaces the pinning set (DG indices, 0-based). Throws std::invalid_argument on a bad index.
  void set_pinned(const std::vector<int>& pinned);
  /// The communication adjacency currently in force (m x m, 0/1).
  const Eigen::MatrixXd& adjacency() const { return adj_; }
  /// The pinning diagonal psi currently in force (m, 0/1).
  const Eigen::VectorXd& pinning() const { return psi_; }
  /// Connects or disconnects DG k (0-based) at its bus. A disconnected DG injects no current into the network and
  /// its 15 states (inverter and set points) are held (derivative 0): the unit is tripped with its controllers
  /// frozen. Its links and pin still count in (22)/(24) unless the caller removes them (set_communication,
  /// set_pinned). Throws std::invalid_argument on a bad index.
  void set_dg_connected(int k, bool connected);
  /// Whether DG k is connected (true unless set_dg_connected(k, false)).
  bool dg_connected(int k) const { return connected_[static_cast<std::size_t>(k)] != 0; }

  /// Node voltages (common frame) implied by a state, eq. (8): column 0 = D, column 1 = Q, one row per bus.
  Eigen::MatrixXd bus_voltages(const Eigen::Ref<const Eigen::VectorXd>& x) const;
  /// Per-DG frequency, bus-voltage magnitude, powers and set points of a state.
  DgOutputs outputs(const Eigen::Ref<const Eigen::VectorXd>& x) const;

  /// A state with every entry 0 except the set points omega_nl, V_nl = the case's primary set points.
  Eigen::VectorXd zero_state() const;
  /// The steady state implied by a power-flow solution of this case (closed form, before any polishing).
  Eigen::VectorXd state_from_power_flow(const PowerFlowResult& pf) const;

 private:
  template <class T> void eval(const T* x, T* dx, T* vb) const;
  void build_names();

  Case c_;
  ControlMode mode_;
  int n_ = 0, m_ = 0, nb_ = 0, line0_ = 0, load0_ = 0, sec0_ = 0;
  std::vector<std::string> names_;
  std::vector<double> load_r0_, load_x0_;
  Eigen::MatrixXd adj_;
  Eigen::VectorXd psi_;
  std::vector<char> connected_;          ///< per DG: 1 = connected
  std::vector<std::vector<int>> dg_at_bus_;
  mutable std::vector<double> vb_;       ///< work: node voltages (2 per bus)
  struct AdWork;
  std::unique_ptr<AdWork> ad_;           ///< work buffers of the Jacobian
};

/// Settings of the steady-state solve.
struct EquilibriumOptions {
  double tolerance = 1e-12;  ///< on the scaled residual (see Equilibrium::residual)
  int max_iterations = 20;  ///< Newton steps per attempt
  /// Pseudo-transient continuation when Newton from the guess fails: linearly implicit Euler steps of x' = f(x)
  /// (x += (I / tau - J)^-1 f) of `continuation_step` seconds, Newton retried every `continuation_check` steps,
  /// at most `continuation_steps` steps (0 = Newton only). It follows the model's own dynamics, so it reaches the
  /// attracting steady state near the guess.
  double continuation_step = 0.01;
  int continuation_steps = 1000;
  int continuation_check = 25;
  void validate() const;
};

/// A steady state of the model. Non-convergence is data, not an exception.
struct Equilibrium {
  Eigen::VectorXd x;
  bool converged = false;
  int iterations = 0;
  /// Scaled residual max_i |f_i(x)| / max(1, sum_j |J_ij x_j|): each derivative relative to the size of the
  /// terms it balances [dimensionless].
  double residual = 0.0;
  double residual_initial = 0.0;  ///< the same at the starting guess
  int continuation_steps = 0;     ///< pseudo-transient steps taken before the final Newton (0: Newton alone)
  std::string message;
};

/// The scaled residual of a state (see Equilibrium::residual).
double scaled_residual(const Model& model, const Eigen::VectorXd& x);

/// Newton's method on f(x) = 0 over the non-frozen states, from `guess`; pseudo-transient continuation (see
/// EquilibriumOptions) when Newton alone does not converge.
Equilibrium find_equilibrium(const Model& model, const Eigen::VectorXd& guess, const EquilibriumOptions& opt = {});

/// The steady state of the model as it stands (after load or graph updates): the power flow of its current case
/// in the matching mode, the closed-form state, then Newton. For primary control the set points are the case's.
Equilibrium equilibrium_from_power_flow(const Model& model, const PowerFlowOptions& pf = {},
                                        const EquilibriumOptions& eq = {});

/// Everything from a case to a linearisable steady state: power flow, RL loads, model, equilibrium.
struct OperatingPoint {
  PowerFlowResult power_flow;
  std::unique_ptr<Model> model;   ///< null when the power flow did not converge
  Equilibrium equilibrium;
  bool ok() const { return power_flow.converged && model && equilibrium.converged; }
};

/// Runs the pipeline power flow -> impedance loads -> model -> x0 for a control mode.
OperatingPoint operating_point(const Case& c, ControlMode mode, const PowerFlowOptions& pf = {},
                               const EquilibriumOptions& eq = {});

}  // namespace pdma::microgrid
