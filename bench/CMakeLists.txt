# Google Benchmark programs (build Release; figures go to docs/performance.md with the flags used).
function(pdma_add_bench name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark pdma_internal)
  target_compile_definitions(${name} PRIVATE PDMA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

foreach(part pinning generator infer trainer microgrid simulation pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
