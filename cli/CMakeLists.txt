# The one `pdma` command. Every cli/*.cpp is a subcommand that registers itself (see command.hpp).
set(PDMA_CLI_SOURCES dataset.cpp decide.cpp evaluate.cpp generate.cpp main.cpp model.cpp modes.cpp pipeline.cpp
  plot.cpp powerflow.cpp simulate.cpp topology.cpp train.cpp)
add_executable(pdma ${PDMA_CLI_SOURCES})
target_link_libraries(pdma PRIVATE CLI11::CLI11 pdma::core pdma::pinning pdma::datafile pdma::generator pdma::infer
                                   pdma::trainer pdma::microgrid pdma::simulation pdma::pipeline pdma::interop pdma_internal)
install(TARGETS pdma RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# CLI11 2.1 (Debian 12) is header-only and costs ~14 s of -O3 compile per translation unit that includes it, however
# little of it is used: the command's files are compiled in two unity batches (one per core) instead of one by one.
# Each subcommand file keeps its names in its own namespace pdma::cli::<file>_cmd so that the batches compile.
option(PDMA_CLI_UNITY_BUILD "Compile the pdma command's files in two unity batches (faster builds)" ON)
if(PDMA_CLI_UNITY_BUILD)
  set_target_properties(pdma PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE BATCH UNITY_BUILD_BATCH_SIZE 7)
endif()
