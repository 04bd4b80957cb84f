# `pdma pipeline` end to end on tiny configs (stamps, reruns, signals + resume, bad configs, short Case 1/2 runs).
pdma_add_test(pipeline_tests SOURCES test_pipeline.cpp LIBS pdma::pipeline pdma::dataset)
