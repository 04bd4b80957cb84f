// Inference latency at N = 10: the forward pass alone (and with each dense kernel, the generic
// one as the baseline), one certified decision (with and without the rate), a raw decision, batch throughput, a
// fixed pass of decisions for instruction counts, and the exact solver on the same graphs as the baseline of the
// same run. Uses the shipped model models/n10-ws-k4.json (a 55-128-128-10 MLP); the *30 benchmarks do the same at
// N = 30 with models/n30-ws-k4.json and the certified decoder's settings past 16 agents.
//   build-infer/bench/infer/bench_infer --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"

namespace {

using Graphs = std::vector<pdma::pinning::Graph>;

pdma::infer::Model shipped(const char* name) {
  return pdma::infer::load_model(std::filesystem::path(PDMA_SOURCE_DIR) / "models" / name);
}

/// `count` graphs of Watts-Strogatz (k = 4, p = 0.2) disruption paths on n agents, disconnected ends included: the
/// datasets' distribution.
Graphs ws_paths(int n, std::size_t count, std::uint64_t seed) {
  Graphs out;
  pdma::pinning::Rng rng(seed);
  while (out.size() < count) {
    const auto base = pdma::pinning::connected_watts_strogatz(n, 4, 0.2, rng);
    for (auto& x : pdma::pinning::disruption_sequence(base, rng, true)) out.push_back(std::move(x));
  }
  out.resize(count);
  return out;
}

/// N = 10: models/n10-ws-k4.json (a 55-128-128-10 MLP) on 4,096 graphs.
const pdma::infer::Model& model() {
  static const pdma::infer::Model m = shipped("n10-ws-k4.json");
  return m;
}
const Graphs& graphs() {
  static const Graphs g = ws_paths(10, 4096, 2024);
  return g;
}

/// Median of the recorded single-call wall times (s) as the counter p50_us.
void report_p50(benchmark::State& state, std::vector<double>& lat, std::size_t calls) {
  lat.resize(std::min<std::size_t>(calls, lat.size()));
  std::nth_element(lat.begin(), lat.begin() + lat.size() / 2, lat.end());
  state.counters["p50_us"] = benchmark::Counter(lat.empty() ? 0.0 : lat[lat.size() / 2] * 1e6);
}

/// Forward passes of `m` over `graphs`, one per iteration.
void forward_loop(benchmark::State& state, const pdma::infer::Model& m, const Graphs& graphs) {
  std::vector<std::vector<float>> in;
  for (const auto& g : graphs) {
    in.emplace_back(m.input_size());
    pdma::pinning::vectorize_laplacian(g, in.back().data());
  }
  std::vector<float> out(m.n_agents()), scratch(m.scratch_size());
  std::size_t k = 0;
  for (auto _ : state) {
    m.forward(in[k++ % in.size()].data(), out.data(), scratch.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(std::string(pdma::infer::to_string(m.forward_kernel())));
}

/// Time is the mean over the graphs, taken in turn; counter p50_us is the median single-decision wall time (steady
/// clock around each call, ~30 ns of clock overhead included), the latency figure of docs/performance.md.
void decide_loop(benchmark::State& state, const pdma::infer::Model& m, const Graphs& graphs,
                 pdma::infer::DecideOptions o) {
  pdma::infer::Decider d(m, o);
  std::vector<double> lat(1 << 16);
  std::size_t k = 0, feasible = 0, pins = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto& r = d.decide(graphs[k % graphs.size()]);
    lat[k & 0xffff] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++k;
    feasible += r.feasible;
    pins += r.pinning.size();
    benchmark::DoNotOptimize(&r);
  }
  report_p50(state, lat, k);
  state.counters["feasible"] = benchmark::Counter(double(feasible) / state.iterations());
  state.counters["mean_pins"] = benchmark::Counter(double(pins) / state.iterations());
}

/// The exact solver on the same graphs: the baseline of the same run.
void exact_loop(benchmark::State& state, const pdma::pinning::RateParams& params, const Graphs& graphs) {
  const pdma::pinning::ExactSolver solver(params);
  std::vector<double> lat(1 << 16);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = solver.solve(graphs[k % graphs.size()]);
    lat[k & 0xffff] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++k;
    benchmark::DoNotOptimize(r.rate);
  }
  report_p50(state, lat, k);
}

void BM_Forward(benchmark::State& state) { forward_loop(state, model(), graphs()); }

BENCHMARK(BM_Forward);

/// The forward pass with each dense kernel (0 generic, 1 avx2, 2 avx512; the same bits, see ForwardKernel): the
/// generic one is the baseline of the same run.
void forward_kernel_loop(benchmark::State& state, const pdma::infer::Model& m, const Graphs& g) {
  const auto kernel = std::array{pdma::infer::ForwardKernel::generic, pdma::infer::ForwardKernel::avx2,
                                 pdma::infer::ForwardKernel::avx512}[state.range(0)];
  if (!pdma::infer::forward_kernel_supported(kernel)) {
    state.SkipWithError("kernel not supported on this CPU");
    return;
  }
  forward_loop(state, m.with_forward_kernel(kernel), g);
}
void BM_ForwardKernel(benchmark::State& state) { forward_kernel_loop(state, model(), graphs()); }
BENCHMARK(BM_ForwardKernel)->DenseRange(0, 2);

void decide_bench(benchmark::State& state, pdma::infer::DecideOptions o) { decide_loop(state, model(), graphs(), o); }

void BM_CertifiedDecision(benchmark::State& state) { decide_bench(state, {}); }
BENCHMARK(BM_CertifiedDecision);

/// One iteration = a certified decision (search budget range(0), rate candidates range(1); 128/12 is the default)
/// on each of the 4,096 graphs once: a fixed amount of work, for instruction counts that do not depend on timing
/// (valgrind --tool=callgrind bench_infer --benchmark_filter=BM_CertifiedPass/128/12).
void BM_CertifiedPass(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.search_budget = static_cast<int>(state.range(0));
  o.rate_candidates = static_cast<int>(state.range(1));
  pdma::infer::Decider d(model(), o);
  std::size_t pins = 0;
  for (auto _ : state)
    for (const auto& g : graphs()) pins += d.decide(g).pinning.size();
  benchmark::DoNotOptimize(pins);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 4096);
}
BENCHMARK(BM_CertifiedPass)->Args({128, 12})->Args({0, 0})->Iterations(1);

