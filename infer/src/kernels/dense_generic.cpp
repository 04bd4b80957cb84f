// The dense kernel for the build's own instruction set (SSE2 on x86-64), 4 floats per vector (dense_kernel.inc).
#define PDMA_DENSE_NAME dense_generic
#define PDMA_DENSE_WIDTH 4
#include "dense_kernel.inc"
