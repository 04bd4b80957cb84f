pdma_add_test(infer_tests SOURCES test_model.cpp test_decide.cpp LIBS pdma::infer)
pdma_add_test(infer_alloc_tests SOURCES test_alloc.cpp LIBS pdma::infer)

# The installed CMake package: install to a scratch prefix, configure and build tests/infer/consumer against it,
# run it. Release only (sanitizer-instrumented libraries cannot be linked by a plain consumer).
add_test(NAME infer_cmake_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/tmp/consumer-prefix
    -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DCONSUMER_BUILD=${CMAKE_CURRENT_BINARY_DIR}/tmp/consumer-build
    -DMODEL=${PROJECT_SOURCE_DIR}/tests/data/infer/valid.json
    -DGENERATOR=${CMAKE_GENERATOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer.cmake)
set_tests_properties(infer_cmake_package_consumer PROPERTIES LABELS "no_sanitize" TIMEOUT 600)
