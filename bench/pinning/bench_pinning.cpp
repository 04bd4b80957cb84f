// Pinning solvers on degraded Watts-Strogatz graphs (paper Case 1: Gc = 30, C = 1, rho* = 10).
//   exact per graph at N = 10, 16, 20 (and with an optimal warm-start hint at 10, 16); brute force at N = 10 in the same run (the ratio exact / brute force);
//   GA, greedy and degree per graph at N = 10, 30, 100 with their gap to exact where exact is known.
// Each benchmark cycles through a fixed, seeded set of graphs; "per graph" = iteration time.
// Run:  bench_pinning --benchmark_filter='Exact|Brute|/10$' --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//       bench_pinning --benchmark_filter='(Ga|Greedy|Degree)/(30|100)$' --benchmark_min_time=0.01   (one pass each)
//       bench_pinning --benchmark_filter='BM_GaVsExact/(10|20|30)/300'   (GA against exact along disruption paths)
//       bench_pinning --benchmark_filter='BM_GaVsExact/[0-9]+/[0-9]+/1'  (the same on the generator's own graphs)
//       bench_pinning --benchmark_filter='BM_GaVsExact/50/20/1'          (N = 50: seconds per graph for the exact solver)
//       bench_pinning --benchmark_filter='BM_BudgetedExactVsGa'          (the exact solver under a node budget, N = 40-100)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <ctime>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"

using namespace pdma::pinning;

namespace {

// Degraded WS(n, 4, 0.3) graphs: a connected draw, then a uniformly chosen member of its disruption sequence
// (connected members only), from seed derive_seed(2026, {n, i}).
const std::vector<Graph>& graphs(int n, int count) {
  static std::map<std::pair<int, int>, std::vector<Graph>> cache;
  auto& v = cache[{n, count}];
  if (v.empty()) {
    for (int i = 0; i < count; ++i) {
      Rng rng(derive_seed(2026, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(i)}));
      const Graph base = connected_watts_strogatz(n, 4, 0.3, rng);
      const auto seq = disruption_sequence(base, rng, false);
      v.push_back(seq[rng.uniform_int(seq.size())]);
    }
  }
  return v;
}

const std::vector<PinningResult>& exact_results(int n, int count) {
  static std::map<std::pair<int, int>, std::vector<PinningResult>> cache;
  auto& v = cache[{n, count}];
  if (v.empty()) {
    const ExactSolver exact;
    for (const Graph& g : graphs(n, count)) v.push_back(exact.solve(g));
  }
  return v;
}

void run_solver(benchmark::State& state, const Solver& solver, int n, int count, bool gap) {
  const auto& gs = graphs(n, count);
  std::size_t i = 0;
  for (auto _ : state) {
    const PinningResult r = solver.solve(gs[i], i);
    benchmark::DoNotOptimize(r.lambda_min);
    i = (i + 1) % gs.size();
  }
  // Means over every graph of the set once (outside the timed loop, whose iteration count depends on the speed).
  double card = 0, evals = 0;
  for (std::size_t j = 0; j < gs.size(); ++j) {
    const PinningResult r = solver.solve(gs[j], j);
    card += r.cardinality;
    evals += static_cast<double>(r.evaluations);
  }
  state.counters["evals_per_graph"] = evals / gs.size();
  state.counters["card_mean"] = card / gs.size();
  if (gap) {  // quality against exact, over every graph of the set (outside the timed loop)
    const auto& ex = exact_results(n, count);
    double dk = 0, dl = 0, same_k = 0, same_set = 0;
    for (std::size_t j = 0; j < gs.size(); ++j) {
      const PinningResult r = solver.solve(gs[j], j);
      dk += r.cardinality - ex[j].cardinality;
      if (r.cardinality == ex[j].cardinality) {
        dl += ex[j].lambda_min - r.lambda_min;
        same_k += 1;
      }
      same_set += r.pinning == ex[j].pinning;
    }
    state.counters["card_gap_mean"] = dk / gs.size();
    state.counters["same_card_pct"] = 100.0 * same_k / gs.size();
    state.counters["same_set_pct"] = 100.0 * same_set / gs.size();
    state.counters["lambda_gap_mean_at_same_card"] = same_k > 0 ? dl / same_k : 0.0;
  }
}

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

