// The decoder's double-precision kernels compiled for AVX2 (inverse_kernel.inc), chosen with the AVX2 forward kernel.
#define PDMA_INVERSE_NAME inverse_avx2
#include "inverse_kernel.inc"
