// Internal: per-solve workspace shared by the heuristic solvers (GA, greedy, degree). Not installed.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "pdma/pinning/detail/cholesky.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::pinning::detail {

/// L of one graph with preallocated eigen-solver and Cholesky storage; counts evaluations.
class Workspace {
 public:
  Workspace(const Graph& g, const RateParams& p)
      : n_(g.n_agents()), p_(p), l_(g.laplacian()), m_(n_, n_), eig_(n_), llt_(n_),
        buf_(static_cast<std::size_t>(n_) * n_), shift_(feasibility_shift(p)) {}

  int n() const noexcept { return n_; }
  std::int64_t evaluations() const noexcept { return evaluations_; }

  /// rate(S) >= rho* (1 - 1e-12) by Cholesky of L + C Psi_S - mu* I.
  bool feasible(const std::uint8_t* s) {
    ++evaluations_;
    if (n_ <= 48) {
      double* a = buf_.data();
      for (int i = 0; i < n_; ++i)
        for (int j = 0; j <= i; ++j)
          a[static_cast<std::size_t>(i) * n_ + j] = l_(i, j) + (i == j ? (s[i] ? p_.pinning_gain : 0.0) - shift_ : 0.0);
      return cholesky_in_place(a, n_);
    }
    fill(s, shift_);
    llt_.compute(m_);
    return llt_.info() == Eigen::Success;
  }

  /// lambda_min(L + C Psi_S).
  double lambda_min(const std::uint8_t* s) {
    ++evaluations_;
    fill(s, 0.0);
    if (n_ == 1) return m_(0, 0);
    eig_.compute(m_, Eigen::EigenvaluesOnly);
    return eig_.eigenvalues()(0);
  }

  /// lambda_min and its unit eigenvector (into `v`).
  double lambda_min_vector(const std::uint8_t* s, Eigen::VectorXd& v) {
    ++evaluations_;
    fill(s, 0.0);
    if (n_ == 1) {
      v = Eigen::VectorXd::Ones(1);
      return m_(0, 0);
    }
    eig_.compute(m_, Eigen::ComputeEigenvectors);
    v = eig_.eigenvectors().col(0);
    return eig_.eigenvalues()(0);
  }

  double shift() const noexcept { return shift_; }

 private:
  void fill(const std::uint8_t* s, double shift) {
    m_ = l_;
    for (int i = 0; i < n_; ++i) m_(i, i) += (s[i] ? p_.pinning_gain : 0.0) - shift;
  }

  int n_;
  RateParams p_;
  Eigen::MatrixXd l_, m_;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
  std::vector<double> buf_;
  double shift_;
  std::int64_t evaluations_ = 0;
};

}  // namespace pdma::pinning::detail
