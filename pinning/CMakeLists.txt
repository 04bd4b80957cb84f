# pdma::pinning — graphs, Laplacians, convergence rate, pinning solvers (eqs. 26-34). Public API: Eigen only.
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/pdma/version.hpp @ONLY)

file(GLOB PDMA_PINNING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(pdma_pinning STATIC ${PDMA_PINNING_SOURCES})
add_library(pdma::pinning ALIAS pdma_pinning)
set_target_properties(pdma_pinning PROPERTIES EXPORT_NAME pinning OUTPUT_NAME pdma_pinning POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_pinning PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pdma_pinning
  PUBLIC Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json $<BUILD_INTERFACE:pdma_internal>)

# pdma::json — the strict JSON reader every part uses at its edge (header + pdma_pinning's json_reader.cpp).
add_library(pdma_json INTERFACE)
add_library(pdma::json ALIAS pdma_json)
set_target_properties(pdma_json PROPERTIES EXPORT_NAME json)
target_link_libraries(pdma_json INTERFACE pdma_pinning nlohmann_json::nlohmann_json)
