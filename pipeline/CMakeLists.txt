# pdma::pipeline — the end-to-end job behind `pdma pipeline`: default dataset -> model -> independent evaluation ->
# Case 1 / Case 2 time-domain runs -> figures -> report, each step skipped when its stamp (config + input hashes)
# is up to date. Program-internal: not installed.
file(GLOB PDMA_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(pdma_pipeline STATIC ${PDMA_PIPELINE_SOURCES})
add_library(pdma::pipeline ALIAS pdma_pipeline)
set_target_properties(pdma_pipeline PROPERTIES EXPORT_NAME pipeline)
target_include_directories(pdma_pipeline PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_pipeline
  PUBLIC pdma_generator pdma_trainer pdma_simulation pdma::json
  PRIVATE pdma_dataset pdma_infer pdma_internal)
foreach(lib pdma_microgrid)
  if(TARGET ${lib})
    target_link_libraries(pdma_pipeline PRIVATE ${lib})
  endif()
endforeach()
