// Internal: the small dense symmetric kernels behind every feasibility test and lambda_min of (33)-(34): the
// positive-definiteness test, the unpivoted LDL^T factorisation and its solve, shifted inverse iteration and the
// inverse of a positive definite matrix. Used by the exact solver, the heuristic solvers' workspace, the rate
// evaluator and the decoder (pdma::infer); not part of the public API.
//
// Storage: row-major N x N arrays; a kernel reads the lower triangle of its input (entry (i, j), j <= i, at
// a[i N + j]) unless it says otherwise. A factor in Storage::rows keeps D on the diagonal and the unit lower factor
// below it (L(i, q) at f[i N + q]); in Storage::columns the factor is stored by columns (L(i, q) at f[q N + i]) with
// the pivots in a separate array. The template argument NN > 0 fixes N at compile time (the caller's n is then
// ignored); NN = 0 reads it at run time. No kernel allocates, and the header needs only the standard library (the
// tolerance of the feasibility test is in tolerance.hpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

namespace pdma::pinning::detail {

/// Positive-definiteness test of the lower triangle of a row-major n x n matrix by a right-looking LDL^T
/// elimination in place (overwritten): true iff every pivot is > 0; stops at the first that is not. No square roots
/// and no divisions in the dependency chain; zero multipliers (most of a sparse Laplacian's) are skipped, which
/// changes no value.
template <int NN = 0>
inline bool ldl_positive_definite(double* a, int n_runtime) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  // Column i is read as c[l s]: in place (stride N), or for NN > 0 from a contiguous copy (stride 1), so the row
  // updates read it contiguously (vectorisable; the same operations on the same values, hence the same bits).
  [[maybe_unused]] double col[NN > 0 ? NN : 1];
  for (int i = 0; i < n; ++i) {
    const double d = a[i * n + i];
    if (!(d > 0.0)) return false;
    const double inv = 1.0 / d;
    const double* c = a + i;
    int s = n;
    if constexpr (NN > 0) {
      for (int l = i + 1; l < n; ++l) col[l] = a[l * n + i];
      c = col;
      s = 1;
    }
    for (int j = i + 1; j < n; ++j) {
      double* rj = a + j * n;
      const double f = c[j * s] * inv;
      if (f == 0.0) continue;
      for (int l = i + 1; l <= j; ++l) rj[l] -= f * c[l * s];
    }
  }
  return true;
}

/// Which pivots an LDL^T factorisation accepts: Pivots::positive stops at the first pivot <= 0 (a positive
/// definiteness test that also keeps the factor); Pivots::nonzero factors an indefinite matrix and stops only at a
/// zero or non-finite pivot (Sylvester's law of inertia then counts the negative eigenvalues).
enum class Pivots { positive, nonzero };

/// How the multipliers l_ji = a_ji / d_i are formed: Divide::reciprocal multiplies by 1 / d_i (one division per
/// pivot), Divide::exact divides (correctly rounded). The two differ in the last bit of some entries; each caller
/// keeps the one its recorded results were computed with (the heuristic solvers' Rayleigh iteration: exact).
enum class Divide { reciprocal, exact };

/// Unpivoted LDL^T of A - shift I (A symmetric, row-major, lower triangle read) into `f` in Storage::rows. Returns
/// the number of negative pivots (always 0 under Pivots::positive), or -1 when the rule stops the factorisation
/// (Pivots::positive: a pivot <= 0; Pivots::nonzero: a zero or non-finite pivot). `f` may be `a`.
template <int NN = 0, Pivots rule = Pivots::positive, Divide divide = Divide::reciprocal>
inline int ldlt_factor(const double* a, int n_runtime, double shift, double* f) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) f[i * n + j] = a[i * n + j];
    f[i * n + i] = a[i * n + i] - shift;
  }
  int negative = 0;
  // Column i as c[l s], from a contiguous copy for NN > 0 (as in ldl_positive_definite).
  [[maybe_unused]] double col[NN > 0 ? NN : 1];
  for (int i = 0; i < n; ++i) {
    const double d = f[i * n + i];
    if constexpr (rule == Pivots::positive) {
      if (!(d > 0.0)) return -1;
    } else {
      if (d == 0.0 || !std::isfinite(d)) return -1;
      negative += d < 0.0;
    }
    const double inv = 1.0 / d;
    const double* c = f + i;
    int s = n;
    if constexpr (NN > 0) {
      for (int l = i + 1; l < n; ++l) col[l] = f[l * n + i];
      c = col;
      s = 1;
    }
    for (int j = i + 1; j < n; ++j) {
      const double m = divide == Divide::exact ? c[j * s] / d : c[j * s] * inv;
      if (m == 0.0) continue;
      double* rj = f + j * n;
      for (int l = i + 1; l <= j; ++l) rj[l] -= m * c[l * s];
    }
    for (int j = i + 1; j < n; ++j) {
      if constexpr (divide == Divide::exact) {
        f[j * n + i] /= d;
      } else {
        f[j * n + i] *= inv;
      }
    }
  }
  return negative;
}

