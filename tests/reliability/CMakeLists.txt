# Reliability tests: the malformed-input corpus (tests/data/bad/), numerical guards, crash safety.
# pdma_make_bad_h5 regenerates the HDF5 part of the corpus (tests/data/bad/make_h5.sh); it is not run by the tests.
add_executable(pdma_make_bad_h5 make_bad_h5.cpp)
target_link_libraries(pdma_make_bad_h5 PRIVATE pdma::generator pdma::dataset pdma::simulation hdf5::hdf5 pdma_internal)

pdma_add_test(reliability_corpus_test SOURCES corpus_test.cpp LIBS pdma::json)
# Timing-based (kills at fractions of a measured run): Release only, where run times are steady enough; the
# generator's own kill/resume tests run under the sanitizers.
pdma_add_test(reliability_kill_points_test SOURCES kill_points_test.cpp LIBS pdma::dataset pdma::pinning pdma::json
              LABELS no_sanitize)
pdma_add_test(reliability_signals_test SOURCES signals_test.cpp LIBS pdma::dataset pdma::json)
pdma_add_test(reliability_numerical_test SOURCES numerical_test.cpp
              LIBS pdma::microgrid pdma::simulation pdma::dataset pdma::json)
