# pdma::trainer — the MLP trainer (Eigen + OpenMP) and the evaluation of models on datasets (used by `pdma train`
# and `pdma evaluate`). Program-internal: not installed.
set(PDMA_TRAINER_SOURCES src/augment.cpp src/batches.cpp src/checkpoint.cpp src/config.cpp src/data.cpp src/evaluate.cpp src/export.cpp
  src/targets.cpp src/trainer.cpp)
add_library(pdma_trainer STATIC ${PDMA_TRAINER_SOURCES})
add_library(pdma::trainer ALIAS pdma_trainer)
set_target_properties(pdma_trainer PROPERTIES EXPORT_NAME trainer)
target_include_directories(pdma_trainer PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_trainer
  PUBLIC pdma::infer pdma::core Eigen3::Eigen OpenMP::OpenMP_CXX
  PRIVATE pdma::datafile pdma_internal)
