// The certified decoder's double-precision kernels (pdma/pinning/detail/ldlt.hpp: the sweep that inverts
// L + C Psi_S - s I and counts its negative pivots, the Sherman-Morrison update of an inverse, y += A x; and the
// exchange search's scan of repairs), one copy per instruction set. Private to pdma::infer. The copies are compiled
// from the same templates with -ffp-contract=off (no fused multiply-add) and only the vector width differs, so their
// results are bit-identical across instruction sets and a wider copy is only faster.
#pragma once

namespace pdma::infer {
enum class ForwardKernel;  // pdma/infer/model.hpp (not included: the per-instruction-set files need nothing else)
}

namespace pdma::infer::detail {

struct InverseKernels {
  /// detail::inverse_sym_inertia, N = 30 fixed and any N.
  int (*sweep30)(const double* a, int n, double shift, double* b, double* work, int max_negatives,
                 double floor) noexcept = nullptr;
  int (*sweep)(const double* a, int n, double shift, double* b, double* work, int max_negatives,
               double floor) noexcept = nullptr;
  /// detail::rank_one_inverse, N = 30 fixed and any N.
  void (*rank_one30)(double* k, int n, int j, double den, double* work) noexcept = nullptr;
  void (*rank_one)(double* k, int n, int j, double den, double* work) noexcept = nullptr;
  /// detail::add_sym_times, any N.
  void (*add_sym_times)(const double* a, int n, const double* x, double* y) noexcept = nullptr;
  /// The exchange search's repair of dropping pins a and b (Decider::Impl::exchange_search): over the unpinned
  /// agents k < m, h_k = K_kk + (Z_bb w_ak^2 + 2 K_ab w_ak w_bk + Z_aa w_bk^2) / det (kd: K_kk, wa / wb: K_ka / K_kb,
  /// inv = 1 / det); returns the largest k with the least h_k below `bound`, or -1. `h`: m scratch.
  int (*exchange_pick)(const double* kd, const double* wa, const double* wb, int m, double zaa, double zbb, double kab,
                       double inv, double bound, double* h) noexcept = nullptr;
};

InverseKernels inverse_generic() noexcept;
#if defined(PDMA_INFER_X86_KERNELS)
InverseKernels inverse_avx2() noexcept;
InverseKernels inverse_avx512() noexcept;
#endif

/// The copy for instruction set `k` (automatic: generic).
InverseKernels inverse_kernels(ForwardKernel k) noexcept;

}  // namespace pdma::infer::detail
