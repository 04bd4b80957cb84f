# pdma::microgrid — case files, islanded power flow (secondary and primary modes, eqs. 10-21), the inverter-based
# microgrid dynamic model (eqs. 1-8, 22, 24) with its exact Jacobian, equilibrium initialisation and small-signal
# analysis. Public API: Eigen + the case structs; JSON only at the case-file edge.
file(GLOB PDMA_MICROGRID_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(pdma_microgrid STATIC ${PDMA_MICROGRID_SOURCES})
add_library(pdma::microgrid ALIAS pdma_microgrid)
set_target_properties(pdma_microgrid PROPERTIES EXPORT_NAME microgrid OUTPUT_NAME pdma_microgrid
                                                POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_microgrid PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_microgrid
  PUBLIC Eigen3::Eigen pdma::json
  PRIVATE pdma_internal)

# The time-domain simulation (issue 6) lives in sim/; the top-level CMakeLists.txt adds it after this part.