/// Certified decision with the rate, search budget range(0), rate candidates range(1).
void BM_CertifiedDecisionSettings(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.search_budget = static_cast<int>(state.range(0));
  o.rate_candidates = static_cast<int>(state.range(1));
  decide_bench(state, o);
}
BENCHMARK(BM_CertifiedDecisionSettings)->Args({0, 0})->Args({0, 4})->Args({8, 4})->Args({16, 8})->Args({48, 12})
    ->Args({128, 4})->Args({128, 6})->Args({128, 8})->Args({256, 12});

void BM_CertifiedDecisionNoRate(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.compute_rate = false;
  decide_bench(state, o);
}
BENCHMARK(BM_CertifiedDecisionNoRate);

void BM_CertifiedDecisionSearch(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.compute_rate = false;
  o.search_budget = static_cast<int>(state.range(0));
  decide_bench(state, o);
}
BENCHMARK(BM_CertifiedDecisionSearch)->Arg(16)->Arg(64);

/// Decoding::guided_exact: the exact solver warm-started with the scores and the add/drop set.
void BM_GuidedExactDecision(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.decoding = pdma::infer::Decoding::guided_exact;
  decide_bench(state, o);
}
BENCHMARK(BM_GuidedExactDecision);

void BM_RawDecisionNoRate(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.decoding = pdma::infer::Decoding::raw;
  o.compute_rate = false;
  decide_bench(state, o);
}
BENCHMARK(BM_RawDecisionNoRate);

