# Tests of pdma::simulation (integrator, scenarios, policy engine, run file, summary, plot).
pdma_add_test(simulation_integrator_test SOURCES integrator_test.cpp LIBS pdma::simulation)
pdma_add_test(simulation_scenario_test SOURCES scenario_test.cpp LIBS pdma::simulation)
pdma_add_test(simulation_policy_test SOURCES policy_test.cpp LIBS pdma::simulation)
pdma_add_test(simulation_run_test SOURCES run_test.cpp LIBS pdma::simulation)
pdma_add_test(simulation_summary_test SOURCES summary_test.cpp LIBS pdma::simulation)
pdma_add_test(simulation_plot_test SOURCES plot_test.cpp LIBS pdma::simulation)
pdma_add_test(simulation_simulate_test SOURCES simulate_test.cpp LIBS pdma::simulation)
# The paper's Case 1 and Case 2 on mg38 (278 states, several 6.5 s runs): Release only.
pdma_add_test(simulation_cases_test SOURCES cases_test.cpp LIBS pdma::simulation LABELS no_sanitize)
