# pdma::core tests: SHA-256 against the NIST examples.
pdma_add_test(core_tests SOURCES test_sha256.cpp LIBS pdma::core)
