# pdma::pinning tests: graphs, topologies, rates, solvers, the paper's case and the CLI's pinning commands.
pdma_add_test(pinning_tests
  SOURCES test_graph.cpp test_topology.cpp test_rate.cpp test_ldlt.cpp test_exact.cpp test_exact_hint.cpp test_exact_golden.cpp test_solvers.cpp test_cli.cpp
  LIBS pdma::pinning pdma::core)
# GA against exact on 1,000 degraded WS graphs: a statistical floor, Release only.
pdma_add_test(pinning_ga_floor_tests SOURCES test_ga_floor.cpp LIBS pdma::pinning LABELS no_sanitize)
# The library's exact solver against the reference copy of the solver before the N = 20-40 speed work: a gtest
# on a few hundred graphs, and a program for the large comparisons (exact_equivalence ws|er|ties N COUNT ...).
add_library(pdma_exact_reference STATIC reference/exact_reference.cpp)
target_link_libraries(pdma_exact_reference PUBLIC pdma::pinning PRIVATE pdma_internal)
target_include_directories(pdma_exact_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
pdma_add_test(pinning_exact_equivalence_tests SOURCES test_exact_equivalence.cpp LIBS pdma_exact_reference pdma::pinning)
add_executable(exact_equivalence exact_equivalence.cpp)
target_link_libraries(exact_equivalence PRIVATE pdma_exact_reference pdma::pinning pdma_internal)
