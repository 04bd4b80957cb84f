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
# External validation: dg4 against ORNL GridKit's published reference state.
pdma_add_test(simulation_validation_tests SOURCES test_validation.cpp LIBS pdma::simulation)
# Every shipped scenario x every policy on mg38 (short horizons; 278 states): Release only.
pdma_add_test(simulation_matrix_tests SOURCES test_matrix.cpp LIBS pdma::simulation LABELS no_sanitize)
# Stability-constrained pinning on mg38 (several 278-state linearisations and eigenvalue problems): Release only.
pdma_add_test(simulation_stable_tests SOURCES test_stable.cpp LIBS pdma::simulation LABELS no_sanitize)
