// CVODE (SUNDIALS >= 6.4, BDF with Newton iteration, dense or sparse (KLU) direct linear solver, the system's
// analytic Jacobian)
// behind a small RAII class. One solver memory per Integrator, created once and re-initialised with CVodeReInit at
// every segment boundary (a parameter change of the system); never re-created per step. Not thread-safe: one
// Integrator per thread.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pdma/simulation/ode_system.hpp"

namespace pdma::simulation {

/// The Newton linear solver: dense LU (SUNDIALS dense) or sparse LU (KLU on the Jacobian's non-zero pattern).
enum class LinearSolverKind {
  automatic,  ///< sparse for systems of more than kSparseThreshold states, dense below
  dense,
  sparse,
};
/// Size from which `automatic` picks the sparse solver.
inline constexpr int kSparseThreshold = 100;

/// Solver settings; validate() throws std::invalid_argument naming the field.
struct IntegratorSettings {
  LinearSolverKind linear_solver = LinearSolverKind::automatic;
  double rtol = 1e-6;                ///< scalar relative tolerance
  double atol = 1e-8;                ///< absolute tolerance used for every state without an entry in atol_vector
  Eigen::VectorXd atol_vector;       ///< per-state absolute tolerances (empty: atol for all); same units as the states
  double max_step = 0.0;             ///< largest step (s); 0 = no limit
  double initial_step = 0.0;         ///< first step (s); 0 = CVODE's estimate
  long max_steps = 100000;           ///< steps allowed between two output times (CVodeSetMaxNumSteps)
  int max_order = 5;                 ///< BDF order limit, 1..5
  int worst_states = 5;              ///< states named in a failure message

  /// Throws std::invalid_argument naming the field unless every value is in range.
  void validate() const;
};

/// Cumulative solver counters (over all segments since construction or reset_stats()).
struct IntegratorStats {
  long steps = 0;                 ///< internal steps taken
  long rhs_evals = 0;             ///< f evaluations by the integrator (CVodeGetNumRhsEvals)
  long jac_evals = 0;             ///< Jacobian evaluations
  long lin_setups = 0;            ///< linear-solver setups (Newton matrix factorisations)
  long err_test_fails = 0;        ///< local error test failures
  long nonlin_iters = 0;          ///< Newton iterations
  long nonlin_conv_fails = 0;     ///< Newton convergence failures
  long reinits = 0;               ///< CVodeReInit calls (segments after the first)
  double last_step = 0.0;         ///< size of the last internal step (s)
  int last_order = 0;             ///< method order of the last step
};

/// A state and its weighted local error estimate |e_i| * w_i (w = 1 / (rtol |x_i| + atol_i)).
struct WorstState {
  int index = 0;
  std::string name;
  double value = 0.0;
  double weighted_error = 0.0;
};

/// A CVODE failure: the return flag name, the time reached, and the states with the largest weighted error.
class SolverError : public std::runtime_error {
 public:
  SolverError(std::string message, std::string flag, double time, std::vector<WorstState> worst);
  const std::string& flag() const noexcept { return flag_; }
  double time() const noexcept { return time_; }
  const std::vector<WorstState>& worst_states() const noexcept { return worst_; }

 private:
  std::string flag_;
  double time_;
  std::vector<WorstState> worst_;
};

/// Integrates an OdeSystem with CVODE. Usage: construct, reinit(t0, x0), advance(t) repeatedly (output times),
/// change the system's parameters, reinit(t, x()) at the boundary, advance again...
class Integrator {
 public:
  /// Builds context, vectors, solver memory, dense matrix and linear solver for `system` (kept by reference and
  /// must outlive the Integrator). The state starts at zero at t = 0 until reinit() is called.
  Integrator(OdeSystem& system, const IntegratorSettings& settings = {});
  ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  /// Starts a new segment at time t from state x (CVodeInit the first time, CVodeReInit afterwards). `t_stop` (if
  /// finite) is a hard stop the solver never steps past (the next segment boundary).
  void reinit(double t, const Eigen::Ref<const Eigen::VectorXd>& x,
              double t_stop = std::numeric_limits<double>::infinity());
  /// Integrates to `t_out` (> t()) and returns the state there. Throws SolverError on any CVODE failure; the
  /// state x() then holds the last successful solution and t() its time.
  const Eigen::VectorXd& advance(double t_out);

  double t() const noexcept { return t_; }
  const Eigen::VectorXd& x() const noexcept { return x_; }
  const IntegratorStats& stats() const noexcept { return stats_; }
  /// Restarts every counter at zero (the next stats() counts from here).
  void reset_stats();
  const IntegratorSettings& settings() const noexcept { return settings_; }
  OdeSystem& system() noexcept { return system_; }
  /// Whether the sparse (KLU) linear solver is in use.
  bool sparse() const noexcept;
  /// The state names of the system (cached at construction).
  const std::vector<std::string>& state_names() const noexcept { return names_; }

 private:
  struct Impl;
  void update_stats();
  [[noreturn]] void fail(int flag, const char* call);

  OdeSystem& system_;
  IntegratorSettings settings_;
  std::vector<std::string> names_;
  Eigen::VectorXd x_;
  double t_ = 0.0;
  IntegratorStats stats_;   // reported: accumulated since construction minus offset_
  IntegratorStats offset_;  // the accumulated counters at the last reset_stats()
  long reinit_count_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pdma::simulation
