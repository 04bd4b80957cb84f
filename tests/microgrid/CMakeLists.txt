# pdma::microgrid tests: case validation, power flow (hand-solvable case, Table II, Jacobian), dynamic model
# (equilibrium, Jacobian, frames), small-signal analysis, and the powerflow/modes commands.
pdma_add_test(microgrid_tests
  SOURCES test_case.cpp test_power_flow.cpp test_model.cpp test_modal.cpp test_cli.cpp
  LIBS pdma::microgrid)
