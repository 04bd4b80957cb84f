// Internal: the dense Cholesky test behind every feasibility check (not part of the public API).
#pragma once

#include <cmath>

#include "pdma/pinning/rate.hpp"

namespace pdma::pinning::detail {

/// Relative tolerance of the feasibility test and of the tie rule: rate(S) >= rho* (1 - kRelTol) is feasible.
inline constexpr double kRelTol = 1e-12;

/// The shift of the feasibility test: mu* (1 - kRelTol), so that S is feasible iff L + C Psi_S - shift I is
/// positive definite.
inline double feasibility_shift(const RateParams& p) noexcept { return p.mu_star() * (1.0 - kRelTol); }

/// In-place Cholesky of the lower triangle of a row-major n x n matrix; true iff every pivot is > 0
/// (the matrix is positive definite). Stops at the first non-positive pivot.
inline bool cholesky_in_place(double* a, int n) noexcept {
  for (int i = 0; i < n; ++i) {
    double* ri = a + static_cast<long>(i) * n;
    for (int j = 0; j < i; ++j) {
      const double* rj = a + static_cast<long>(j) * n;
      double s = ri[j];
      for (int k = 0; k < j; ++k) s -= ri[k] * rj[k];
      ri[j] = s / rj[j];
    }
    double d = ri[i];
    for (int k = 0; k < i; ++k) d -= ri[k] * ri[k];
    if (!(d > 0.0)) return false;
    ri[i] = std::sqrt(d);
  }
  return true;
}

/// Positive-definiteness test by a right-looking LDL^T elimination of the lower triangle of a row-major n x n
/// matrix (overwritten): true iff every pivot is > 0. Same answer as cholesky_in_place (the pivots of LDL^T are the
/// squares of Cholesky's diagonal), but without square roots or divisions in the dependency chain.
inline bool ldl_positive_definite(double* a, int n) noexcept {
  for (int i = 0; i < n; ++i) {
    const double d = a[static_cast<long>(i) * n + i];
    if (!(d > 0.0)) return false;
    const double inv = 1.0 / d;
    for (int j = i + 1; j < n; ++j) {
      double* rj = a + static_cast<long>(j) * n;
      const double f = rj[i] * inv;
      for (int l = i + 1; l <= j; ++l) rj[l] -= f * a[static_cast<long>(l) * n + i];
    }
  }
  return true;
}

}  // namespace pdma::pinning::detail
