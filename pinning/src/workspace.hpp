// Internal: per-solve workspace shared by the heuristic solvers (GA, greedy, degree). Not installed.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "pdma/pinning/detail/ldlt.hpp"
#include "pdma/pinning/detail/tolerance.hpp"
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
      return ldl_positive_definite(a, n_);
    }
    fill(s, shift_);
    llt_.compute(m_);
    return llt_.info() == Eigen::Success;
  }

  /// lambda_min(L + C Psi_S) > sigma, by one positive-definiteness test (no eigen-solve).
  bool better_than(const std::uint8_t* s, double sigma) {
    ++evaluations_;
    fill(s, sigma);
    if (n_ <= 48) {
      double* a = buf_.data();
      for (int i = 0; i < n_; ++i)
        for (int j = 0; j <= i; ++j) a[static_cast<std::size_t>(i) * n_ + j] = m_(i, j);
      return ldl_positive_definite(a, n_);
    }
    llt_.compute(m_);
    return llt_.info() == Eigen::Success;
  }

  /// lambda_min(L + C Psi_S). For a set known to be feasible (lambda_min >= shift()), a certified Rayleigh-quotient
  /// iteration is used (see certified_lambda); otherwise, or when it cannot certify, the eigen-solver.
  double lambda_min(const std::uint8_t* s, bool known_feasible = false) {
    ++evaluations_;
    if (known_feasible && n_ > 1) {
      const double lam = certified_lambda(s);
      if (lam > 0.0) return lam;
    }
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
  // lambda_min of a feasible set to ~1e-14 (relative), or -1 when not certified. Inverse iteration with the
  // LDL^T factor of M - 0.999 shift I (positive definite for a feasible set), then Rayleigh-quotient iteration;
  // every Rayleigh quotient bounds lambda_min from above, and a positive-definite M - rho (1 - 1e-14) I bounds it
  // from below.
  double certified_lambda(const std::uint8_t* s) {
    const int n = n_;
    fill(s, 0.0);
    x_.resize(n);
    y_.resize(n);
    if (!factor(shift_ * 0.999)) return -1.0;
    for (int i = 0; i < n; ++i) x_[i] = 1.0 / std::sqrt(static_cast<double>(n));
    for (int it = 0; it < 3; ++it) {
      solve();
      if (!normalise()) return -1.0;
    }
    double rho = rayleigh();
    for (int it = 0; it < 8; ++it) {
      if (!factor(rho)) break;
      solve();
      if (!normalise()) break;
      const double next = rayleigh();
      const bool settled = std::abs(next - rho) <= 1e-15 * std::abs(rho);
      rho = std::min(rho, next);
      if (settled) break;
    }
    if (!factor(rho * (1.0 - 1e-14)) || !positive_) return -1.0;
    return rho;
  }

  // Unpivoted LDL^T of m_ - sigma I into buf_ (detail::ldlt_factor: Pivots::nonzero, Divide::exact); false on a zero or
  // non-finite pivot; positive_ tells whether every pivot was > 0. m_ is symmetric, so its column-major storage
  // read row-major is the same matrix.
  bool factor(double sigma) {
    const int negative = ldlt_factor<0, Pivots::nonzero, Divide::exact>(m_.data(), n_, sigma, buf_.data());
    positive_ = negative == 0;
    return negative >= 0;
  }

  // y = (L D L^T)^{-1} x with the factor in buf_.
  void solve() { ldlt_solve(buf_.data(), nullptr, n_, x_.data(), y_.data()); }

  bool normalise() {
    double yy = 0.0;
    for (double v : y_) yy += v * v;
    if (!(yy > 0.0) || !std::isfinite(yy)) return false;
    const double inv = 1.0 / std::sqrt(yy);
    for (int i = 0; i < n_; ++i) x_[i] = y_[i] * inv;
    return true;
  }

  double rayleigh() const {
    double q = 0.0;
    for (int i = 0; i < n_; ++i) {
      double row = 0.0;
      for (int j = 0; j < n_; ++j) row += m_(i, j) * x_[j];
      q += x_[i] * row;
    }
    return q;
  }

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
  std::vector<double> x_, y_;
  bool positive_ = false;
};

}  // namespace pdma::pinning::detail
