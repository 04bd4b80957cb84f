// The body of the dense kernels (see dense.hpp), included by one file per instruction set with
// PDMA_DENSE_NAME (the function's name) and PDMA_DENSE_WIDTH (floats per vector register: 4, 8 or 16) defined.
// Everything here has internal linkage and uses no library code (compiler intrinsics only, which are never emitted
// as functions): a file compiled with -mavx512f must not emit an inline function the linker could pick for the rest
// of the program.
#include "dense.hpp"

#if PDMA_DENSE_WIDTH >= 8
#include <immintrin.h>
#endif

namespace pdma::infer::detail {
namespace {

typedef float V4 __attribute__((vector_size(16)));
#if PDMA_DENSE_WIDTH >= 8
typedef float V8 __attribute__((vector_size(32)));
#endif
#if PDMA_DENSE_WIDTH >= 16
typedef float V16 __attribute__((vector_size(64)));
#endif

template <int W> struct VecOf;
template <> struct VecOf<4> { using type = V4; };
#if PDMA_DENSE_WIDTH >= 8
template <> struct VecOf<8> { using type = V8; };
#endif
#if PDMA_DENSE_WIDTH >= 16
template <> struct VecOf<16> { using type = V16; };
#endif

template <class V>
inline V load(const float* p) noexcept {
  V v;
  __builtin_memcpy(&v, p, sizeof v);  // unaligned load
  return v;
}

template <class V>
inline void store(float* p, V v) noexcept {
  __builtin_memcpy(p, &v, sizeof v);
}

/// One output block of B floats, its accumulators NV vectors of W floats, kept in registers.
template <int B, bool Relu>
inline void block_kernel(const float* __restrict w, const float* __restrict nzv, const float* __restrict nzo, int nnz,
                         const float* __restrict bias, float* __restrict out) noexcept {
  constexpr int W = B < PDMA_DENSE_WIDTH ? B : PDMA_DENSE_WIDTH;
  constexpr int NV = B / W;
  using V = typename VecOf<W>::type;
  V acc[NV];
#pragma GCC unroll 16
  for (int q = 0; q < NV; ++q) acc[q] = load<V>(bias + q * W);
  for (int t = 0; t < nnz; ++t) {
    const float* col = w + static_cast<long>(nzo[t]);
    const V v = V{} + nzv[t];
#pragma GCC unroll 16
    for (int q = 0; q < NV; ++q) acc[q] += v * load<V>(col + q * W);
  }
  const V zero = V{};
#pragma GCC unroll 16
  for (int q = 0; q < NV; ++q) store(out + q * W, Relu ? (acc[q] > zero ? acc[q] : zero) : acc[q]);
}

template <int B>
inline void blocks_kernel(const float* w, int in, int blocks, const float* nzv, const float* nzo, int nnz,
                          const float* bias, bool relu, float* out) noexcept {
  const long stride = static_cast<long>(in) * B;
  for (int blk = 0; blk < blocks; ++blk) {
    if (relu)
      block_kernel<B, true>(w + blk * stride, nzv, nzo, nnz, bias + blk * B, out + blk * B);
    else
      block_kernel<B, false>(w + blk * stride, nzv, nzo, nnz, bias + blk * B, out + blk * B);
  }
}

#if PDMA_DENSE_WIDTH == 8
/// For each 8-bit mask m, the positions of its set bits in increasing order, one byte each (the rest 0): the lane
/// permutation that moves the selected floats of a vector to its front.
struct CompressTable {
  unsigned long long lanes[256];
  constexpr CompressTable() : lanes{} {
    for (int m = 0; m < 256; ++m) {
      int t = 0;
      for (int b = 0; b < 8; ++b)
        if (m & (1 << b)) lanes[m] |= static_cast<unsigned long long>(b) << (8 * t++);
    }
  }
};
constexpr CompressTable kCompress{};
#endif

/// The non-zero inputs in increasing k (see DenseFn); returns their number. A Laplacian has ~N + |E| non-zeros of
/// N(N+1)/2 and ReLU zeros about half of a hidden layer.
inline int gather(const float* __restrict x, int in, int block, float* __restrict nzv, float* __restrict nzo) noexcept {
  int nnz = 0;
  int k = 0;
#if PDMA_DENSE_WIDTH >= 16
  // 16 at a time: the non-zero values and their offsets compressed in a register (x != 0 as in C++: NaN counts),
  // then stored whole: nnz <= k, so the 16 floats stay inside the `in` of each array, and the entries past the
  // new nnz are overwritten by the next store or never read. (A compress-store to memory does the same in one
  // instruction but is microcoded on some CPUs: forward passes 1.7-2.2x slower on AMD Zen 4.)
  const __m512 zero = _mm512_setzero_ps();
  const __m512 step = _mm512_set1_ps(static_cast<float>(16 * block));
  __m512 offset = _mm512_mul_ps(_mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                _mm512_set1_ps(static_cast<float>(block)));
  for (; k + 16 <= in; k += 16) {
    const __m512 v = _mm512_loadu_ps(x + k);
    const __mmask16 m = _mm512_cmp_ps_mask(v, zero, _CMP_NEQ_UQ);
    _mm512_storeu_ps(nzv + nnz, _mm512_maskz_compress_ps(m, v));
    _mm512_storeu_ps(nzo + nnz, _mm512_maskz_compress_ps(m, offset));
    nnz += __builtin_popcount(m);
    offset = _mm512_add_ps(offset, step);
  }
#elif PDMA_DENSE_WIDTH == 8
  // 8 at a time: the same with the lane permutation of the mask from a table (AVX2 has no compress).
  const __m256 zero = _mm256_setzero_ps();
  const __m256 step = _mm256_set1_ps(static_cast<float>(8 * block));
  __m256 offset = _mm256_mul_ps(_mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7), _mm256_set1_ps(static_cast<float>(block)));
  for (; k + 8 <= in; k += 8) {
    const __m256 v = _mm256_loadu_ps(x + k);
    const int m = _mm256_movemask_ps(_mm256_cmp_ps(v, zero, _CMP_NEQ_UQ));
    const __m256i lanes = _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(&kCompress.lanes[m])));
    _mm256_storeu_ps(nzv + nnz, _mm256_permutevar8x32_ps(v, lanes));
    _mm256_storeu_ps(nzo + nnz, _mm256_permutevar8x32_ps(offset, lanes));
    nnz += __builtin_popcount(static_cast<unsigned>(m));
    offset = _mm256_add_ps(offset, step);
  }
#endif
  for (; k < in; ++k) {
    nzv[nnz] = x[k];
    nzo[nnz] = static_cast<float>(k * block);
    nnz += x[k] != 0.0f;
  }
  return nnz;
}

constexpr int kWideBlock = 8 * PDMA_DENSE_WIDTH;

void dense(const float* w, int in, int blocks, int block, const float* x, float* nzv, float* nzo, const float* bias,
           bool relu, float* out) noexcept {
  const int nnz = gather(x, in, block, nzv, nzo);
  switch (block) {
    case 8: blocks_kernel<8>(w, in, blocks, nzv, nzo, nnz, bias, relu, out); break;
    case 16: blocks_kernel<16>(w, in, blocks, nzv, nzo, nnz, bias, relu, out); break;
    default: blocks_kernel<kWideBlock>(w, in, blocks, nzv, nzo, nnz, bias, relu, out); break;
  }
}

}  // namespace

DenseKernel PDMA_DENSE_NAME() noexcept { return {&dense, kWideBlock}; }

}  // namespace pdma::infer::detail
