// Solver plumbing shared by every solver: names, evaluate_set, the brute-force reference, make_solver.
#include "pdma/pinning/solver.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <stdexcept>
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/pinning/detail/ldlt.hpp"
#include "pdma/pinning/detail/tolerance.hpp"

namespace pdma::pinning {

std::string_view to_string(SolverKind kind) noexcept {
  switch (kind) {
    case SolverKind::exact: return "exact";
    case SolverKind::ga: return "ga";
    case SolverKind::greedy: return "greedy";
    case SolverKind::degree: return "degree";
  }
  return "unknown";
}

SolverKind parse_solver_kind(std::string_view name) {
  for (SolverKind k : {SolverKind::exact, SolverKind::ga, SolverKind::greedy, SolverKind::degree})
    if (name == to_string(k)) return k;
  throw InputError("solver '" + std::string(name) + "': expected one of exact, ga, greedy, degree");
}

std::unique_ptr<Solver> make_solver(SolverKind kind, const RateParams& params, const GaSettings& ga) {
  switch (kind) {
    case SolverKind::exact: return std::make_unique<ExactSolver>(params);
    case SolverKind::ga: return std::make_unique<GaSolver>(params, ga);
    case SolverKind::greedy: return std::make_unique<GreedySolver>(params);
    case SolverKind::degree: return std::make_unique<DegreeSolver>(params);
  }
  throw std::invalid_argument("make_solver: unknown solver kind");
}

PinningResult evaluate_set(const Graph& g, const PinSet& pins, const RateParams& params) {
  const RateParams p(params.control_gain, params.pinning_gain, params.rho_star);  // validates
  const auto t0 = std::chrono::steady_clock::now();
  PinSet sorted = pins;
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    if (sorted[i] < 0 || sorted[i] >= g.n_agents())
      throw std::invalid_argument("pinning set: agent DG" + std::to_string(sorted[i] + 1) + " out of range DG1..DG" +
                                  std::to_string(g.n_agents()));
    if (i > 0 && sorted[i] == sorted[i - 1])
      throw std::invalid_argument("pinning set: agent DG" + std::to_string(sorted[i] + 1) + " listed twice");
  }
  PinningResult r;
  r.pinning = sorted;
  r.cardinality = static_cast<int>(sorted.size());
  r.lambda_min = lambda_min(g, sorted, p.pinning_gain);
  r.rate = p.control_gain * r.lambda_min;
  r.feasible = r.lambda_min >= detail::feasibility_shift(p);
  r.optimal = false;
  r.evaluations = 1;
  r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

PinningResult brute_force_solve(const Graph& g, const RateParams& params) {
  const RateParams p(params.control_gain, params.pinning_gain, params.rho_star);
  const int n = g.n_agents();
  if (n > 16) throw std::invalid_argument("brute_force_solve: N = " + std::to_string(n) + ": at most 16 agents");
  const auto t0 = std::chrono::steady_clock::now();
  RateEvaluator ev(n, p);
  ev.set_graph(g);
  const double feasible_from = detail::feasibility_shift(p);
  const std::uint32_t full = (1u << n) - 1u;
  std::vector<double> lam(full + 1u);
  std::vector<std::uint8_t> pinned(n);
  int kstar = n + 1;
  for (std::uint32_t mask = 0; mask <= full; ++mask) {
    for (int i = 0; i < n; ++i) pinned[i] = static_cast<std::uint8_t>((mask >> i) & 1u);
    lam[mask] = ev.lambda_min(pinned.data());
    if (lam[mask] >= feasible_from) kstar = std::min(kstar, std::popcount(mask));
  }
  PinningResult r;
  r.evaluations = static_cast<std::int64_t>(full) + 1;
  auto to_set = [n](std::uint32_t mask) {
    PinSet s;
    for (int i = 0; i < n; ++i)
      if ((mask >> i) & 1u) s.push_back(i);
    return s;
  };
  if (kstar > n) {  // infeasible: the best achievable rate is with every agent pinned (monotonicity)
    r.pinning = to_set(full);
    r.lambda_min = lam[full];
    r.feasible = false;
  } else {
    double best = -1.0;
    for (std::uint32_t mask = 0; mask <= full; ++mask)
      if (std::popcount(mask) == kstar) best = std::max(best, lam[mask]);
    // Tie rule: the lexicographically smallest agent list among the sets within 1e-12 (relative) of the maximum.
    bool have = false;
    PinSet chosen;
    for (std::uint32_t mask = 0; mask <= full; ++mask) {
      if (std::popcount(mask) != kstar || lam[mask] < best * (1.0 - detail::kRelTol)) continue;
      PinSet s = to_set(mask);
      if (!have || s < chosen) {
        chosen = s;
        r.lambda_min = lam[mask];
        have = true;
      }
    }
    r.pinning = chosen;
    r.feasible = true;
    r.optimal = true;
  }
  r.cardinality = static_cast<int>(r.pinning.size());
  r.rate = p.control_gain * r.lambda_min;
  r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace pdma::pinning
