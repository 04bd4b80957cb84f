# pdma::interop — ONNX import and export of the pinning MLP, through ONNX's own protobuf classes (Debian
# libonnx-dev, libprotobuf-dev; scripts/deps installs them; found in cmake/pdmaDependencies.cmake).
set(PDMA_INTEROP_SOURCES src/onnx.cpp)
add_library(pdma_interop STATIC ${PDMA_INTEROP_SOURCES})
add_library(pdma::interop ALIAS pdma_interop)
set_target_properties(pdma_interop PROPERTIES EXPORT_NAME interop OUTPUT_NAME pdma_interop POSITION_INDEPENDENT_CODE ON)
target_include_directories(pdma_interop PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_interop
  PUBLIC pdma::infer pdma::pinning pdma::core
  PRIVATE onnx_proto protobuf::libprotobuf pdma_internal)
