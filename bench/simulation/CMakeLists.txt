pdma_add_bench(bench_integrator SOURCES bench_integrator.cpp LIBS pdma::simulation)
pdma_add_bench(bench_simulate SOURCES bench_simulate.cpp LIBS pdma::simulation)
