pdma_add_bench(bench_trainer SOURCES bench_trainer.cpp LIBS pdma::trainer)
