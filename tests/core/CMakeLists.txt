# pdma::core tests: SHA-256 against the NIST examples, the canonical JSON text against Python's json.dumps.
pdma_add_test(core_tests SOURCES test_json_canonical.cpp test_sha256.cpp LIBS pdma::core)
