# pdma::simulation — time-domain PDMA simulation: ODE-system interface and CVODE integrator, scenarios, the
# pinning policy engine, the run file (HDF5) and the run summary. The microgrid model plugs in through OdeSystem.
set(PDMA_SIMULATION_SOURCES src/integrator.cpp src/microgrid_plant.cpp src/plot.cpp src/policy.cpp src/run_file.cpp
  src/scenario.cpp src/simulate.cpp src/simulation.cpp src/stable_pinning.cpp src/summary.cpp)
add_library(pdma_simulation STATIC ${PDMA_SIMULATION_SOURCES})
add_library(pdma::simulation ALIAS pdma_simulation)
set_target_properties(pdma_simulation PROPERTIES EXPORT_NAME simulation OUTPUT_NAME pdma_simulation)
target_include_directories(pdma_simulation PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pdma_simulation
  PUBLIC Eigen3::Eigen pdma::core pdma::pinning pdma::microgrid pdma::infer
  PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense
          SUNDIALS::sunmatrixsparse SUNDIALS::sunlinsolklu hdf5::hdf5
          pdma_internal)
