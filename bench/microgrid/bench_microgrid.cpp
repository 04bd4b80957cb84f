// Benchmarks of the microgrid model on the shipped cases (run from a Release build; docs/performance.md):
//   power flow of mg38 in both modes; rhs and Jacobian of the dynamic model (mg38, mg38-5dg, dg4); the whole
//   modal analysis (linearise + balance + eigenvectors + participation) and eigenvalues alone.
// Baseline in the same run: BM_Rhs is the unit against which the Jacobian is quoted (Jacobian / rhs ratio);
// a dense finite-difference Jacobian (n + 1 rhs calls) is measured as the naive alternative.
#include <benchmark/benchmark.h>

#include <string>

#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/microgrid/power_flow.hpp"

using namespace pdma::microgrid;

namespace {
const char* kCases[] = {"mg38", "mg38-5dg", "dg4"};

Case load(int i) { return load_case(std::string(PDMA_SOURCE_DIR) + "/cases/" + kCases[i] + ".json"); }

struct Fixture {
  OperatingPoint op;
  explicit Fixture(int i) : op(operating_point(load(i), load(i).control)) {}
};

void BM_PowerFlow(benchmark::State& st) {
  const Case c = load(0);
  const PowerFlowMode m = st.range(0) == 0 ? PowerFlowMode::Secondary : PowerFlowMode::Primary;
  int it = 0;
  for (auto _ : st) {
    PowerFlowResult r = solve_power_flow(c, {m});
    it = r.iterations;
    benchmark::DoNotOptimize(r.V.data());
  }
  st.SetLabel(std::string("mg38 ") + to_string(m) + ", " + std::to_string(it) + " Newton iterations");
}
BENCHMARK(BM_PowerFlow)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_Rhs(benchmark::State& st) {
  Fixture f(static_cast<int>(st.range(0)));
  const Model& m = *f.op.model;
  Eigen::VectorXd dx(m.size());
  for (auto _ : st) {
    m.rhs(0.0, f.op.equilibrium.x, dx);
    benchmark::DoNotOptimize(dx.data());
  }
  st.SetLabel(std::string(kCases[st.range(0)]) + ", n = " + std::to_string(m.size()));
}
BENCHMARK(BM_Rhs)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_Jacobian(benchmark::State& st) {
  Fixture f(static_cast<int>(st.range(0)));
  const Model& m = *f.op.model;
  Eigen::MatrixXd J(m.size(), m.size());
  m.jacobian(0.0, f.op.equilibrium.x, J);  // builds the sparsity pattern once
  for (auto _ : st) {
    m.jacobian(0.0, f.op.equilibrium.x, J);
    benchmark::DoNotOptimize(J.data());
  }
  st.SetLabel(std::string(kCases[st.range(0)]) + ", n = " + std::to_string(m.size()));
}
BENCHMARK(BM_Jacobian)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_JacobianFiniteDifference(benchmark::State& st) {
  Fixture f(static_cast<int>(st.range(0)));
  const Model& m = *f.op.model;
  const int n = m.size();
  Eigen::MatrixXd J(n, n);
  Eigen::VectorXd x = f.op.equilibrium.x, f0(n), f1(n);
  for (auto _ : st) {
    m.rhs(0.0, x, f0);
    for (int j = 0; j < n; ++j) {
      const double xj = x(j), h = 1e-7 * std::max(1.0, std::abs(xj));
      x(j) = xj + h;
      m.rhs(0.0, x, f1);
      x(j) = xj;
      J.col(j) = (f1 - f0) / h;
    }
    benchmark::DoNotOptimize(J.data());
  }
  st.SetLabel(std::string(kCases[st.range(0)]) + " forward differences (baseline)");
}
BENCHMARK(BM_JacobianFiniteDifference)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_ModalAnalysis(benchmark::State& st) {
  Fixture f(static_cast<int>(st.range(0)));
  for (auto _ : st) {
    ModalAnalysis ma(*f.op.model, f.op.equilibrium.x);
    ma.compute();
    benchmark::DoNotOptimize(ma.eigenvalues().data());
  }
  st.SetLabel(std::string(kCases[st.range(0)]) + ", eigenvectors + participation");
}
BENCHMARK(BM_ModalAnalysis)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_Eigenvalues(benchmark::State& st) {
  Fixture f(static_cast<int>(st.range(0)));
  ModalAnalysis ma(*f.op.model, f.op.equilibrium.x);
  ma.compute();
  const Eigen::MatrixXd A = ma.state_matrix();
  for (auto _ : st) {
    Eigen::VectorXcd l = balanced_eigenvalues(A);
    benchmark::DoNotOptimize(l.data());
  }
  st.SetLabel(std::string(kCases[st.range(0)]) + ", eigenvalues only, " + std::to_string(A.rows()) + " states");
}
BENCHMARK(BM_Eigenvalues)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_OperatingPoint(benchmark::State& st) {
  const Case c = load(0);
  for (auto _ : st) {
    OperatingPoint op = operating_point(c, ControlMode::Secondary);
    benchmark::DoNotOptimize(op.equilibrium.x.data());
  }
  st.SetLabel("mg38: power flow + x0 + residual check");
}
BENCHMARK(BM_OperatingPoint)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
