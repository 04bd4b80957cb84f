# pdma::datafile — the one home of the labelled-dataset HDF5 format v1 (namespace pdma::dataset: writer, reader,
# schema checks, content hash), used by the generator, the trainer and `pdma evaluate`. Not the datasets/ folder,
# which holds the generator's configs.
add_library(pdma_datafile STATIC src/dataset.cpp)
add_library(pdma::datafile ALIAS pdma_datafile)
set_target_properties(pdma_datafile PROPERTIES EXPORT_NAME datafile)
target_include_directories(pdma_datafile PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_datafile PUBLIC pdma::pinning pdma::core PRIVATE hdf5::hdf5 pdma_internal)
