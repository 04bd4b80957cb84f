# pdma::core — what every part uses: pdma::InputError, the strict JSON reader and the canonical JSON text (pdma::io),
# SHA-256, number formatting, the version, the stop-on-signal flag of long jobs, the gnuplot runner, and (header-only,
# for the HDF5 formats) the HDF5 handle.
# Bottom of the dependency graph: links nlohmann-json only.
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/pdma/core/version.hpp @ONLY)

add_library(pdma_core STATIC src/format.cpp src/gnuplot.cpp src/json_canonical.cpp src/json_reader.cpp src/sha256.cpp
            src/signals.cpp)
add_library(pdma::core ALIAS pdma_core)
set_target_properties(pdma_core PROPERTIES EXPORT_NAME core OUTPUT_NAME pdma_core POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(pdma_core PUBLIC cxx_std_20)
target_link_libraries(pdma_core
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:pdma_internal>)
