// Pinning policies and the decision log.
#include "pdma/simulation/policy.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/simulation/stable_pinning.hpp"

namespace pdma::simulation {

namespace {

class FixedDecider final : public PinningDecider {
 public:
  explicit FixedDecider(pinning::PinSet set) : set_(std::move(set)) {}
  PolicyKind kind() const noexcept override { return PolicyKind::fixed; }
  pinning::PinSet decide(const pinning::Graph&, const std::vector<int>& ids, std::uint64_t) override {
    pinning::PinSet local;
    for (int dg : set_) {
      // Ids beyond the microgrid are refused by validate_against_case; ids of disconnected DGs are dropped here.
      const auto it = std::lower_bound(ids.begin(), ids.end(), dg);
      if (it != ids.end() && *it == dg) local.push_back(static_cast<int>(it - ids.begin()));  // else: disconnected
    }
    return local;
  }

 private:
  pinning::PinSet set_;
};

class SolverDecider final : public PinningDecider {
 public:
  SolverDecider(PolicyKind kind, std::unique_ptr<pinning::Solver> solver) : kind_(kind), solver_(std::move(solver)) {}
  PolicyKind kind() const noexcept override { return kind_; }
  pinning::PinSet decide(const pinning::Graph& g, const std::vector<int>&, std::uint64_t index) override {
    return solver_->solve(g, index).pinning;
  }

 private:
  PolicyKind kind_;
  std::unique_ptr<pinning::Solver> solver_;
};

class DnnDecider final : public PinningDecider {
 public:
  explicit DnnDecider(DnnFunction f) : f_(std::move(f)) {}
  PolicyKind kind() const noexcept override { return PolicyKind::dnn; }
  pinning::PinSet decide(const pinning::Graph& g, const std::vector<int>&, std::uint64_t) override { return f_(g); }

 private:
  DnnFunction f_;
};

// exact-stable, or dnn screened: the closed loop of `plant` on the decision's graph must meet the margin.
class StableDecider final : public PinningDecider {
 public:
  StableDecider(PolicyKind kind, const microgrid::Case& plant, const pinning::RateParams& params, double sigma,
                DnnFunction dnn)
      : kind_(kind), plant_(plant), params_(params), exact_(params), dnn_(std::move(dnn)) {
    opt_.min_damping = sigma;
    opt_.validate();
  }
  PolicyKind kind() const noexcept override { return kind_; }
  pinning::PinSet decide(const pinning::Graph& g, const std::vector<int>&, std::uint64_t) override {
    const bool all_connected = g.n_agents() == plant_.n_dgs();
    if (dnn_) {
      pinning::PinSet s = dnn_(g);
      if (!all_connected) return s;
      const StabilityScreen screen(plant_, g);
      if (screen.slowest_real_part(s) <= -opt_.min_damping) return s;
      const StableDecision d = decide_stable(screen, g, params_, opt_);
      return d.found ? d.set : s;
    }
    if (!all_connected) return exact_.solve(g).pinning;
    const StableDecision d = decide_stable(plant_, g, params_, opt_);
    return d.found ? d.set : exact_.solve(g).pinning;
  }

