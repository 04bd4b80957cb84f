pdma_add_bench(bench_infer SOURCES bench_infer.cpp LIBS pdma::infer)