void BM_Exact(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int count = n <= 10 ? 1000 : 200;
  run_solver(state, ExactSolver(), n, count, false);
  // Per-graph median of the thread CPU time (one pass over the set, outside the timed loop).
  std::vector<double> t;
  const ExactSolver exact;
  for (const Graph& g : graphs(n, count)) {
    const double t0 = thread_cpu_us();
    benchmark::DoNotOptimize(exact.solve(g).lambda_min);
    t.push_back(thread_cpu_us() - t0);
  }
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  state.counters["graph_median_cpu_us"] = t[t.size() / 2];
}
BENCHMARK(BM_Exact)->Arg(10)->Arg(16)->Arg(20)->Unit(benchmark::kMicrosecond);

// One pass over the 1,000 N = 10 (200 N = 16) graphs in a single iteration: a fixed amount of work, for
// instruction counts that do not depend on the timing or the machine's load, e.g.
//   valgrind --tool=callgrind --toggle-collect='pdma::pinning::ExactSolver::solve_impl*' bench_pinning
//     --benchmark_filter='BM_ExactPass/10/'   (per_graph: wall seconds per graph of the pass)
void BM_ExactPass(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto& gs = graphs(n, n <= 10 ? 1000 : 200);
  const ExactSolver exact;
  for (auto _ : state)
    for (const Graph& g : gs) benchmark::DoNotOptimize(exact.solve(g).lambda_min);
  state.counters["per_graph"] =
      benchmark::Counter(static_cast<double>(gs.size()), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ExactPass)->Arg(10)->Arg(16)->Iterations(1)->Unit(benchmark::kMillisecond);

// The warm start (ExactHint) at its best: the optimal set as the incumbent and its agents first in the priority
// (what a perfect predictor would give). The answer is the unhinted one; only the search for k* is shortened.
void BM_ExactHintOptimal(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int count = n <= 10 ? 1000 : 200;
  const auto& gs = graphs(n, count);
  const auto& ex = exact_results(n, count);
  std::vector<ExactHint> hints;
  for (std::size_t j = 0; j < gs.size(); ++j) {
    ExactHint h;
    h.incumbent = ex[j].pinning;
    h.priority = ex[j].pinning;
    for (int q = 0; q < n; ++q)
      if (std::find(h.priority.begin(), h.priority.end(), q) == h.priority.end()) h.priority.push_back(q);
    hints.push_back(std::move(h));
  }
  const ExactSolver exact;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(exact.solve(gs[i], hints[i]).lambda_min);
    i = (i + 1) % gs.size();
  }
}
BENCHMARK(BM_ExactHintOptimal)->Arg(10)->Arg(16)->Unit(benchmark::kMicrosecond);

void BM_BruteForce(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto& gs = graphs(n, 1000);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(brute_force_solve(gs[i], {}).lambda_min);
    i = (i + 1) % gs.size();
  }
}
BENCHMARK(BM_BruteForce)->Arg(10)->Unit(benchmark::kMicrosecond);

// Default GaSettings (population 60, 80 generations, stall 25) at N = 10 and 30; at N = 100 a reduced budget
// (population 30, 20 generations, stall 10), which keeps one solve to seconds.
void BM_Ga(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  GaSettings s;
  if (n >= 100) {
    s.population = 30;
    s.generations = 20;
    s.stall_generations = 10;
  }
  run_solver(state, GaSolver({}, s), n, n <= 10 ? 200 : (n <= 30 ? 5 : 2), n <= 20);
}
BENCHMARK(BM_Ga)->Arg(10)->Arg(30)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_Greedy(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  run_solver(state, GreedySolver(), n, n <= 10 ? 1000 : (n <= 30 ? 5 : 2), n <= 20);
}
BENCHMARK(BM_Greedy)->Arg(10)->Arg(30)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_Degree(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  run_solver(state, DegreeSolver(), n, n <= 10 ? 1000 : (n <= 30 ? 5 : 2), n <= 20);
}
BENCHMARK(BM_Degree)->Arg(10)->Arg(30)->Arg(100)->Unit(benchmark::kMicrosecond);