 private:
  PolicyKind kind_;
  microgrid::Case plant_;
  pinning::RateParams params_;
  pinning::ExactSolver exact_;
  DnnFunction dnn_;
  StableOptions opt_;
};

// Sorted, distinct, in range, or an error naming the policy.
pinning::PinSet checked_set(pinning::PinSet set, int n, PolicyKind kind) {
  std::sort(set.begin(), set.end());
  for (std::size_t i = 0; i < set.size(); ++i) {
    if (set[i] < 0 || set[i] >= n || (i > 0 && set[i] == set[i - 1]))
      throw std::runtime_error("policy " + std::string(to_string(kind)) + " returned an invalid pinning set (agent " +
                               std::to_string(set[i]) + " of " + std::to_string(n) + ")");
  }
  return set;
}

}  // namespace

std::unique_ptr<PinningDecider> make_decider(const PolicySpec& spec, const pinning::RateParams& params, DnnFunction dnn) {
  switch (spec.kind) {
    case PolicyKind::fixed: return std::make_unique<FixedDecider>(spec.set);
    case PolicyKind::exact:
      return std::make_unique<SolverDecider>(PolicyKind::exact, std::make_unique<pinning::ExactSolver>(params));
    case PolicyKind::ga:
      return std::make_unique<SolverDecider>(PolicyKind::ga, std::make_unique<pinning::GaSolver>(params, spec.ga));
    case PolicyKind::dnn:
      if (!dnn) throw InputError("policy dnn: no model loaded (give a model file with --model or policy.model)");
      return std::make_unique<DnnDecider>(std::move(dnn));
    case PolicyKind::exact_stable:
      throw InputError("policy exact-stable: needs the microgrid case whose closed loop it keeps stable");
  }
  throw std::logic_error("make_decider: unknown policy kind");
}

std::unique_ptr<PinningDecider> make_decider(const PolicySpec& spec, const pinning::RateParams& params, DnnFunction dnn,
                                             const microgrid::Case* plant_case) {
  const bool screened = spec.kind == PolicyKind::exact_stable || (spec.kind == PolicyKind::dnn && spec.stability_screen);
  if (!screened) return make_decider(spec, params, std::move(dnn));
  if (!plant_case) throw InputError("policy " + std::string(to_string(spec.kind)) + ": needs the microgrid case");
  if (spec.kind == PolicyKind::dnn && !dnn)
    throw InputError("policy dnn: no model loaded (give a model file with --model or policy.model)");
  try {
    return std::make_unique<StableDecider>(spec.kind, *plant_case, params, spec.min_damping,
                                           spec.kind == PolicyKind::dnn ? std::move(dnn) : DnnFunction{});
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("policy.min_damping: ") + e.what());
  }
}

pinning::Graph induced_subgraph(const pinning::Graph& g, const std::vector<bool>& active, std::vector<int>& ids) {
  const int n = g.n_agents();
  ids.clear();
  if (active.empty()) {
    for (int i = 0; i < n; ++i) ids.push_back(i);
    return g;
  }
  if (static_cast<int>(active.size()) != n)
    throw std::invalid_argument("induced_subgraph: " + std::to_string(active.size()) + " activity flags for " +
                                std::to_string(n) + " agents");
  std::vector<int> local(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i)
    if (active[i]) {
      local[i] = static_cast<int>(ids.size());
      ids.push_back(i);
    }
  if (ids.empty()) throw std::invalid_argument("induced_subgraph: no active agent");
  pinning::Graph sub(static_cast<int>(ids.size()));
  for (const auto& e : g.edges())
    if (local[e.u] >= 0 && local[e.v] >= 0) sub.add_edge(local[e.u], local[e.v]);
  return sub;
}

PolicyEngine::PolicyEngine(std::unique_ptr<PinningDecider> decider, const pinning::RateParams& params, double delay)
    : decider_(std::move(decider)), params_(params), delay_(delay) {
  if (!decider_) throw std::invalid_argument("policy engine: no decider");
  if (!(std::isfinite(delay) && delay >= 0.0))
    throw std::invalid_argument("policy engine: field 'decision_delay' = " + std::to_string(delay) + ": expected >= 0 s");
}

RateInForce PolicyEngine::evaluate(const pinning::Graph& g, const pinning::PinSet& set, const std::vector<bool>& active) const {
  std::vector<int> ids;
  const pinning::Graph sub = induced_subgraph(g, active, ids);
  pinning::PinSet local;
  for (int p : set) {
    const auto it = std::lower_bound(ids.begin(), ids.end(), p);
    if (it != ids.end() && *it == p) local.push_back(static_cast<int>(it - ids.begin()));
  }
  const pinning::PinningResult r = pinning::evaluate_set(sub, local, params_);
  return {r.lambda_min, r.rate, r.feasible};
}

const Decision& PolicyEngine::decide(double t, const pinning::Graph& g, const std::vector<bool>& active, bool initial) {
  std::vector<int> ids;
  const pinning::Graph sub = induced_subgraph(g, active, ids);
  const auto t0 = std::chrono::steady_clock::now();
  pinning::PinSet local = decider_->decide(sub, ids, decisions_.size());
  const auto t1 = std::chrono::steady_clock::now();
  local = checked_set(std::move(local), sub.n_agents(), decider_->kind());
  Decision d;
  d.time = t;
  d.effective_time = initial ? t : t + delay_;
  d.policy = decider_->kind();
  for (int i : local) d.set.push_back(ids[i]);
  const pinning::PinningResult r = pinning::evaluate_set(sub, local, params_);
  d.lambda_min = r.lambda_min;
  d.rate = r.rate;
  d.feasible = r.feasible;
  d.latency_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
  d.n_links = sub.n_edges();
  decisions_.push_back(std::move(d));
  return decisions_.back();
}

}  // namespace pdma::simulation
