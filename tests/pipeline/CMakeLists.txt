# `pdma pipeline` on tiny configs: stamps, reruns and bad configs (pipeline_tests); signals + resume and short
# Case 1/2 runs with figures (pipeline_run_tests: training, CVODE and gnuplot children, too slow under ASan); the
# shipped scale chains at N = 30, 50, 100 scaled down (scale_chain_tests).
pdma_add_test(pipeline_tests SOURCES test_pipeline.cpp LIBS pdma::pipeline pdma::datafile)
pdma_add_test(pipeline_run_tests SOURCES test_pipeline_runs.cpp LIBS pdma::pipeline pdma::datafile LABELS no_sanitize)
pdma_add_test(scale_chain_tests SOURCES test_scale_chains.cpp LIBS pdma::pipeline pdma::datafile LABELS no_sanitize)
