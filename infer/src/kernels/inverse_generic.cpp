// The decoder's double-precision kernels for the build's own instruction set (inverse_kernel.inc), and the choice
// of copy by instruction set.
#define PDMA_INVERSE_NAME inverse_generic
#include "inverse_kernel.inc"

#include "pdma/infer/model.hpp"

namespace pdma::infer::detail {

InverseKernels inverse_kernels(ForwardKernel k) noexcept {
  switch (k) {
#if defined(PDMA_INFER_X86_KERNELS)
    case ForwardKernel::avx2: return inverse_avx2();
    case ForwardKernel::avx512: return inverse_avx512();
#endif
    default: return inverse_generic();
  }
}

}  // namespace pdma::infer::detail
