// The CVODE wrapper on a stiff linear test system of the size of the paper's microgrid model, run like a scenario:
// 6.5 s simulated, 1 ms outputs, re-initialised at 3 event times. Baseline in the same run: the bare cost of the
// rhs evaluations alone (one per output).
//   x' = A x + b(t),  A = -(D + S) with D = diag(logspace(0, 4)) (rates 1 .. 1e4 1/s) and S a symmetric coupling
//   (chain, 0.3 of the smaller neighbouring rate), b a piecewise-constant input changed at 0.5, 2.5 and 4.5 s.
#include <cmath>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "pdma/simulation/integrator.hpp"

namespace ps = pdma::simulation;

namespace {

class StiffChain final : public ps::OdeSystem {
 public:
  explicit StiffChain(int n) : n_(n), A_(Eigen::MatrixXd::Zero(n, n)), b_(Eigen::VectorXd::Ones(n)) {
    for (int i = 0; i < n; ++i) A_(i, i) = -std::pow(10.0, 4.0 * i / std::max(1, n - 1));
    for (int i = 0; i + 1 < n; ++i) {
      const double c = 0.3 * std::min(-A_(i, i), -A_(i + 1, i + 1));
      A_(i, i + 1) = A_(i + 1, i) = c;
    }
  }
  int size() const override { return n_; }
  std::vector<std::string> state_names() const override {
    std::vector<std::string> s;
    for (int i = 0; i < n_; ++i) s.push_back(std::string("x").append(std::to_string(i)));
    return s;
  }
  void rhs(double, ps::ConstVectorMap x, ps::VectorMap dx) override { dx.noalias() = A_ * x + b_; }
  void jacobian(double, ps::ConstVectorMap, ps::MatrixMap J) override { J = A_; }
  void scale_input(double s) { b_ = Eigen::VectorXd::Constant(n_, s); }

 private:
  int n_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

void BM_ScenarioLikeRun(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  StiffChain sys(n);
  ps::IntegratorSettings s;
  s.rtol = 1e-6;
  s.atol = 1e-8;
  ps::Integrator integ(sys, s);
  const double bounds[] = {0.0, 0.5, 2.5, 4.5, 6.5}, input[] = {1.0, 0.5, 2.0, 1.0};
  for (auto _ : state) {
    integ.reset_stats();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    long k = 1;
    for (int seg = 0; seg < 4; ++seg) {
      sys.scale_input(input[seg]);
      integ.reinit(bounds[seg], x, bounds[seg + 1]);
      for (; k * 1e-3 <= bounds[seg + 1] + 1e-12; ++k) x = integ.advance(std::min(k * 1e-3, bounds[seg + 1]));
    }
    benchmark::DoNotOptimize(x.data());
  }
  const auto& st = integ.stats();
  state.counters["steps"] = static_cast<double>(st.steps);
  state.counters["rhs"] = static_cast<double>(st.rhs_evals);
  state.counters["jac"] = static_cast<double>(st.jac_evals);
  state.counters["setups"] = static_cast<double>(st.lin_setups);
  state.counters["x_realtime"] = benchmark::Counter(6.5 * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ScenarioLikeRun)->Arg(40)->Arg(160)->Arg(320)->Unit(benchmark::kMillisecond);

// Baseline: 6500 rhs evaluations (one per output time) without any solver.
void BM_RhsOnly(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  StiffChain sys(n);
  Eigen::VectorXd x = Eigen::VectorXd::Ones(n), dx(n);
  for (auto _ : state) {
    for (int k = 0; k < 6500; ++k) sys.rhs(k * 1e-3, ps::ConstVectorMap(x.data(), n), ps::VectorMap(dx.data(), n));
    benchmark::DoNotOptimize(dx.data());
  }
}
BENCHMARK(BM_RhsOnly)->Arg(40)->Arg(160)->Arg(320)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
