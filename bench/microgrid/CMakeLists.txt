# Microgrid model benchmarks: power flow (both modes), rhs and Jacobian evaluation, eigen-analysis.
pdma_add_bench(bench_microgrid SOURCES bench_microgrid.cpp LIBS pdma::microgrid)
