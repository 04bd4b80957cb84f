// One instruction set's copy of the decoder's double-precision kernels (inverse.hpp), included with
// PDMA_INVERSE_NAME (the table's function name) defined. The templates are instantiated with a tag type of internal
// linkage, so this file's copies (compiled with its own -m flags) never stand in for another file's, and their
// bodies call no library function: a file compiled with -mavx512f must not emit an inline function the linker could
// pick for the rest of the program.
#include "inverse.hpp"

#include "pdma/pinning/detail/ldlt.hpp"

namespace pdma::infer::detail {
namespace {

struct Tag {};
namespace dk = pinning::detail;

#if defined(__AVX2__)
// dk::inverse_sym_inertia for an even N fixed at compile time, for 4- and 8-wide vectors: the same operations on
// the lower triangle in the same order (the same bits), on a copy whose rows are padded to a multiple of 8 entries,
// so each row update runs over whole 8-entry blocks (the entries right of the diagonal it also writes are never
// read), and the pivot columns gathered into contiguous arrays first. `work` unused; b untouched on refusal.
template <int NN>
int sweep_padded(const double* a, double shift, double* b, int max_negatives, double floor) noexcept {
  static_assert(NN > 0 && NN % 2 == 0);
  constexpr int n = NN, S = (NN + 7) / 8 * 8;
  alignas(64) double h[NN * S];
  alignas(64) double ck[S], cl[S], t1[S], t2[S];
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < S; ++j) h[i * S + j] = j < i ? a[i * n + j] : 0.0;
    h[i * S + i] = a[i * n + i] - shift;
  }
  for (int j = n; j < S; ++j) ck[j] = cl[j] = 0.0;
  int seen = 0;
  const auto pivot_ok = [&](double d) { return (d > floor || -d > floor) && !(d < 0.0 && ++seen > max_negatives); };
  for (int k = 0; k < n; k += 2) {
    const int l = k + 1;
    const double d1 = h[k * S + k];
    if (!pivot_ok(d1)) return -1;
    const double inv1 = 1.0 / d1;
    const double r = h[l * S + k] * inv1;
    const double d2 = h[l * S + l] - r * h[l * S + k];
    if (!pivot_ok(d2)) return -1;
    const double q11 = 1.0 / d2, q01 = -r * q11, q00 = inv1 + r * r * q11;  // P^{-1}
    // Columns k and l of the symmetric H (its lower triangle read by rows left of the block, by columns below).
    for (int j = 0; j < k; ++j) ck[j] = h[k * S + j], cl[j] = h[l * S + j];
    ck[k] = h[k * S + k], cl[k] = ck[l] = h[l * S + k], cl[l] = h[l * S + l];
    for (int j = l + 1; j < n; ++j) ck[j] = h[j * S + k], cl[j] = h[j * S + l];
    for (int j = 0; j < S; ++j) {
      t1[j] = q00 * ck[j] + q01 * cl[j];
      t2[j] = q01 * ck[j] + q11 * cl[j];
    }
    t1[k] = t1[l] = t2[k] = t2[l] = 0.0;
    for (int i = 0; i < n; ++i) {
      if (i == k || i == l) continue;
      double* hi = h + i * S;
      const double m1 = ck[i], m2 = cl[i];
      if (m1 == 0.0 && m2 == 0.0) continue;
      for (int j0 = 0; j0 <= i; j0 += 8)
        for (int j = j0; j < j0 + 8; ++j) hi[j] -= m1 * t1[j] + m2 * t2[j];
    }
    for (int j = 0; j < k; ++j) h[k * S + j] = t1[j], h[l * S + j] = t2[j];
    for (int j = l + 1; j < n; ++j) h[j * S + k] = t1[j], h[j * S + l] = t2[j];
    h[k * S + k] = -q00;
    h[l * S + k] = -q01;
    h[l * S + l] = -q11;
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) b[j * n + i] = b[i * n + j] = -h[i * S + j];
    b[i * n + i] = -h[i * S + i];
  }
  return seen;
}
#endif

int sweep30(const double* a, int n, double shift, double* b, double* work, int max_negatives, double floor) noexcept {
#if defined(__AVX2__)
  (void)n, (void)work;
  return sweep_padded<30>(a, shift, b, max_negatives, floor);
#else
  return dk::inverse_sym_inertia<30, Tag>(a, n, shift, b, work, max_negatives, floor);
#endif
}
int sweep(const double* a, int n, double shift, double* b, double* work, int max_negatives, double floor) noexcept {
  return dk::inverse_sym_inertia<0, Tag>(a, n, shift, b, work, max_negatives, floor);
}
void rank_one30(double* k, int n, int j, double den, double* work) noexcept {
  dk::rank_one_inverse<30, Tag>(k, n, j, den, work);
}
void rank_one(double* k, int n, int j, double den, double* work) noexcept {
  dk::rank_one_inverse<0, Tag>(k, n, j, den, work);
}
void add_sym_times(const double* a, int n, const double* x, double* y) noexcept {
  dk::add_sym_times<0, Tag>(a, n, x, y);
}

// The scores (independent per k, so they vectorise), their least value below `bound` by a minimum over one vector
// register's width (exact in any order; a NaN score is never chosen, as in a scan), then the last k that attains it.
#if defined(__AVX512F__)
constexpr int kPickWidth = 8;
#elif defined(__AVX2__)
constexpr int kPickWidth = 4;
#else
constexpr int kPickWidth = 2;
#endif
int exchange_pick(const double* __restrict kd, const double* __restrict wa, const double* __restrict wb, int m,
                  double zaa, double zbb, double kab, double inv, double bound, double* __restrict h) noexcept {
  for (int k = 0; k < m; ++k)
    h[k] = kd[k] + (zbb * wa[k] * wa[k] + 2.0 * kab * wa[k] * wb[k] + zaa * wb[k] * wb[k]) * inv;
  typedef double V __attribute__((vector_size(8 * kPickWidth)));
  V acc = V{} + bound;
  int k = 0;
  for (; k + kPickWidth <= m; k += kPickWidth) {
    V v;
    __builtin_memcpy(&v, h + k, sizeof v);
    acc = v < acc ? v : acc;
  }
  double least = bound;
  for (int q = 0; q < kPickWidth; ++q) least = acc[q] < least ? acc[q] : least;
  for (; k < m; ++k) least = h[k] < least ? h[k] : least;
  if (!(least < bound)) return -1;
  for (k = m - 1; h[k] != least; --k) {
  }
  return k;
}

}  // namespace

InverseKernels PDMA_INVERSE_NAME() noexcept {
  return {&sweep30, &sweep, &rank_one30, &rank_one, &add_sym_times, &exchange_pick};
}

}  // namespace pdma::infer::detail
