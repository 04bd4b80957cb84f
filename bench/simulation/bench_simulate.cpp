// The paper's Case 1 and Case 2 on cases/mg38.json (278 states, 6.5 s simulated, 1 ms outputs) through simulate():
// wall time per run, the real-time factor (simulated / wall), solver counters; the dense vs sparse (KLU) Newton
// solver on Case 1 in the same run (the baseline); and the in-loop decision latency of the dnn, exact and ga
// policies on G^b (the graph after the first disruption), as the PolicyEngine measures it.
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/simulation/policy.hpp"
#include "pdma/simulation/simulate.hpp"

namespace ps = pdma::simulation;
namespace fs = std::filesystem;

namespace {

const std::string kSrc = PDMA_SOURCE_DIR;

void run_case(benchmark::State& state, const std::string& scenario, ps::PolicyKind policy,
              ps::LinearSolverKind solver = ps::LinearSolverKind::automatic) {
  ps::SimulateOptions o;
  o.case_path = kSrc + "/cases/mg38.json";
  o.scenario_path = kSrc + "/cases/scenarios/" + scenario + ".json";
  o.out = fs::temp_directory_path() / ("pdma-bench-" + scenario + ".h5");
  o.policy = policy;
  o.write_summary = false;
  o.linear_solver = solver;
  if (policy == ps::PolicyKind::dnn) o.model_path = kSrc + "/models/n10-ws-k4.json";
  
  ps::SimulateReport r;
  for (auto _ : state) r = ps::simulate(o);
  const auto& s = r.result.stats;
  state.counters["steps"] = static_cast<double>(s.steps);
  state.counters["rhs"] = static_cast<double>(s.rhs_evals);
  state.counters["jac"] = static_cast<double>(s.jac_evals);
  state.counters["lu"] = static_cast<double>(s.lin_setups);
  state.counters["loop_s"] = r.result.wall_time_s;
  state.counters["x_realtime"] = r.simulated_s / r.result.wall_time_s;
  fs::remove(o.out);
}

void BM_Case1_Exact(benchmark::State& s) { run_case(s, "case1", ps::PolicyKind::exact); }
void BM_Case1_Exact_Dense(benchmark::State& s) { run_case(s, "case1", ps::PolicyKind::exact, ps::LinearSolverKind::dense); }
void BM_Case2_Dnn(benchmark::State& s) { run_case(s, "case2", ps::PolicyKind::dnn); }
void BM_Case2_Fixed(benchmark::State& s) { run_case(s, "case2", ps::PolicyKind::fixed); }

void decision(benchmark::State& state, ps::PolicyKind kind) {
  const pdma::pinning::Graph gb = pdma::pinning::read_graph_file(kSrc + "/cases/comm/paper-gb.json");
  const pdma::pinning::RateParams params(30.0, 1.0, 10.0);
  ps::PolicySpec spec;
  spec.kind = kind;
  static const pdma::infer::Model model = pdma::infer::load_model(kSrc + "/models/n10-ws-k4.json");
  ps::DnnFunction dnn = kind == ps::PolicyKind::dnn ? ps::make_dnn_function(model, 10) : ps::DnnFunction{};
  ps::PolicyEngine engine(ps::make_decider(spec, params, dnn), params, 0.0);
  double t = 0.0;
  for (auto _ : state) {
    const ps::Decision& d = engine.decide(t, gb, {}, t == 0.0);
    benchmark::DoNotOptimize(d.rate);
    t += 1.0;
  }
  // The engine's own latency figure (the decider alone, without the rate evaluation of the log): median.
  std::vector<double> lat;
  for (const auto& d : engine.decisions()) lat.push_back(d.latency_us);
  std::nth_element(lat.begin(), lat.begin() + static_cast<long>(lat.size() / 2), lat.end());
  state.counters["decider_us_p50"] = lat[lat.size() / 2];
}
void BM_Decision_Dnn(benchmark::State& s) { decision(s, ps::PolicyKind::dnn); }
void BM_Decision_Exact(benchmark::State& s) { decision(s, ps::PolicyKind::exact); }
void BM_Decision_Ga(benchmark::State& s) { decision(s, ps::PolicyKind::ga); }

}  // namespace

BENCHMARK(BM_Case1_Exact)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Case1_Exact_Dense)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Case2_Dnn)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Case2_Fixed)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Decision_Dnn)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Decision_Exact)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Decision_Ga)->Unit(benchmark::kMicrosecond)->Iterations(20);
BENCHMARK_MAIN();
