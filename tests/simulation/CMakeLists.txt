# Tests of pdma::simulation (integrator, scenarios, policy engine, run file, summary, plot).
pdma_add_test(simulation_integrator_test SOURCES integrator_test.cpp LIBS pdma::simulation)
