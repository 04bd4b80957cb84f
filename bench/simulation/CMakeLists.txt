pdma_add_bench(simulation_bench SOURCES integrator_bench.cpp LIBS pdma::simulation)
