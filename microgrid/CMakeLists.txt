# pdma::microgrid — case files, islanded power flow (secondary and primary modes, eqs. 10-21), the inverter-based
# microgrid dynamic model (eqs. 1-8, 22, 24) with its exact Jacobian, equilibrium initialisation and small-signal
# analysis. Public API: Eigen + the case structs; JSON only at the case-file edge.
set(PDMA_MICROGRID_SOURCES src/case.cpp src/modal.cpp src/model.cpp src/power_flow.cpp src/report.cpp)
add_library(pdma_microgrid STATIC ${PDMA_MICROGRID_SOURCES})
add_library(pdma::microgrid ALIAS pdma_microgrid)
set_target_properties(pdma_microgrid PROPERTIES EXPORT_NAME microgrid OUTPUT_NAME pdma_microgrid
                                                POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_microgrid PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_microgrid
  PUBLIC Eigen3::Eigen pdma::core
  PRIVATE pdma_internal)
