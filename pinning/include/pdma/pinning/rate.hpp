// Convergence rate of pinned consensus: rate(S) = Gc * lambda_min(L + C * Psi_S) (eq. 30), and the feasibility
// test of (33): rate(S) >= rho*, i.e. L + C*Psi_S - mu* I positive semidefinite with mu* = rho* / Gc.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "pdma/pinning/graph.hpp"

namespace pdma::pinning {

/// Gains of (30) and the target of (33). Defaults: the paper's Case 1 (Gc = 30, C = 1, rho* = 10, mu* = 1/3).
struct RateParams {
  double control_gain = 30.0;  ///< Gc (1/s): C_v = C_omega = C_P
  double pinning_gain = 1.0;   ///< C: C_gv = C_gomega (dimensionless)
  double rho_star = 10.0;      ///< rho* (1/s), the required convergence rate

  RateParams() = default;
  /// Throws std::invalid_argument naming the field unless every value is finite and > 0.
  RateParams(double control_gain, double pinning_gain, double rho_star);
  /// mu* = rho* / Gc: the required lambda_min.
  double mu_star() const noexcept { return rho_star / control_gain; }
};

/// A pinning set: sorted, distinct 0-based agent ids.
using PinSet = std::vector<int>;

/// lambda_min(L + C * Psi_S) by a symmetric eigen-solver. Throws std::invalid_argument on ids out of range.
double lambda_min(const Eigen::MatrixXd& laplacian, const PinSet& pins, double pinning_gain);
double lambda_min(const Graph& g, const PinSet& pins, double pinning_gain);
/// Gc * lambda_min(L + C * Psi_S).
double convergence_rate(const Graph& g, const PinSet& pins, const RateParams& params);

/// A proven lower bound on the optimal cardinality k* of (33)-(34): the sum over the connected components W of
/// max(ceil(mu* |W| / C), #{eigenvalues of L_W below mu*}). The first term is the Rayleigh quotient of W's indicator
/// (lambda_min <= C |S & W| / |W|), the second Weyl's inequality for a rank-q update (lambda_min(L_W + C Psi) <=
/// lambda_{q+1}(L_W) for q pins). Both hold with a relative slack 1e-9 that can only weaken them.
int cardinality_lower_bound(const Graph& g, const RateParams& params);

/// Allocation-free feasibility and rate checks on one N, for hot loops (solvers, certified inference).
/// Not thread-safe: one per thread (a copy owns workspaces of its own).
class RateEvaluator {
 public:
  RateEvaluator(int n_agents, const RateParams& params);
  /// Copies the Laplacian; the copy allocates its own workspaces.
  RateEvaluator(const RateEvaluator& other);
  RateEvaluator& operator=(const RateEvaluator& other);
  RateEvaluator(RateEvaluator&&) noexcept;
  RateEvaluator& operator=(RateEvaluator&&) noexcept;
  ~RateEvaluator();
  int n_agents() const noexcept { return n_; }
  const RateParams& params() const noexcept { return params_; }
  /// Loads a Laplacian (N x N) to test pinning sets against.
  void set_laplacian(const Eigen::Ref<const Eigen::MatrixXd>& laplacian);
  void set_graph(const Graph& g);
  /// rate(S) >= rho* (up to a relative 1e-12), by an LDL^T test of L + C Psi_S - mu* I (all pivots > 0).
  /// `pinned[i]` != 0 marks agent i. No heap allocation.
  bool feasible(const std::uint8_t* pinned);
  /// lambda_min(L + C Psi_S) (symmetric eigen-solver on preallocated storage).
  double lambda_min(const std::uint8_t* pinned);
  /// Gc * lambda_min.
  double rate(const std::uint8_t* pinned) { return params_.control_gain * lambda_min(pinned); }

 private:
  int n_;
  RateParams params_;
  Eigen::MatrixXd laplacian_;
  Eigen::MatrixXd work_;
  struct Impl;
  std::unique_ptr<Impl> impl_;  // eigen-solver and LDL^T workspaces
};

}  // namespace pdma::pinning
