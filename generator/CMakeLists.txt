# pdma::generator — configs, the parallel Monte Carlo loop, chunked/resumable writing, MPI sharding and merge.
add_library(pdma_generator STATIC src/config.cpp src/generate.cpp src/inspect.cpp src/merge.cpp src/run.cpp)
add_library(pdma::generator ALIAS pdma_generator)
set_target_properties(pdma_generator PROPERTIES EXPORT_NAME generator)
target_include_directories(pdma_generator PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_generator PUBLIC pdma::datafile pdma::pinning pdma::core PRIVATE OpenMP::OpenMP_CXX pdma_internal)
if(PDMA_HAVE_MPI)
  target_link_libraries(pdma_generator PRIVATE MPI::MPI_C)
  # C API only: keep the deprecated MPI C++ bindings out.
  target_compile_definitions(pdma_generator PRIVATE PDMA_GENERATOR_MPI=1 OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
endif()
