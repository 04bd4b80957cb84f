# `pdma pipeline` on tiny configs: stamps, reruns and bad configs (pipeline_tests); signals + resume and short
# Case 1/2 runs with figures (pipeline_run_tests: training, CVODE and gnuplot children, too slow under ASan).
pdma_add_test(pipeline_tests SOURCES test_pipeline.cpp LIBS pdma::pipeline pdma::datafile)
pdma_add_test(pipeline_run_tests SOURCES test_pipeline_runs.cpp LIBS pdma::pipeline pdma::datafile LABELS no_sanitize)
