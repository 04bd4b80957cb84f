// The decoder's double-precision kernels compiled for AVX-512 (inverse_kernel.inc), chosen with the AVX-512 forward
// kernel.
#define PDMA_INVERSE_NAME inverse_avx512
#include "inverse_kernel.inc"
