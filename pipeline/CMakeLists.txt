# pdma::pipeline — the end-to-end job behind `pdma pipeline`: default dataset -> model -> independent evaluation ->
# Case 1 / Case 2 time-domain runs -> figures -> report, each step skipped when its stamp (config + input hashes)
# is up to date. Program-internal: not installed.
set(PDMA_PIPELINE_SOURCES src/config.cpp src/pipeline.cpp src/report.cpp src/stamp.cpp
  src/steps/evaluate.cpp src/steps/figures.cpp src/steps/generation.cpp src/steps/report.cpp src/steps/simulation.cpp
  src/steps/train.cpp)
add_library(pdma_pipeline STATIC ${PDMA_PIPELINE_SOURCES})
add_library(pdma::pipeline ALIAS pdma_pipeline)
set_target_properties(pdma_pipeline PROPERTIES EXPORT_NAME pipeline)
target_include_directories(pdma_pipeline PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_pipeline
  PUBLIC pdma::generator pdma::trainer pdma::simulation pdma::core
  PRIVATE pdma::datafile pdma::infer pdma::microgrid pdma_internal)
