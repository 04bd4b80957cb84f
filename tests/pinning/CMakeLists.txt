# pdma::pinning tests: graphs, topologies, rates, solvers, the paper's case and the CLI's pinning commands.
pdma_add_test(pinning_tests
  SOURCES test_graph.cpp test_topology.cpp test_rate.cpp test_exact.cpp test_exact_hint.cpp test_exact_golden.cpp test_solvers.cpp test_cli.cpp
  LIBS pdma::pinning pdma::core)
# GA against exact on 1,000 degraded WS graphs: a statistical floor, Release only.
pdma_add_test(pinning_ga_floor_tests SOURCES test_ga_floor.cpp LIBS pdma::pinning LABELS no_sanitize)
