// Inference latency at N = 10: the forward pass alone (and with each dense kernel, the generic
// one as the baseline), one certified decision (with and without the rate), a raw decision, batch throughput, a
// fixed pass of decisions for instruction counts, and the exact solver on the same graphs as the baseline of the
// same run. Uses the shipped model models/n10-ws-k4.json (a 55-128-128-10 MLP).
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

const pdma::infer::Model& model() {
  static const pdma::infer::Model m =
      pdma::infer::load_model(std::filesystem::path(PDMA_SOURCE_DIR) / "models/n10-ws-k4.json");
  return m;
}

/// Watts-Strogatz (k = 4, p = 0.2) disruption paths, disconnected ends included: the dataset's distribution.
const std::vector<pdma::pinning::Graph>& graphs() {
  static const std::vector<pdma::pinning::Graph> g = [] {
    std::vector<pdma::pinning::Graph> out;
    pdma::pinning::Rng rng(2024);
    while (out.size() < 4096) {
      const auto base = pdma::pinning::connected_watts_strogatz(10, 4, 0.2, rng);
      for (auto& x : pdma::pinning::disruption_sequence(base, rng, true)) out.push_back(std::move(x));
    }
    out.resize(4096);
    return out;
  }();
  return g;
}

/// Forward passes of `m` over the bench graphs, one per iteration.
void forward_loop(benchmark::State& state, const pdma::infer::Model& m) {
  std::vector<std::vector<float>> in;
  for (const auto& g : graphs()) {
    in.emplace_back(m.input_size());
    pdma::pinning::vectorize_laplacian(g, in.back().data());
  }
  std::vector<float> out(m.n_agents()), scratch(m.scratch_size());
  std::size_t k = 0;
  for (auto _ : state) {
    m.forward(in[k++ & 4095].data(), out.data(), scratch.data());
    benchmark::DoNotOptimize(out.data());
  }
}

void BM_Forward(benchmark::State& state) { forward_loop(state, model()); }
BENCHMARK(BM_Forward);

/// The forward pass with each dense kernel (0 generic, 1 avx2, 2 avx512; the same bits, see ForwardKernel): the
/// generic one is the baseline of the same run.
void BM_ForwardKernel(benchmark::State& state) {
  const auto kernel = std::array{pdma::infer::ForwardKernel::generic, pdma::infer::ForwardKernel::avx2,
                                 pdma::infer::ForwardKernel::avx512}[state.range(0)];
  if (!pdma::infer::forward_kernel_supported(kernel)) {
    state.SkipWithError("kernel not supported on this CPU");
    return;
  }
  forward_loop(state, model().with_forward_kernel(kernel));
  state.SetLabel(std::string(pdma::infer::to_string(kernel)));
}
BENCHMARK(BM_ForwardKernel)->DenseRange(0, 2);

/// Time is the mean over the 4,096 graphs; counter p50_us is the median single-decision wall time (steady clock
/// around each call, ~30 ns of clock overhead included), the latency figure of docs/performance.md.
void decide_bench(benchmark::State& state, pdma::infer::DecideOptions o) {
  pdma::infer::Decider d(model(), o);
  const auto& g = graphs();
  std::vector<double> lat(1 << 16);
  std::size_t k = 0, feasible = 0, pins = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto& r = d.decide(g[k & 4095]);
    lat[k & 0xffff] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++k;
    feasible += r.feasible;
    pins += r.pinning.size();
    benchmark::DoNotOptimize(&r);
  }
  lat.resize(std::min<std::size_t>(k, lat.size()));
  std::nth_element(lat.begin(), lat.begin() + lat.size() / 2, lat.end());
  state.counters["p50_us"] = benchmark::Counter(lat.empty() ? 0.0 : lat[lat.size() / 2] * 1e6);
  state.counters["feasible"] = benchmark::Counter(double(feasible) / state.iterations());
  state.counters["mean_pins"] = benchmark::Counter(double(pins) / state.iterations());
}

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