/// Where an LDL^T factor lives (see the file comment).
enum class Storage { rows, columns };

/// For a factor of ldlt_factor (Storage::rows): y <- D^{-1} L^{-1} y, the forward substitution and the division by
/// the pivots that ldlt_solve and ldlt_solve_by_rows share.
template <int NN = 0>
inline void ldlt_forward_rows(const double* f, int n_runtime, double* y) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  for (int i = 1; i < n; ++i) {
    double s = y[i];
    for (int q = 0; q < i; ++q) s -= f[i * n + q] * y[q];
    y[i] = s;
  }
  for (int i = 0; i < n; ++i) y[i] /= f[i * n + i];
}

/// Solves L D L^T y = x. Storage::rows: the factor of ldlt_factor in `f`, `d` unused. Storage::columns: L(i, q) at
/// f[q N + i] (i > q) and the pivots in `d`. Both run the same operations in the same order (forward substitution,
/// the division by the pivots, back substitution), so the same factor gives the same bits; each sweeps its storage
/// contiguously. `y` may be `x`.
template <int NN = 0, Storage storage = Storage::rows>
inline void ldlt_solve(const double* f, const double* d, int n_runtime, const double* x, double* y) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  if (y != x)
    for (int i = 0; i < n; ++i) y[i] = x[i];
  if constexpr (storage == Storage::rows) {
    ldlt_forward_rows<NN>(f, n, y);
    for (int i = n - 2; i >= 0; --i) {
      double s = y[i];
      for (int q = i + 1; q < n; ++q) s -= f[q * n + i] * y[q];
      y[i] = s;
    }
  } else {
    for (int q = 0; q < n; ++q) {
      const double* c = f + q * n;
      const double yq = y[q];
      for (int i = q + 1; i < n; ++i) y[i] -= c[i] * yq;
    }
    for (int i = n - 1; i >= 0; --i) {
      const double* c = f + i * n;
      double v = y[i] / d[i];
      for (int q = i + 1; q < n; ++q) v -= c[q] * y[q];
      y[i] = v;
    }
  }
}

/// Solves L D L^T y = x for a factor of ldlt_factor (Storage::rows) with the back substitution by rows of L, last
/// row first: once y_q is final, y_i -= L(q, i) y_q for every i < q, a contiguous update with no serial chain of
/// subtractions (ldlt_solve's column sweep adds each y_i's terms in the opposite order, in one dependent chain per
/// entry). Forward substitution and pivots by ldlt_forward_rows, as in ldlt_solve; the result differs from it in
/// the last bits. `y` may be `x`.
template <int NN = 0>
inline void ldlt_solve_by_rows(const double* f, int n_runtime, const double* x, double* y) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  if (y != x)
    for (int i = 0; i < n; ++i) y[i] = x[i];
  ldlt_forward_rows<NN>(f, n, y);
  for (int q = n - 1; q > 0; --q) {
    const double* fq = f + q * n;
    const double yq = y[q];
    for (int i = 0; i < q; ++i) y[i] -= fq[i] * yq;
  }
}

/// The start vector of the inverse iterations, unit length: a fixed vector with no special symmetry (a Laplacian's
/// eigenvectors are often sign patterns) and every entry positive (so every connected component has weight in it).
inline void iteration_start(int n, double* u) noexcept {
  double norm = 0.0;
  for (int i = 0; i < n; ++i) {
    u[i] = 1.0 + 0.618034 * static_cast<double>((i * 7) % 11) / 11.0;
    norm += u[i] * u[i];
  }
  norm = 1.0 / std::sqrt(norm);
  for (int i = 0; i < n; ++i) u[i] *= norm;
}

