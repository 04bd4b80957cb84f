// The dense kernels of detail/ldlt.hpp: the compile-time-size paths (NN > 0, which read column i from a contiguous
// copy) against the run-time-size path bit for bit; the inverse (a symmetric sweep) against a Gauss-Jordan
// elimination written out plainly and against the product with the matrix, and between eigenvalues against an
// eigen-solver's inertia; the row-wise solve against ldlt_solve and the residual.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "pdma/pinning/detail/ldlt.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/topology.hpp"

using namespace pdma::pinning;

namespace {

// L + diag(pins) of a random degraded small-world graph, row-major (a Laplacian with some pins: the kernels' input).
std::vector<double> pinned_laplacian(int n, std::uint64_t seed) {
  Rng rng(seed);
  const Graph g = watts_strogatz(n, 4, 0.3, rng);
  std::vector<double> a(static_cast<std::size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) {
    a[i * n + i] = g.degree(i) + (rng.uniform01() < 0.4 ? 1.0 : 0.0);
    for (int j = 0; j < n; ++j)
      if (j != i && g.has_edge(i, j)) a[i * n + j] = -1.0;
  }
  return a;
}

bool same_bits(const std::vector<double>& x, const std::vector<double>& y) {
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(double)) == 0;
}

template <int NN>
void check_factorisations(std::uint64_t seed) {
  const int n = NN;
  const std::vector<double> a = pinned_laplacian(n, seed);
  // Shifts that leave the matrix positive definite, near-singular and indefinite (a few negative pivots).
  for (const double shift : {-0.5, 0.05, 0.3, 0.9, 2.5}) {
    std::vector<double> f0(a.size()), f1(a.size());
    const int r0 = detail::ldlt_factor<0, detail::Pivots::nonzero>(a.data(), n, shift, f0.data());
    const int r1 = detail::ldlt_factor<NN, detail::Pivots::nonzero>(a.data(), n, shift, f1.data());
    EXPECT_EQ(r0, r1) << "shift " << shift;
    EXPECT_TRUE(same_bits(f0, f1)) << "shift " << shift;
    using detail::Divide, detail::Pivots;
    const int q0 = detail::ldlt_factor<0, Pivots::nonzero, Divide::exact>(a.data(), n, shift, f0.data());
    const int q1 = detail::ldlt_factor<NN, Pivots::nonzero, Divide::exact>(a.data(), n, shift, f1.data());
    EXPECT_EQ(q0, q1);
    EXPECT_TRUE(same_bits(f0, f1)) << "exact division, shift " << shift;
    const int p0 = detail::ldlt_factor<0>(a.data(), n, shift, f0.data());
    const int p1 = detail::ldlt_factor<NN>(a.data(), n, shift, f1.data());
    EXPECT_EQ(p0, p1);
    if (p0 >= 0) {
      EXPECT_TRUE(same_bits(f0, f1));
    }
    std::vector<double> m0(a.size()), m1(a.size());
    for (std::size_t k = 0; k < a.size(); ++k) m0[k] = m1[k] = a[k] - ((k % (n + 1)) == 0 ? shift : 0.0);
    EXPECT_EQ(detail::ldl_positive_definite<0>(m0.data(), n), detail::ldl_positive_definite<NN>(m1.data(), n));
    EXPECT_TRUE(same_bits(m0, m1)) << "shift " << shift;
  }
}

// (A - shift I)^{-1} by Gauss-Jordan elimination on the full matrix: row k divided by the pivot, then column k
// cleared from every other row (an independent reference: N^3 operations in another order).
bool reference_inverse(const std::vector<double>& a, int n, double shift, std::vector<double>& b) {
  b = a;
  for (int i = 0; i < n; ++i) b[i * n + i] -= shift;
  for (int k = 0; k < n; ++k) {
    const double p = b[k * n + k];
    if (!(p > 0.0)) return false;
    b[k * n + k] = 1.0;
    for (int l = 0; l < n; ++l) b[k * n + l] /= p;
    for (int i = 0; i < n; ++i) {
      const double m = b[i * n + k];
      if (i == k) continue;
      b[i * n + k] = 0.0;
      for (int l = 0; l < n; ++l) b[i * n + l] -= m * b[k * n + l];
    }
  }
  return true;
}

