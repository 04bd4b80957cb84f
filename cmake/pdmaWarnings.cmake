# Warnings and per-build flags as interface targets; nothing is set globally.
add_library(pdma_warnings INTERFACE)
add_library(pdma::warnings ALIAS pdma_warnings)
target_compile_options(pdma_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic>)

add_library(pdma_flags INTERFACE)
add_library(pdma::flags ALIAS pdma_flags)
# No fused multiply-add contraction: every build computes the same floating-point operations in the same order, so
# the results (solver bits, dataset bytes, the golden records) do not depend on -march=native or on the target's FMA
# (GCC contracts by default wherever the instruction set has FMA: -march=native on x86-64, aarch64).
target_compile_options(pdma_flags INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
if(PDMA_NATIVE)
  target_compile_options(pdma_flags INTERFACE -march=native)
endif()
if(PDMA_SANITIZE)
  string(REPLACE ";" "," _pdma_san "${PDMA_SANITIZE}")
  target_compile_options(pdma_flags INTERFACE -fsanitize=${_pdma_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(pdma_flags INTERFACE -fsanitize=${_pdma_san})
endif()

# pdma_internal: what every target of this project links privately.
add_library(pdma_internal INTERFACE)
target_link_libraries(pdma_internal INTERFACE pdma_warnings pdma_flags)