/// One step of inverse iteration once w = (A - sigma I)^{-1} u (u of unit length): w / |w| becomes the next u, and
/// since A w = sigma w + u / |w| for the normalised w, the Rayleigh quotient rq = sigma + (w . u) / |w| and the
/// residual r = |u - (w . u) w| / |w| follow without a product with A. False when |w| is zero or not finite.
inline bool iteration_step(int n, double sigma, double* u, double* w, double& rq, double& r) noexcept {
  double ww = 0.0;
  for (int i = 0; i < n; ++i) ww += w[i] * w[i];
  const double wn = std::sqrt(ww);
  if (!(wn > 0.0) || !std::isfinite(wn)) return false;
  const double inv = 1.0 / wn;
  double c = 0.0;
  for (int i = 0; i < n; ++i) {
    w[i] *= inv;
    c += w[i] * u[i];
  }
  double rr = 0.0;
  for (int i = 0; i < n; ++i) {
    const double e = u[i] - c * w[i];
    rr += e * e;
  }
  rq = sigma + c * inv;
  r = std::sqrt(rr) * inv;
  for (int i = 0; i < n; ++i) u[i] = w[i];
  return true;
}

/// lambda_min of A (symmetric, row-major, lower triangle read; A - lower I positive definite) by shifted inverse
/// iteration: each step solves (A - sigma I) w = u, u <- w / |w|; the Rayleigh quotient rq (>= lambda_min) and the
/// residual r = |A u - rq u| follow from the solve without a product with A (A u = sigma u + u_prev / |w|), and
/// [rq - r, rq + r] holds an eigenvalue. When the residual falls by less than 20x in a step the shift is raised to
/// rq - 2 r if A - (rq - 2 r) I still factors (a certified lower bound; a raise costs a factorisation, about three
/// steps). `certify`: stops at r <= 1e-11 max(1, rq) (|rq - lambda_min| <= r), or earlier at the bracket
/// certificate: once r <= 1e-6 max(1, rq) a factorisation of A - (rq - tol) I is tried, and if it succeeds
/// lambda_min lies in (rq - tol, rq]. Otherwise (a value that only ranks candidates): stops at r <= 1e-6 max(1, rq),
/// where rq is within ~r^2 / gap of the eigenvalue. Returns rq; NaN when 60 steps do not get there. `fa`, `fb`:
/// N x N scratch; `u`, `w`: N scratch.
template <int NN = 0>
inline double inverse_iteration(const double* a, int n_runtime, double lower, bool certify, double* fa, double* fb,
                                double* u, double* w) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  double sigma = lower;
  if (ldlt_factor<NN>(a, n, sigma, fa) < 0) return std::numeric_limits<double>::quiet_NaN();
  iteration_start(n, u);
  double prev_r = std::numeric_limits<double>::infinity();
  for (int it = 0; it < 60; ++it) {
    ldlt_solve_by_rows<NN>(fa, n, u, w);
    double rq = 0.0, r = 0.0;
    if (!iteration_step(n, sigma, u, w, rq, r)) return std::numeric_limits<double>::quiet_NaN();
    const double scale = std::max(1.0, std::abs(rq));
    if (!certify) {
      if (r <= 1e-6 * scale) return rq;
    } else {
      const double tol = 1e-11 * scale;
      if (r <= tol) return rq;
      // Bracket: rq >= lambda_min always; once r is small the Rayleigh quotient is accurate to ~r^2 / gap, so
      // A - (rq - tol) I usually factors, proving lambda_min > rq - tol: rq is then within tol as well.
      if (r <= 1e-6 * scale && ldlt_factor<NN>(a, n, rq - tol, fb) >= 0) return rq;
    }
    const double trial = rq - 2.0 * r;
    if (r > 0.05 * prev_r && trial > sigma && ldlt_factor<NN>(a, n, trial, fb) >= 0) {
      sigma = trial;
      std::swap(fa, fb);
    }
    prev_r = r;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

/// B = (A - shift I)^{-1} (A symmetric, row-major, lower triangle read; full B written, exactly symmetric) by the
/// symmetric sweep operator without pivoting, on the lower triangle of b: sweeping a block K of pivots (P = H_KK)
/// sets H_ij -= H_iK P^{-1} H_Kj (i, j not in K), H_iK = H_iK P^{-1}, H_KK = -P^{-1}, so that with the pivots K
/// swept H = [[-A_KK^{-1}, A_KK^{-1} A_KR], [A_RK A_KK^{-1}, A_RR - A_RK A_KK^{-1} A_KR]] and, all swept, H = -B.
/// The pivots go two at a time (P^{-1} from the 2 x 2 block's LDL^T), so each row is updated once per pair by two
/// multiply-adds per entry: N^3 / 2 multiply-adds on contiguous row prefixes in N^2 / 4 row passes; a row whose
/// H_iK is zero (most of them while the Laplacian's fill is low) is skipped. The pivots of the 2 x 2 LDL^T are those
/// of A's, so by Sylvester's law of inertia A - shift I has as many negative eigenvalues as negative pivots. Returns
/// that count, or -1 at the first pivot that is not above `floor` in magnitude or past `max_negatives` negative ones
/// (b is then partly swept, or with Padded untouched). `work`: 2 N scratch (unused with Padded). `Isa` (here and in
/// rank_one_inverse, add_sym_times) only makes an instantiation distinct: pdma::infer compiles a copy per
/// instruction set with an internal tag type. Padded (an even NN > 0, for 4- and 8-wide vectors): the same
/// operations in the same order (the same bits) on a copy whose rows are padded to a multiple of 8 entries, so each
/// row update runs over whole 8-entry blocks (the entries right of the diagonal it also writes are never read), with
/// the pivot columns gathered into contiguous arrays first.
template <int NN = 0, class Isa = void, bool Padded = false>
inline int inverse_sym_inertia(const double* a, int n_runtime, double shift, double* b, double* work,
                               int max_negatives, double floor) noexcept {
  static_assert(!Padded || (NN > 0 && NN % 2 == 0), "the padded sweep needs an even N fixed at compile time");
  const int n = NN > 0 ? NN : n_runtime;
  constexpr int kPad = Padded ? (NN + 7) / 8 * 8 : 1;
  // H's storage: b itself (row stride N), or the padded copy (row stride kPad).
  [[maybe_unused]] alignas(64) double pad[Padded ? NN * kPad : 1];
  [[maybe_unused]] alignas(64) double cols[Padded ? 4 * kPad : 1];
  double* const hm = Padded ? pad : b;
  const int s = Padded ? kPad : n;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) hm[i * s + j] = a[i * n + j];
    if constexpr (Padded)
      for (int j = i + 1; j < s; ++j) hm[i * s + j] = 0.0;
    hm[i * s + i] = a[i * n + i] - shift;
  }
  int seen = 0;
  // |d| > floor without a library call (a copy compiled for another instruction set must not emit one).
  const auto pivot_ok = [&](double d) { return (d > floor || -d > floor) && !(d < 0.0 && ++seen > max_negatives); };
  // t1_j, t2_j: row j of H_jK P^{-1} (zero at K, so that the row updates leave columns K alone); ck, cl: columns
  // k and l of the symmetric H (Padded).
  double* t1 = Padded ? cols : work;
  double* t2 = Padded ? cols + kPad : work + n;
  [[maybe_unused]] double* const ck = Padded ? cols + 2 * kPad : nullptr;
  [[maybe_unused]] double* const cl = Padded ? cols + 3 * kPad : nullptr;
  if constexpr (Padded)
    for (int j = n; j < s; ++j) ck[j] = cl[j] = 0.0;
  const auto h = [&](int i, int j) { return i >= j ? hm[i * s + j] : hm[j * s + i]; };
  int k = 0;
  for (; k + 1 < n; k += 2) {
    const int l = k + 1;
    const double d1 = hm[k * s + k];
    if (!pivot_ok(d1)) return -1;
    const double inv1 = 1.0 / d1;
    const double r = hm[l * s + k] * inv1;
    const double d2 = hm[l * s + l] - r * hm[l * s + k];
    if (!pivot_ok(d2)) return -1;
    const double q11 = 1.0 / d2, q01 = -r * q11, q00 = inv1 + r * r * q11;  // P^{-1}
    if constexpr (Padded) {
      // H's lower triangle read by rows left of the block, by columns below it.
      for (int j = 0; j < k; ++j) ck[j] = hm[k * s + j], cl[j] = hm[l * s + j];
      ck[k] = hm[k * s + k], cl[k] = ck[l] = hm[l * s + k], cl[l] = hm[l * s + l];
      for (int j = l + 1; j < n; ++j) ck[j] = hm[j * s + k], cl[j] = hm[j * s + l];
      for (int j = 0; j < s; ++j) {
        t1[j] = q00 * ck[j] + q01 * cl[j];
        t2[j] = q01 * ck[j] + q11 * cl[j];
      }
    } else {
      for (int j = 0; j < n; ++j) {
        const double hk = h(j, k), hl = h(j, l);
        t1[j] = q00 * hk + q01 * hl;
        t2[j] = q01 * hk + q11 * hl;
      }
    }
    t1[k] = t1[l] = t2[k] = t2[l] = 0.0;
    // Rows k and l are rewritten below; m1 = H_ik, m2 = H_il are read before row i changes.
    for (int i = 0; i < n; ++i) {
      if (i == k || i == l) continue;
      double* hi = hm + i * s;
      const double m1 = Padded ? ck[i] : h(i, k), m2 = Padded ? cl[i] : h(i, l);
      if (m1 == 0.0 && m2 == 0.0) continue;
      if constexpr (Padded) {
        for (int j0 = 0; j0 <= i; j0 += 8)
          for (int j = j0; j < j0 + 8; ++j) hi[j] -= m1 * t1[j] + m2 * t2[j];
      } else {
        for (int j = 0; j <= i; ++j) hi[j] -= m1 * t1[j] + m2 * t2[j];
      }
    }
    for (int j = 0; j < k; ++j) hm[k * s + j] = t1[j], hm[l * s + j] = t2[j];
    for (int j = l + 1; j < n; ++j) hm[j * s + k] = t1[j], hm[j * s + l] = t2[j];
    hm[k * s + k] = -q00;
    hm[l * s + k] = -q01;
    hm[l * s + l] = -q11;
  }
  if (k < n) {  // odd N (never Padded): the last pivot alone
    const double d = hm[k * s + k];
    if (!pivot_ok(d)) return -1;
    const double inv = 1.0 / d;
    for (int j = 0; j < k; ++j) t1[j] = hm[k * s + j] * inv;
    for (int i = 0; i < k; ++i) {
      double* hi = hm + i * s;
      const double m = hm[k * s + i];
      if (m == 0.0) continue;
      for (int j = 0; j <= i; ++j) hi[j] -= m * t1[j];
    }
    for (int j = 0; j < k; ++j) hm[k * s + j] = t1[j];
    hm[k * s + k] = -inv;
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) b[j * n + i] = b[i * n + j] = -hm[i * s + j];
    b[i * n + i] = -hm[i * s + i];
  }
  return seen;
}

