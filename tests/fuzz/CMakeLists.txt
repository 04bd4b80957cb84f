# libFuzzer targets (clang only): configure with CC=clang CXX=clang++ -DPDMA_FUZZ=ON; `scripts/fuzz` does it all.
# Each target feeds arbitrary bytes to one of pdma's input edges. Expected refusals (pdma::InputError,
# std::invalid_argument: exit 2 in the CLI) are fine; any other exception, a crash, a sanitizer report or a broken
# round-trip property is a finding.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "PDMA_FUZZ needs clang (CC=clang CXX=clang++), got ${CMAKE_CXX_COMPILER_ID}")
endif()

set(PDMA_FUZZ_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
# Coverage instrumentation (and the same sanitizers) for the libraries under test too.
foreach(lib pdma_core pdma_pinning pdma_infer pdma_interop pdma_microgrid pdma_simulation)
  if(TARGET ${lib})
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link ${PDMA_FUZZ_FLAGS})
  endif()
endforeach()

# pdma_add_fuzzer(NAME SOURCE <file> LIBS <targets...>)
function(pdma_add_fuzzer name)
  cmake_parse_arguments(F "" "SOURCE" "LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCE})
  target_link_libraries(${name} PRIVATE ${F_LIBS} pdma_internal)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${PDMA_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

pdma_add_fuzzer(fuzz_graph SOURCE fuzz_graph.cpp LIBS pdma::pinning)
pdma_add_fuzzer(fuzz_laplacian SOURCE fuzz_laplacian.cpp LIBS pdma::pinning)
pdma_add_fuzzer(fuzz_model SOURCE fuzz_model.cpp LIBS pdma::infer)
pdma_add_fuzzer(fuzz_case SOURCE fuzz_case.cpp LIBS pdma::microgrid)
pdma_add_fuzzer(fuzz_scenario SOURCE fuzz_scenario.cpp LIBS pdma::simulation)
pdma_add_fuzzer(fuzz_onnx SOURCE fuzz_onnx.cpp LIBS pdma::interop)