void BM_ExactSolver(benchmark::State& state) {
  const pdma::pinning::ExactSolver solver(model().decision());
  const auto& g = graphs();
  std::vector<double> lat(1 << 16);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = solver.solve(g[k & 4095]);
    lat[k & 0xffff] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++k;
    benchmark::DoNotOptimize(r.rate);
  }
  lat.resize(std::min<std::size_t>(k, lat.size()));
  std::nth_element(lat.begin(), lat.begin() + lat.size() / 2, lat.end());
  state.counters["p50_us"] = benchmark::Counter(lat.empty() ? 0.0 : lat[lat.size() / 2] * 1e6);
}
BENCHMARK(BM_ExactSolver);

// N = 30: the shipped models/n30-ws-k4.json (465-384-384-30) on 512 graphs of its dataset's distribution
// (WS(30, 4, 0.2) disruption paths), the exact solver on the same graphs as the baseline of the same run.

const pdma::infer::Model& model30() {
  static const pdma::infer::Model m =
      pdma::infer::load_model(std::filesystem::path(PDMA_SOURCE_DIR) / "models/n30-ws-k4.json");
  return m;
}

const std::vector<pdma::pinning::Graph>& graphs30() {
  static const std::vector<pdma::pinning::Graph> g = [] {
    std::vector<pdma::pinning::Graph> out;
    pdma::pinning::Rng rng(2030);
    while (out.size() < 512) {
      const auto base = pdma::pinning::connected_watts_strogatz(30, 4, 0.2, rng);
      for (auto& x : pdma::pinning::disruption_sequence(base, rng, true)) out.push_back(std::move(x));
    }
    out.resize(512);
    return out;
  }();
  return g;
}

/// Single decisions over the 512 graphs in turn; counters as decide_bench.
void decide30_bench(benchmark::State& state, pdma::infer::DecideOptions o) {
  pdma::infer::Decider d(model30(), o);
  const auto& g = graphs30();
  std::vector<double> lat(1 << 16);
  std::size_t k = 0, pins = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto& r = d.decide(g[k % g.size()]);
    lat[k & 0xffff] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++k;
    pins += r.pinning.size();
    benchmark::DoNotOptimize(&r);
  }
  lat.resize(std::min<std::size_t>(k, lat.size()));
  std::nth_element(lat.begin(), lat.begin() + lat.size() / 2, lat.end());
  state.counters["p50_us"] = benchmark::Counter(lat.empty() ? 0.0 : lat[lat.size() / 2] * 1e6);
  state.counters["mean_pins"] = benchmark::Counter(double(pins) / state.iterations());
}

void BM_Forward30(benchmark::State& state) {
  const auto& m = model30();
  std::vector<std::vector<float>> in;
  for (const auto& g : graphs30()) {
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
BENCHMARK(BM_Forward30);

/// Certified decision at N = 30: search budget range(0), rate candidates range(1), exchange pairs range(2), rate
/// swaps range(3) (128/12/1024/4 is the default; 0/0/0/0 the add/drop pass alone).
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

void BM_RawDecision30(benchmark::State& state) {
  pdma::infer::DecideOptions o;
  o.decoding = pdma::infer::Decoding::raw;
  o.compute_rate = false;
  decide30_bench(state, o);
}
BENCHMARK(BM_RawDecision30);

void BM_ExactSolver30(benchmark::State& state) {
  const pdma::pinning::ExactSolver solver(model30().decision());
  const auto& g = graphs30();
  std::vector<double> lat;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = solver.solve(g[k++ % g.size()]);
    lat.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    benchmark::DoNotOptimize(r.rate);
  }
  std::nth_element(lat.begin(), lat.begin() + lat.size() / 2, lat.end());
  state.counters["p50_us"] = benchmark::Counter(lat.empty() ? 0.0 : lat[lat.size() / 2] * 1e6);
}
BENCHMARK(BM_ExactSolver30)->Iterations(512);

}  // namespace

BENCHMARK_MAIN();
