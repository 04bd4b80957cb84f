// Dataset generator throughput (labelled samples/s) at N = 10, 20 (exact labels) and 50 (GA labels), 1 and 2 threads,
// plus the baseline it is measured against: the same graphs labelled by a bare loop over the solver (no topology
// generation, no buffers) on one thread. Run: bench_generator --benchmark_repetitions=5
// --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <vector>

#include "pdma/generator/generate.hpp"

namespace {

using namespace pdma;

generator::GeneratorConfig config_for(int n) {
  generator::GeneratorConfig c;
  c.n_agents = n;
  c.topology = {generator::TopologyModel::watts_strogatz, 4, 0.2, 2};
  c.n_topologies = 1 << 30;
  c.include_disconnected = true;
  c.labeler = generator::Labeler::automatic;
  c.seed = 1;
  return c;
}

/// Topologies per iteration: enough work per iteration for a stable median.
std::int64_t topologies_for(int n) { return n <= 10 ? 400 : (n <= 20 ? 20 : 2); }

void BM_Generate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  generator::ChunkGenerator gen(config_for(n));
  dataset::Rows rows;
  const std::int64_t count = topologies_for(n);
  std::int64_t first = 0, samples = 0;
  for (auto _ : state) {
    gen.generate(first, count, rows, threads);
    first += count;
    samples += static_cast<std::int64_t>(rows.size());
    benchmark::DoNotOptimize(rows.rate.data());
  }
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
  state.counters["threads"] = threads;
}
BENCHMARK(BM_Generate)
    ->Args({10, 1})->Args({10, 2})->Args({20, 1})->Args({20, 2})->Args({50, 1})->Args({50, 2})
    ->UseRealTime()->Unit(benchmark::kMillisecond)->MinTime(2.0);

/// Baseline: the solver alone on pre-generated graphs of the same kind (one thread).
void BM_SolverOnly(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  generator::ChunkGenerator gen(config_for(n));
  std::vector<pinning::Graph> graphs;
  for (std::int64_t t = 0; t < topologies_for(n) * 4; ++t) {
    auto p = gen.topology_path(t);
    graphs.insert(graphs.end(), p.begin(), p.end());
  }
  std::size_t i = 0;
  std::int64_t samples = 0;
  for (auto _ : state) {
    const auto r = gen.solver().solve(graphs[i], i);
    benchmark::DoNotOptimize(r.rate);
    i = (i + 1) % graphs.size();
    ++samples;
  }
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SolverOnly)->Arg(10)->Arg(20)->Arg(50)->UseRealTime()->Unit(benchmark::kMicrosecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
