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

int sweep30(const double* a, int n, double shift, double* b, double* work, int max_negatives, double floor) noexcept {
  // 4- and 8-wide vectors: on rows padded to whole 8-entry blocks (the same bits).
#if defined(__AVX2__)
  return dk::inverse_sym_inertia<30, Tag, true>(a, n, shift, b, work, max_negatives, floor);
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
