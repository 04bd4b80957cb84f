// Dense-layer kernels of Model::forward() (the single-sample pass over packed layers), one per instruction set.
// Private to pdma::infer. Every kernel does the same float operations in the same order for each output: the
// bias, then one multiply and one add per non-zero input in input order (no fused multiply-add: these files are
// compiled with -ffp-contract=off), then ReLU. Only the vector width differs, so the outputs are bit-identical
// across kernels and a wider kernel is only faster.
#pragma once

namespace pdma::infer::detail {

/// out[blk * block + j] = act(bias[blk * block + j] + sum_k x[k] w[(blk * in + k) * block + j]) for every block
/// blk < blocks and j < block, over the non-zero x[k] only in increasing k: they are first gathered into
/// nzv[t] = x[k_t], nzo[t] = k_t * block (a column offset, stored as a float: exact below 2^24); nzv and nzo hold
/// `in` floats each. `block` is 8, 16 or the kernel's wide_block.
using DenseFn = void (*)(const float* w, int in, int blocks, int block, const float* x, float* nzv, float* nzo,
                         const float* bias, bool relu, float* out) noexcept;

struct DenseKernel {
  DenseFn run = nullptr;
  int wide_block = 0;  ///< floats per output block for layers wider than 16 (8 vector accumulators)
};

DenseKernel dense_generic() noexcept;
#if defined(PDMA_INFER_X86_KERNELS)
DenseKernel dense_avx2() noexcept;
DenseKernel dense_avx512() noexcept;
#endif

}  // namespace pdma::infer::detail
