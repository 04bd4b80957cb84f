# Every dependency is found once, here, and used through its imported target.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)            # Eigen3::Eigen
find_package(nlohmann_json 3.11 REQUIRED)              # nlohmann_json::nlohmann_json
find_package(OpenMP REQUIRED COMPONENTS CXX)           # OpenMP::OpenMP_CXX
find_package(CLI11 REQUIRED)                           # CLI11::CLI11
find_package(HDF5 REQUIRED COMPONENTS C)               # hdf5::hdf5 (CMake >= 3.19)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial sunmatrixdense sunlinsoldense sunmatrixsparse sunlinsolklu)  # SUNDIALS::cvode ... (KLU: the sparse solver of pdma::simulation)
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)                        # protobuf::libprotobuf (pdma::interop)
find_package(ONNX CONFIG REQUIRED)                     # onnx_proto: ONNX's protobuf classes (pdma::interop)

set(PDMA_HAVE_MPI OFF)
if(PDMA_WITH_MPI)
  find_package(MPI COMPONENTS C)
  if(MPI_C_FOUND)
    set(PDMA_HAVE_MPI ON)
  endif()
endif()

if(PDMA_BUILD_TESTS)
  find_package(GTest REQUIRED)                         # GTest::gtest, GTest::gtest_main
endif()
if(PDMA_BUILD_BENCH)
  find_package(benchmark QUIET)                        # benchmark::benchmark
endif()
