# Generator and dataset-format tests. The CLI tests run the real `pdma` binary (PDMA_EXE).
pdma_add_test(generator_tests
  SOURCES test_support.cpp test_config.cpp test_generate.cpp test_layout.cpp test_files.cpp
          test_kill_resume.cpp test_mpi.cpp
  LIBS pdma::generator hdf5::hdf5)
if(PDMA_HAVE_MPI)
  target_compile_definitions(generator_tests PRIVATE PDMA_TEST_HAVE_MPI=1)
endif()
