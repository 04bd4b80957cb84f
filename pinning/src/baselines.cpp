// Baseline solvers: greedy (largest lambda_min gain per step, then drop unneeded pins) and degree (highest degree
// first). Neither is proven optimal; both report the set they reach, or every agent when rho* is unreachable.
#include <algorithm>
#include <chrono>
#include <numeric>

#include "pdma/pinning/solver.hpp"
#include "workspace.hpp"

namespace pdma::pinning {

namespace {
PinSet to_set(const std::vector<std::uint8_t>& s) {
  PinSet out;
  for (int i = 0; i < static_cast<int>(s.size()); ++i)
    if (s[i]) out.push_back(i);
  return out;
}

PinningResult finish(detail::Workspace& ws, const std::vector<std::uint8_t>& s, bool feasible, const RateParams& p,
                     std::chrono::steady_clock::time_point t0) {
  PinningResult r;
  r.pinning = to_set(s);
  r.cardinality = static_cast<int>(r.pinning.size());
  r.lambda_min = ws.lambda_min(s.data());
  r.rate = p.control_gain * r.lambda_min;
  r.feasible = feasible;
  r.optimal = false;
  r.evaluations = ws.evaluations();
  r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}
}  // namespace

GreedySolver::GreedySolver(const RateParams& params) : Solver(params) {
  params_ = RateParams(params.control_gain, params.pinning_gain, params.rho_star);
}

PinningResult GreedySolver::solve(const Graph& g, std::uint64_t /*stream*/) const {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = g.n_agents();
  detail::Workspace ws(g, params_);
  std::vector<std::uint8_t> s(n, 0);
  std::vector<std::uint8_t> all(n, 1);
  if (!ws.feasible(all.data())) return finish(ws, all, false, params_, t0);
  while (!ws.feasible(s.data())) {
    int best = -1;
    double best_lam = -1.0;
    for (int i = 0; i < n; ++i) {
      if (s[i]) continue;
      s[i] = 1;
      const double lam = ws.lambda_min(s.data());
      s[i] = 0;
      if (lam > best_lam * (1.0 + detail::kRelTol)) {
        best_lam = lam;
        best = i;
      }
    }
    s[best] = 1;
  }
  // Drop pins that are not needed, lowest id first.
  for (int i = 0; i < n; ++i) {
    if (!s[i]) continue;
    s[i] = 0;
    if (!ws.feasible(s.data())) s[i] = 1;
  }
  return finish(ws, s, true, params_, t0);
}

DegreeSolver::DegreeSolver(const RateParams& params) : Solver(params) {
  params_ = RateParams(params.control_gain, params.pinning_gain, params.rho_star);
}

PinningResult DegreeSolver::solve(const Graph& g, std::uint64_t /*stream*/) const {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = g.n_agents();
  detail::Workspace ws(g, params_);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return g.degree(a) > g.degree(b); });
  std::vector<std::uint8_t> s(n, 0);
  for (int i : order) {
    s[i] = 1;
    if (ws.feasible(s.data())) return finish(ws, s, true, params_, t0);
  }
  return finish(ws, s, false, params_, t0);
}

}  // namespace pdma::pinning