// Degraded WS(n, 4, 0.2) graphs along whole disruption paths: base topologies from seed derive_seed(2027, {n, t}),
// t = 0, 1, ..., every graph of each path, until `count` graphs. With `disconnected` the first disconnected graph of
// each path is included, as the generator's datasets do (include_disconnected); without it, the connected members.
std::vector<Graph> path_graphs(int n, int count, bool disconnected = false) {
  std::vector<Graph> v;
  for (std::uint64_t t = 0; static_cast<int>(v.size()) < count; ++t) {
    Rng rng(derive_seed(2027, {static_cast<std::uint64_t>(n), t}));
    const Graph base = connected_watts_strogatz(n, 4, 0.2, rng);
    for (auto& g : disruption_sequence(base, rng, disconnected)) v.push_back(std::move(g));
  }
  v.resize(static_cast<std::size_t>(count));
  return v;
}

double median(std::vector<double> t) {
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

// Two solvers on the same graphs, `a` first (one thread): thread CPU per graph of each, how often `a` pins fewer /
// more DGs than `b`, and the lambda_min ratio a / b where the cardinalities agree.
struct Duel {
  std::vector<double> ta, tb;
  double a_fewer = 0, a_more = 0, equal = 0, ratio_sum = 0, ratio_min = 1;
  std::pair<PinningResult, PinningResult> run(const Solver& a, const Solver& b, const Graph& g, std::uint64_t stream) {
    double t0 = thread_cpu_us();
    PinningResult ra = a.solve(g, stream);
    ta.push_back(thread_cpu_us() - t0);
    t0 = thread_cpu_us();
    PinningResult rb = b.solve(g, stream);
    tb.push_back(thread_cpu_us() - t0);
    a_fewer += ra.cardinality < rb.cardinality;
    a_more += ra.cardinality > rb.cardinality;
    if (ra.cardinality == rb.cardinality) {
      const double r = ra.lambda_min / rb.lambda_min;
      ratio_sum += r;
      ratio_min = std::min(ratio_min, r);
      equal += 1;
    }
    return {std::move(ra), std::move(rb)};
  }
  void report(benchmark::State& state) const {
    state.counters["lambda_ratio_mean_equal_k"] = equal > 0 ? ratio_sum / equal : 0.0;
    state.counters["lambda_ratio_worst_equal_k"] = equal > 0 ? ratio_min : 0.0;
  }
};

// The GA (default GaSettings, stream = graph index) against the exact solver on the same range(1) path graphs of
// N = range(0), one pass (one iteration, one thread): share of graphs where the GA pins more DGs, mean and worst
// lambda_min ratio GA / exact at equal cardinality, per-graph median and mean thread CPU time of each and their
// ratio. range(2) = 1: the generator's distribution (the first disconnected graph of each path included).
//   bench_pinning --benchmark_filter='BM_GaVsExact/(10|20|30)/300'
void BM_GaVsExact(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto gs = path_graphs(n, static_cast<int>(state.range(1)), state.range(2) != 0);
  const ExactSolver exact;
  const GaSolver ga({}, GaSettings{});
  Duel d;  // GA against exact
  double k_sum = 0;
  for (auto _ : state)
    for (std::size_t i = 0; i < gs.size(); ++i) k_sum += d.run(ga, exact, gs[i], i).second.cardinality;
  const double count = static_cast<double>(gs.size());
  state.counters["graphs"] = count;
  state.counters["kstar_mean"] = k_sum / count;
  state.counters["ga_more_pins_pct"] = 100.0 * d.a_more / count;
  d.report(state);
  state.counters["exact_median_cpu_ms"] = median(d.tb) * 1e-3;
  double mean = 0.0;
  for (double t : d.tb) mean += t;
  state.counters["exact_mean_cpu_ms"] = mean / count * 1e-3;
  state.counters["exact_max_cpu_ms"] = *std::max_element(d.tb.begin(), d.tb.end()) * 1e-3;
  state.counters["ga_median_cpu_ms"] = median(d.ta) * 1e-3;
  state.counters["time_ratio_ga_over_exact"] = median(d.ta) / median(d.tb);
}
BENCHMARK(BM_GaVsExact)->Args({10, 300, 0})->Args({20, 300, 0})->Args({30, 300, 0})->Args({40, 300, 0})
    ->Args({40, 30, 0})->Args({10, 300, 1})->Args({20, 300, 1})->Args({30, 300, 1})->Args({40, 100, 1})
    ->Args({50, 20, 1})
    ->Iterations(1)->Unit(benchmark::kSecond);

// The budgeted exact solver (ExactBudget::node_limit = range(2) search nodes per graph) against the GA (default
// GaSettings, stream = graph index) on range(1) graphs of the generator's distribution at N = range(0), one pass:
// mean cardinality of each, share of graphs where the budgeted answer pins fewer / more DGs than the GA, mean and
// worst lambda_min ratio budgeted / GA at equal cardinality, share of budgeted answers proven optimal, the mean
// proven lower bound on k* that the budgeted solve reports, median thread CPU of each and their ratio. range(3) = 1
// also solves each graph to proof (not timed): share of budgeted answers at k*, and their mean excess over k*.
//   bench_pinning --benchmark_filter='BM_BudgetedExactVsGa'
void BM_BudgetedExactVsGa(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto gs = path_graphs(n, static_cast<int>(state.range(1)), true);
  ExactBudget budget;
  budget.node_limit = state.range(2);
  const ExactSolver budgeted({}, ExactSolver::kMaxAgents, budget), exact;
  const GaSolver ga({}, GaSettings{});
  Duel d;  // budgeted against the GA
  double kb = 0, kg = 0, lb = 0, proven = 0, at_kstar = 0, excess = 0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < gs.size(); ++i) {
      const auto [b, g] = d.run(budgeted, ga, gs[i], i);
      kb += b.cardinality;
      kg += g.cardinality;
      lb += b.cardinality_lower_bound;
      proven += b.optimal;
      if (state.range(3) != 0) {
        const PinningResult e = exact.solve(gs[i]);
        at_kstar += b.cardinality == e.cardinality;
        excess += b.cardinality - e.cardinality;
      }
    }
  }
  const double count = static_cast<double>(gs.size());
  state.counters["graphs"] = count;
  state.counters["budgeted_card_mean"] = kb / count;
  state.counters["ga_card_mean"] = kg / count;
  state.counters["budgeted_lower_bound_mean"] = lb / count;
  state.counters["budgeted_fewer_pins_pct"] = 100.0 * d.a_fewer / count;
  state.counters["budgeted_more_pins_pct"] = 100.0 * d.a_more / count;
  state.counters["budgeted_proven_pct"] = 100.0 * proven / count;
  d.report(state);
  if (state.range(3) != 0) {
    state.counters["budgeted_at_kstar_pct"] = 100.0 * at_kstar / count;
    state.counters["budgeted_excess_mean"] = excess / count;
  }
  state.counters["budgeted_median_cpu_ms"] = median(d.ta) * 1e-3;
  state.counters["ga_median_cpu_ms"] = median(d.tb) * 1e-3;
  state.counters["time_ratio_ga_over_budgeted"] = median(d.tb) / median(d.ta);
}
BENCHMARK(BM_BudgetedExactVsGa)->Args({40, 100, 20000, 1})->Args({50, 20, 20000, 1})->Args({50, 100, 20000, 0})
    ->Args({50, 100, 200000, 0})->Args({64, 50, 2000, 0})->Args({64, 50, 20000, 0})->Args({64, 50, 200000, 0})
    ->Args({100, 30, 5000, 0})->Args({100, 30, 20000, 0})->Args({100, 30, 200000, 0})->Iterations(1)
    ->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
