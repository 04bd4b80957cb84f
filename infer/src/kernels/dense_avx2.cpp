// The dense kernel for AVX2 (8 floats per vector), chosen at run time on CPUs that have it (dense_kernel.inc).
#define PDMA_DENSE_NAME dense_avx2
#define PDMA_DENSE_WIDTH 8
#include "dense_kernel.inc"