template <int NN>
void check_inverse(std::uint64_t seed) {
  const int n = NN;
  const std::vector<double> a = pinned_laplacian(n, seed);
  for (const double shift : {-0.5, 0.05, 0.2, 1e3}) {
    std::vector<double> ref, b0(a.size()), b1(a.size()), work(2 * n);
    const bool ok = reference_inverse(a, n, shift, ref);
    ASSERT_EQ(detail::inverse_spd<0>(a.data(), n, shift, b0.data(), work.data()), ok) << "shift " << shift;
    ASSERT_EQ(detail::inverse_spd<NN>(a.data(), n, shift, b1.data(), work.data()), ok) << "shift " << shift;
    if (!ok) continue;
    EXPECT_TRUE(same_bits(b0, b1)) << "shift " << shift;
    double scale = 0.0;
    for (const double v : ref) scale = std::max(scale, std::abs(v));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        EXPECT_EQ(b1[i * n + j], b1[j * n + i]) << i << ", " << j;  // exactly symmetric
        EXPECT_NEAR(b1[i * n + j], ref[i * n + j], 1e-13 * scale) << i << ", " << j;
      }
    // (A - shift I) B = I to rounding.
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        double s = 0.0;
        for (int l = 0; l < n; ++l) s += (a[i * n + l] - (i == l ? shift : 0.0)) * b1[l * n + j];
        EXPECT_NEAR(s, i == j ? 1.0 : 0.0, 1e-10);
      }
  }
}

// inverse_sym between eigenvalues: at a shift with q eigenvalues of A below it (an eigen-solver's count), the sweep
// succeeds when asked for q negative pivots and for no other count, gives the run-time-size bits at the fixed size
// (and, N even, in its padded form), and (A - shift I) B = I to rounding relative to |B|; a floor above every pivot
// refuses it.
template <int NN>
void check_indefinite_inverse(std::uint64_t seed) {
  const int n = NN;
  const std::vector<double> a = pinned_laplacian(n, seed);
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) m(i, j) = a[i * n + j];
  const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m, Eigen::EigenvaluesOnly).eigenvalues();
  for (int q = 0; q <= 3; ++q) {
    const double shift = q == 0 ? ev(0) - 0.5 : 0.5 * (ev(q - 1) + ev(q));
    if (q > 0 && !(ev(q) - ev(q - 1) > 1e-6)) continue;  // no room between a repeated pair
    std::vector<double> b0(a.size()), b1(a.size()), work(2 * n);
    for (const int wrong : {q - 1, q + 1}) {
      if (wrong >= 0) {
        EXPECT_FALSE(detail::inverse_sym<NN>(a.data(), n, shift, b1.data(), work.data(), wrong, 0.0));
      }
    }
    EXPECT_FALSE(detail::inverse_sym<NN>(a.data(), n, shift, b1.data(), work.data(), q, 1e300));
    ASSERT_TRUE(detail::inverse_sym<0>(a.data(), n, shift, b0.data(), work.data(), q, 0.0)) << "q " << q;
    ASSERT_TRUE(detail::inverse_sym<NN>(a.data(), n, shift, b1.data(), work.data(), q, 0.0)) << "q " << q;
    EXPECT_TRUE(same_bits(b0, b1)) << "q " << q;
    if constexpr (NN % 2 == 0) {  // the padded copy: the same count and bits, the same refusals
      std::vector<double> b2(a.size());
      EXPECT_EQ((detail::inverse_sym_inertia<NN, void, true>(a.data(), n, shift, b2.data(), nullptr, n, 1e300)), -1);
      if (q > 0) {
        EXPECT_EQ((detail::inverse_sym_inertia<NN, void, true>(a.data(), n, shift, b2.data(), nullptr, q - 1, 0.0)),
                  -1);
      }
      ASSERT_EQ((detail::inverse_sym_inertia<NN, void, true>(a.data(), n, shift, b2.data(), nullptr, n, 0.0)), q);
      EXPECT_TRUE(same_bits(b0, b2)) << "q " << q;
    }
    // The residual of an inverse by unpivoted LDL^T of an indefinite matrix grows with its pivots, not only with
    // eps cond: at most 9.7e-13 on these matrices in the portable build, 2.4e-12 in the -march=native one (q = 2).
    double scale = 0.0;
    for (const double v : b1) scale = std::max(scale, std::abs(v));
    const double tol = 1e-11 * std::max(1.0, scale);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        EXPECT_EQ(b1[i * n + j], b1[j * n + i]) << i << ", " << j;
        double s = 0.0;
        for (int l = 0; l < n; ++l) s += (a[i * n + l] - (i == l ? shift : 0.0)) * b1[l * n + j];
        EXPECT_NEAR(s, i == j ? 1.0 : 0.0, tol) << "q " << q << ": " << i << ", " << j;
      }
  }
}

