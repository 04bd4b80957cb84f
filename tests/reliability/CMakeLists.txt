# Reliability tests: the malformed-input corpus (tests/data/bad/), numerical guards, crash safety.
# pdma_make_bad_h5 regenerates the HDF5 part of the corpus (tests/data/bad/make_h5.sh); it is not run by the tests.
add_executable(pdma_make_bad_h5 make_bad_h5.cpp)
target_link_libraries(pdma_make_bad_h5 PRIVATE pdma::generator pdma::datafile pdma::simulation hdf5::hdf5 pdma_internal)

pdma_add_test(reliability_corpus_tests SOURCES test_corpus.cpp LIBS pdma::core)
# Timing-based (kills at fractions of a measured run): Release only, where run times are steady enough; the
# generator's own kill/resume tests run under the sanitizers.
pdma_add_test(reliability_kill_points_tests SOURCES test_kill_points.cpp LIBS pdma::datafile pdma::pinning pdma::core
              LABELS no_sanitize)
pdma_add_test(reliability_signals_tests SOURCES test_signals.cpp LIBS pdma::datafile pdma::core)
pdma_add_test(reliability_numerical_tests SOURCES test_numerical.cpp
              LIBS pdma::microgrid pdma::simulation pdma::datafile pdma::core)