void BM_BatchCertified(benchmark::State& state) {
  const auto& m = model();
  const std::size_t batch = static_cast<std::size_t>(state.range(0));
  pdma::infer::DecideOptions o;
  o.compute_rate = false;
  pdma::infer::Decider d(m, o, batch);
  std::vector<float> in(4096 * m.input_size());
  for (std::size_t k = 0; k < 4096; ++k) pdma::pinning::vectorize_laplacian(graphs()[k], in.data() + k * m.input_size());
  std::vector<pdma::infer::Decision> out(4096);
  d.decide_batch(in.data(), 4096, out);
  for (auto _ : state) {
    d.decide_batch(in.data(), 4096, out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * 4096);
}
BENCHMARK(BM_BatchCertified)->Arg(64)->Arg(256);

void BM_ExactSolver(benchmark::State& state) { exact_loop(state, model().decision(), graphs()); }
BENCHMARK(BM_ExactSolver);

// N = 30: the shipped models/n30-ws-k4.json (465-384-384-30) on 512 graphs of its dataset's distribution
// (WS(30, 4, 0.2) disruption paths), the exact solver on the same graphs as the baseline of the same run.

const pdma::infer::Model& model30() {
  static const pdma::infer::Model m = shipped("n30-ws-k4.json");
  return m;
}
const Graphs& graphs30() {
  static const Graphs g = ws_paths(30, 512, 2030);
  return g;
}

void decide30_bench(benchmark::State& state, pdma::infer::DecideOptions o) {
  decide_loop(state, model30(), graphs30(), o);
}

void BM_Forward30(benchmark::State& state) { forward_loop(state, model30(), graphs30()); }
BENCHMARK(BM_Forward30);
/// The N = 30 forward pass with each dense kernel (as BM_ForwardKernel).
void BM_ForwardKernel30(benchmark::State& state) { forward_kernel_loop(state, model30(), graphs30()); }
BENCHMARK(BM_ForwardKernel30)->DenseRange(0, 2);

/// Certified decision at N = 30: search budget range(0), rate candidates range(1), exchange pairs range(2), rate
/// swaps range(3) (0/0/1024/4 is the default at this N; 0/0/0/0 the add/drop pass alone).
void BM_CertifiedDecision30(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.search_budget = static_cast<int>(state.range(0));
  o.rate_candidates = static_cast<int>(state.range(1));
  o.exchange_pairs = static_cast<int>(state.range(2));
  o.rate_swaps = static_cast<int>(state.range(3));
  decide30_bench(state, o);
}
BENCHMARK(BM_CertifiedDecision30)
    ->Args({128, 12, 1024, 4})
    ->Args({0, 0, 1024, 4})
    ->Args({0, 0, 1024, 2})
    ->Args({0, 0, 1024, 1})
    ->Args({0, 0, 1024, 0})
    ->Args({0, 0, 0, 0});

/// The default certified decision at N = 30 with each instruction set (0 generic, 1 avx2, 2 avx512) for the forward
/// pass and the decoder's inverses (the same decisions, bit for bit).
void BM_CertifiedDecisionKernel30(benchmark::State& state) {
  const auto kernel = std::array{pdma::infer::ForwardKernel::generic, pdma::infer::ForwardKernel::avx2,
                                 pdma::infer::ForwardKernel::avx512}[static_cast<std::size_t>(state.range(0))];
  if (!pdma::infer::forward_kernel_supported(kernel)) {
    state.SkipWithError("kernel not supported on this CPU");
    return;
  }
  decide_loop(state, model30().with_forward_kernel(kernel), graphs30(), {});
  state.SetLabel(std::string(pdma::infer::to_string(kernel)));
}
BENCHMARK(BM_CertifiedDecisionKernel30)->DenseRange(0, 2);

void BM_RawDecision30(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.decoding = pdma::infer::Decoding::raw;
  o.compute_rate = false;
  decide30_bench(state, o);
}
BENCHMARK(BM_RawDecision30);

void BM_ExactSolver30(benchmark::State& state) { exact_loop(state, model30().decision(), graphs30()); }
BENCHMARK(BM_ExactSolver30)->Iterations(512);

}  // namespace

BENCHMARK_MAIN();
