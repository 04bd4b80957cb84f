# Tests of pdma::simulation (integrator, scenarios, policy engine, run file, summary, plot).
pdma_add_test(simulation_integrator_tests SOURCES test_integrator.cpp LIBS pdma::simulation)
pdma_add_test(simulation_scenario_tests SOURCES test_scenario.cpp LIBS pdma::simulation)
pdma_add_test(simulation_policy_tests SOURCES test_policy.cpp LIBS pdma::simulation)
pdma_add_test(simulation_run_tests SOURCES test_run.cpp LIBS pdma::simulation)
pdma_add_test(simulation_summary_tests SOURCES test_summary.cpp LIBS pdma::simulation)
pdma_add_test(simulation_plot_tests SOURCES test_plot.cpp LIBS pdma::simulation)
pdma_add_test(simulation_simulate_tests SOURCES test_simulate.cpp LIBS pdma::simulation)
# The paper's Case 1 and Case 2 on mg38 (278 states, several 6.5 s runs): Release only.
pdma_add_test(simulation_cases_tests SOURCES test_cases.cpp LIBS pdma::simulation LABELS no_sanitize)
