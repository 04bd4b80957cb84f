// The dense kernels of detail/ldlt.hpp: the compile-time-size paths (NN > 0, which read column i from a contiguous
// copy) against the run-time-size path bit for bit, and the inverse against a Gauss-Jordan elimination written
// out plainly (row k scaled, then column k cleared from every other row before its update) bit for bit and against
// the product with the matrix.
#include <gtest/gtest.h>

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

// (A - shift I)^{-1} by Gauss-Jordan as the kernel documents it: row k divided by the pivot (its own entry
// replaced by 1 first), then for every other row i with m = B(i, k): B(i, k) = 0, row i -= m row k.
bool reference_inverse(const std::vector<double>& a, int n, double shift, std::vector<double>& b) {
  b = a;
  for (int i = 0; i < n; ++i) b[i * n + i] -= shift;
  for (int k = 0; k < n; ++k) {
    const double p = b[k * n + k];
    if (!(p > 0.0)) return false;
    const double ip = 1.0 / p;
    b[k * n + k] = 1.0;
    for (int l = 0; l < n; ++l) b[k * n + l] *= ip;
    for (int i = 0; i < n; ++i) {
      const double m = b[i * n + k];
      if (i == k || m == 0.0) continue;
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
  for (const double shift : {-0.5, 0.05, 0.2}) {
    std::vector<double> ref, b0(a.size()), b1(a.size());
    const bool ok = reference_inverse(a, n, shift, ref);
    ASSERT_EQ(detail::inverse_spd<0>(a.data(), n, shift, b0.data()), ok);
    ASSERT_EQ(detail::inverse_spd<NN>(a.data(), n, shift, b1.data()), ok);
    if (!ok) continue;
    // Bits, with -0 and +0 counted equal (the kernel writes -(m x) where the reference writes 0 - m x).
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(b0[k], ref[k]) << k;
      EXPECT_EQ(b1[k], ref[k]) << k;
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

}  // namespace

TEST(DenseKernels, FixedSizeFactorisationsGiveTheRunTimeSizeBits) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    check_factorisations<10>(seed);
    check_factorisations<30>(100 + seed);
  }
}

TEST(DenseKernels, InverseIsTheGaussJordanEliminationBitForBit) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    check_inverse<10>(seed);
    check_inverse<30>(200 + seed);
  }
}
