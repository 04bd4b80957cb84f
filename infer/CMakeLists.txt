# pdma::infer — the embeddable inference library (Eigen + nlohmann-json + pdma::pinning + pdma::core). Installed and exported as
# the CMake package `pdma`: find_package(pdma) then target_link_libraries(app PRIVATE pdma::infer).
set(PDMA_INFER_SOURCES src/decide.cpp src/model.cpp)
add_library(pdma_infer STATIC ${PDMA_INFER_SOURCES})
add_library(pdma::infer ALIAS pdma_infer)
set_target_properties(pdma_infer PROPERTIES EXPORT_NAME infer OUTPUT_NAME pdma_infer POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_infer PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(pdma_infer PUBLIC cxx_std_20)
# The dense kernels of Model::forward() (src/kernels/dense.hpp) and the certified decoder's inverses
# (src/kernels/inverse.hpp): the build's own flags, plus AVX2 and AVX-512 versions on x86-64 that Model picks at
# run time (and the Decider with it), so a portable build runs the wide kernels where the CPU has them.
# -ffp-contract=off keeps every kernel's arithmetic the same (no fused multiply-add), hence bit-identical results.
target_sources(pdma_infer PRIVATE src/kernels/dense_generic.cpp src/kernels/inverse_generic.cpp)
set(_pdma_kernel_flags $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
set_source_files_properties(src/kernels/dense_generic.cpp src/kernels/inverse_generic.cpp
  PROPERTIES COMPILE_OPTIONS "${_pdma_kernel_flags}")
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "^(GNU|Clang)$")
  target_sources(pdma_infer PRIVATE src/kernels/dense_avx2.cpp src/kernels/dense_avx512.cpp
    src/kernels/inverse_avx2.cpp src/kernels/inverse_avx512.cpp)
  set_source_files_properties(src/kernels/dense_avx2.cpp src/kernels/inverse_avx2.cpp
    PROPERTIES COMPILE_OPTIONS "-mavx2;${_pdma_kernel_flags}")
  set_source_files_properties(src/kernels/dense_avx512.cpp src/kernels/inverse_avx512.cpp
    PROPERTIES COMPILE_OPTIONS "-mavx512f;${_pdma_kernel_flags}")
  target_compile_definitions(pdma_infer PRIVATE PDMA_INFER_X86_KERNELS)
endif()
target_link_libraries(pdma_infer
  PUBLIC pdma::pinning pdma::core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:pdma_internal>)

# ---- install + export (component "pdma_sdk": the library, pdma::pinning and pdma::core which it needs, headers,
# package files)
include(CMakePackageConfigHelpers)
set(PDMA_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/pdma)
# pdma_pinning and pdma_core are defined in their own folders; they are installed here because pdma::infer's package
# needs them.
install(TARGETS pdma_infer pdma_pinning pdma_core EXPORT pdmaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT pdma_sdk
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT pdma_sdk
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ ${PROJECT_SOURCE_DIR}/pinning/include/
                  ${PROJECT_SOURCE_DIR}/core/include/
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT pdma_sdk FILES_MATCHING PATTERN "*.hpp"
  PATTERN "hdf5.hpp" EXCLUDE)  # core's HDF5 helpers serve datafile/ and simulation/ only
install(FILES ${PROJECT_BINARY_DIR}/core/include/pdma/core/version.hpp
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/pdma/core COMPONENT pdma_sdk)
install(EXPORT pdmaTargets NAMESPACE pdma:: DESTINATION ${PDMA_CMAKE_DIR} COMPONENT pdma_sdk)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/pdmaConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pdmaConfig.cmake INSTALL_DESTINATION ${PDMA_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pdmaConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pdmaConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pdmaConfigVersion.cmake
  DESTINATION ${PDMA_CMAKE_DIR} COMPONENT pdma_sdk)
