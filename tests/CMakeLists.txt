# GoogleTest suites, one folder per part, run through ctest (one ctest entry per TEST).
include(GoogleTest)

# pdma_add_test(NAME SOURCES <files...> LIBS <targets...> [LABELS <labels...>])
# Label a test "no_sanitize" to keep it out of the ASan+UBSan run (heavy statistical tests only).
# Defines PDMA_SOURCE_DIR (the repository) and PDMA_EXE (the pdma command) for tests that need files or the CLI.
function(pdma_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main pdma_internal)
  target_compile_definitions(${name} PRIVATE
    PDMA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PDMA_EXE="$<TARGET_FILE:pdma>"
    PDMA_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_dependencies(${name} pdma)
  if(T_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600 LABELS "${T_LABELS}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
  endif()
endfunction()

file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
foreach(part core pinning generator infer interop trainer microgrid simulation pipeline reliability cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