// ldlt_solve_by_rows: the run-time and compile-time sizes give the same bits, the result is ldlt_solve's to
// rounding and solves (A - shift I) y = x.
template <int NN>
void check_solve_by_rows(std::uint64_t seed) {
  const int n = NN;
  const std::vector<double> a = pinned_laplacian(n, seed);
  std::vector<double> f(a.size()), x(n), y0(n), y1(n), yr(n);
  for (int i = 0; i < n; ++i) x[i] = 1.0 + 0.37 * ((i * 5) % 7) - 0.5 * (i % 3);
  for (const double shift : {-0.5, 0.05}) {
    ASSERT_EQ(detail::ldlt_factor<NN>(a.data(), n, shift, f.data()), 0) << "shift " << shift;
    detail::ldlt_solve_by_rows<0>(f.data(), n, x.data(), y0.data());
    detail::ldlt_solve_by_rows<NN>(f.data(), n, x.data(), y1.data());
    detail::ldlt_solve<NN>(f.data(), nullptr, n, x.data(), yr.data());
    EXPECT_TRUE(same_bits(y0, y1)) << "shift " << shift;
    double scale = 0.0;
    for (const double v : yr) scale = std::max(scale, std::abs(v));
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(y1[i], yr[i], 1e-13 * scale) << i;
      double r = -x[i];
      for (int l = 0; l < n; ++l) r += (a[i * n + l] - (i == l ? shift : 0.0)) * y1[l];
      EXPECT_NEAR(r, 0.0, 1e-11 * scale) << i;
    }
  }
}

// rank_one_inverse: from K = (A - shift I)^{-1}, a pin added (+C e_j e_j^T) or removed (-C) is the sweep's inverse of
// the changed matrix to rounding, with exactly symmetric results and the run-time size's bits; a pin removed and
// added again returns to K.
template <int NN>
void check_rank_one_inverse(std::uint64_t seed) {
  const int n = NN;
  const double c = 1.5, shift = 0.05;
  std::vector<double> a = pinned_laplacian(n, seed);
  std::vector<double> k(a.size()), ref(a.size()), work(2 * n);
  ASSERT_TRUE(detail::inverse_spd<NN>(a.data(), n, shift, k.data(), work.data()));
  for (const int j : {0, n / 2, n - 1}) {
    const double sign = a[j * n + j] >= c + 1.0 ? -1.0 : 1.0;  // remove the pin only where the diagonal stays >= 1
    std::vector<double> k0 = k, k1 = k;
    const double den = -1.0 / (sign * c) - k[j * n + j];
    detail::rank_one_inverse<0>(k0.data(), n, j, den, work.data());
    detail::rank_one_inverse<NN>(k1.data(), n, j, den, work.data());
    EXPECT_TRUE(same_bits(k0, k1)) << "j " << j;
    std::vector<double> b = a;
    b[j * n + j] += sign * c;
    const int negatives = static_cast<int>(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(
                                               Eigen::Map<Eigen::MatrixXd>(b.data(), n, n) -
                                               shift * Eigen::MatrixXd::Identity(n, n))
                                               .eigenvalues()
                                               .unaryExpr([](double e) { return e < 0.0 ? 1.0 : 0.0; })
                                               .sum());
    ASSERT_TRUE(detail::inverse_sym<NN>(b.data(), n, shift, ref.data(), work.data(), negatives, 0.0)) << "j " << j;
    double scale = 0.0;
    for (const double v : ref) scale = std::max(scale, std::abs(v));
    for (int i = 0; i < n; ++i)
      for (int l = 0; l < n; ++l) {
        EXPECT_EQ(k1[i * n + l], k1[l * n + i]) << i << ", " << l;
        EXPECT_NEAR(k1[i * n + l], ref[i * n + l], 1e-12 * scale) << "j " << j << " (" << i << ", " << l << ")";
      }
    // And back: the inverse changed back by the opposite pin.
    detail::rank_one_inverse<NN>(k1.data(), n, j, 1.0 / (sign * c) - k1[j * n + j], work.data());
    for (int i = 0; i < n * n; ++i) EXPECT_NEAR(k1[i], k[i], 1e-12 * scale) << "j " << j << " entry " << i;
  }
}

}  // namespace

TEST(DenseKernels, RankOneInverseIsTheSweepOfTheChangedMatrix) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    check_rank_one_inverse<10>(600 + seed);
    check_rank_one_inverse<30>(700 + seed);
  }
}

TEST(DenseKernels, FixedSizeFactorisationsGiveTheRunTimeSizeBits) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    check_factorisations<10>(seed);
    check_factorisations<30>(100 + seed);
  }
}

TEST(DenseKernels, InverseIsExactlySymmetricAndGaussJordansToRounding) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    check_inverse<10>(seed);
    check_inverse<11>(100 + seed);  // odd: the sweep's last pivot alone
    check_inverse<30>(200 + seed);
  }
}

TEST(DenseKernels, IndefiniteInverseHasTheEigenSolversInertia) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    check_indefinite_inverse<10>(400 + seed);
    check_indefinite_inverse<11>(450 + seed);
    check_indefinite_inverse<30>(500 + seed);
  }
}

TEST(DenseKernels, RowWiseSolveIsTheColumnSweepsToRounding) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    check_solve_by_rows<10>(seed);
    check_solve_by_rows<30>(300 + seed);
  }
}
