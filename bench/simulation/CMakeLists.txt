pdma_add_bench(simulation_bench SOURCES integrator_bench.cpp LIBS pdma::simulation)
pdma_add_bench(simulate_bench SOURCES simulate_bench.cpp LIBS pdma::simulation)
