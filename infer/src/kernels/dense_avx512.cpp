// The dense kernel for AVX512 (16 floats per vector), chosen at run time on CPUs that have it (dense_kernel.inc).
#define PDMA_DENSE_NAME dense_avx512
#define PDMA_DENSE_WIDTH 16
#include "dense_kernel.inc"
