# Pinning solver benchmarks (docs/performance.md, "Pinning solvers").
pdma_add_bench(bench_pinning SOURCES bench_pinning.cpp LIBS pdma::pinning)
