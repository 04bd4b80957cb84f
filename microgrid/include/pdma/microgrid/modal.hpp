// Small-signal analysis (paper Section III): A = df/dx at a steady state x0, its eigenvalues, eigenvectors and
// participation factors, and a parameter sweep (root locus).
//
// The frozen states of Model::frozen_states() are removed before the eigen-decomposition: the reference DG's
// delta (its derivative is identically 0 because the common frame is its own frame; kept it would add an exact
// zero eigenvalue with no dynamics — the "reference-angle mode") and, under primary control, the constant set
// points omega_nl, V_nl (m exact zeros each). A is the Jacobian restricted to the remaining states.
//
// Normalisation: right eigenvectors v_i (columns of V) have unit 2-norm; left eigenvectors are the rows of
// W = V^-1, so W A = Lambda W and W V = I. Participation of state k in mode i: p_ki = |V_ki W_ik|, normalised so that
// sum_k p_ki = 1. A is balanced (diagonal similarity, Parlett-Reinsch) before the QR iterations: its entries span
// ~1e9 (rN / L of the shortest lines) down to ~1.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "pdma/microgrid/model.hpp"

namespace pdma::microgrid {

/// Modal analysis of a model at a state: configure, compute(), then the getters.
class ModalAnalysis {
 public:
  /// Configures the analysis at x0 (normally an equilibrium; not checked here).
  ModalAnalysis(const Model& model, Eigen::VectorXd x0);
  /// Linearises and decomposes. Throws std::runtime_error if the QR iterations fail.
  void compute();
  bool computed() const { return computed_; }

  /// The reduced state matrix A (size() x size()).
  const Eigen::MatrixXd& state_matrix() const { return A_; }
  /// Number of modes (retained states).
  int size() const { return static_cast<int>(A_.rows()); }
  /// Names of the retained states (rows of A).
  const std::vector<std::string>& state_names() const { return names_; }
  /// Model indices of the retained states.
  const std::vector<int>& retained_states() const { return keep_; }
  /// Model indices of the removed (frozen) states.
  const std::vector<int>& removed_states() const { return removed_; }
  /// Names of the removed (frozen) states.
  const std::vector<std::string>& removed_state_names() const { return removed_names_; }
  /// Eigenvalues [1/s], sorted by decreasing real part (ties: increasing imaginary part).
  const Eigen::VectorXcd& eigenvalues() const { return lambda_; }
  /// Damped frequency |Im lambda| / (2 pi) [Hz].
  Eigen::VectorXd frequencies_hz() const;
  /// Damping ratio -Re lambda / |lambda| (1 for a real negative eigenvalue).
  Eigen::VectorXd damping_ratios() const;
  /// Right eigenvectors, columns in eigenvalue order, unit 2-norm.
  const Eigen::MatrixXcd& right_eigenvectors() const { return V_; }
  /// Left eigenvectors as rows of V^-1.
  const Eigen::MatrixXcd& left_eigenvectors() const { return W_; }
  /// Participation factors, states x modes, columns summing to 1.
  const Eigen::MatrixXd& participation_factors() const { return part_; }
  /// The `count` states that participate most in mode i, largest first.
  std::vector<std::pair<std::string, double>> dominant_states(int mode, int count) const;
  /// Largest real part of any eigenvalue.
  double max_real_part() const;

 private:
  const Model* model_;
  Eigen::VectorXd x0_;
  bool computed_ = false;
  Eigen::MatrixXd A_;
  std::vector<int> keep_, removed_;
  std::vector<std::string> names_, removed_names_;
  Eigen::VectorXcd lambda_;
  Eigen::MatrixXcd V_, W_;
  Eigen::MatrixXd part_;
};

/// Eigenvalues of a real matrix after balancing (no vectors), sorted as in ModalAnalysis.
Eigen::VectorXcd balanced_eigenvalues(const Eigen::MatrixXd& A);

/// Which parameter a sweep scales.
enum class SweepParameter { mp, nq, omega_c, load, CP, C_omega, Cv };
/// Parses "mp", "nq", "omega_c", "load", "CP", "C_omega", "Cv"; throws std::invalid_argument otherwise.
SweepParameter parse_sweep_parameter(const std::string& s);
std::string to_string(SweepParameter p);

/// A sweep: every DG's (or load's, or the secondary gain's) value times factor, factor from `from` to `to`.
struct SweepOptions {
  SweepParameter parameter = SweepParameter::mp;
  double from = 0.5, to = 2.0;
  int steps = 16;                       ///< number of factors (>= 2), evenly spaced
  ControlMode mode = ControlMode::Secondary;
  void validate() const;
};

/// One point of a sweep. A point whose power flow or equilibrium fails is kept with ok = false.
struct SweepPoint {
  double factor = 1.0;
  bool ok = false;
  std::string message;
  Eigen::VectorXcd eigenvalues;
  double max_real = 0.0;
};

/// Root locus: for each factor, power flow -> x0 -> eigenvalues.
std::vector<SweepPoint> sweep_modes(const Case& c, const SweepOptions& opt);

/// The case with one parameter scaled (the same transformation sweep_modes() applies).
Case scaled_case(const Case& c, SweepParameter p, double factor);

}  // namespace pdma::microgrid
