# pdma::pinning — graphs, Laplacians, convergence rate, pinning solvers (eqs. 26-34). Public API: Eigen + pdma::core.
set(PDMA_PINNING_SOURCES src/baselines.cpp src/exact.cpp src/ga.cpp src/graph.cpp src/random.cpp src/rate.cpp
  src/result_json.cpp src/solver.cpp src/topology.cpp)
add_library(pdma_pinning STATIC ${PDMA_PINNING_SOURCES})
add_library(pdma::pinning ALIAS pdma_pinning)
set_target_properties(pdma_pinning PROPERTIES EXPORT_NAME pinning OUTPUT_NAME pdma_pinning POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_pinning PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pdma_pinning
  PUBLIC pdma::core Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json $<BUILD_INTERFACE:pdma_internal>)
