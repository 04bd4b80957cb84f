pdma_add_bench(bench_generator SOURCES bench_generator.cpp LIBS pdma::generator)