/// inverse_sym_inertia() with exactly `negatives` negative pivots: true iff the count is `negatives`.
template <int NN = 0>
inline bool inverse_sym(const double* a, int n_runtime, double shift, double* b, double* work, int negatives,
                        double floor) noexcept {
  return inverse_sym_inertia<NN>(a, n_runtime, shift, b, work, negatives, floor) == negatives;
}

/// inverse_sym() of a positive definite A - shift I: false unless every pivot is positive.
template <int NN = 0>
inline bool inverse_spd(const double* a, int n_runtime, double shift, double* b, double* work) noexcept {
  return inverse_sym<NN>(a, n_runtime, shift, b, work, 0, 0.0);
}

/// K = A^{-1} (N x N, row-major, symmetric) becomes (A + sigma e_j e_j^T)^{-1} = K + k k^T / den, k = K e_j and
/// den = -1/sigma - K_jj (Sherman-Morrison; for a pin of gain C added sigma = C, removed sigma = -C). Entry (i, c)
/// gains (k_i k_c) (1 / den), the same product for (c, i), so K stays exactly symmetric. The caller guards den against
/// cancellation (|den| small next to 1/|sigma| + |K_jj|). `work`: N scratch.
template <int NN = 0, class Isa = void>
inline void rank_one_inverse(double* k, int n_runtime, int j, double den, double* work) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  for (int c = 0; c < n; ++c) work[c] = k[j * n + c];
  const double scale = 1.0 / den;
  for (int i = 0; i < n; ++i) {
    const double ti = work[i];
    if (ti == 0.0) continue;
    double* ki = k + i * n;
    for (int c = 0; c < n; ++c) ki[c] += (ti * work[c]) * scale;
  }
}

/// y += A x for A symmetric (N x N, row-major) as a sum of A's rows, four per pass over y: independent multiply-adds
/// across y instead of a serial dot product per entry (each y_i sums its terms in row order).
template <int NN = 0, class Isa = void>
inline void add_sym_times(const double* a, int n_runtime, const double* x, double* y) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  int j = 0;
  for (; j + 3 < n; j += 4) {
    const double* a0 = a + j * n;
    const double *a1 = a0 + n, *a2 = a1 + n, *a3 = a2 + n;
    const double x0 = x[j], x1 = x[j + 1], x2 = x[j + 2], x3 = x[j + 3];
    for (int i = 0; i < n; ++i) y[i] = (((y[i] + a0[i] * x0) + a1[i] * x1) + a2[i] * x2) + a3[i] * x3;
  }
  for (; j < n; ++j) {
    const double* aj = a + j * n;
    const double xj = x[j];
    for (int i = 0; i < n; ++i) y[i] += aj[i] * xj;
  }
}

}  // namespace pdma::pinning::detail
