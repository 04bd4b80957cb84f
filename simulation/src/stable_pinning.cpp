// Stability-constrained pinning (stable_pinning.hpp): shared linearisation, candidates in the exact order.
#include "pdma/simulation/stable_pinning.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "pdma/core/error.hpp"
#include "pdma/microgrid/modal.hpp"
#include "pdma/microgrid/model.hpp"

namespace pdma::simulation {

StabilityScreen::StabilityScreen(const microgrid::Case& c, const pinning::Graph& g) {
  const int m = c.n_dgs();
  if (g.n_agents() != m)
    throw InputError(c.source + ": the communication graph has " + std::to_string(g.n_agents()) +
                     " agents, the case " + std::to_string(m) + " DGs");
  microgrid::Case cc = c;
  cc.secondary.links.clear();
  for (const pinning::Edge& e : g.edges()) cc.secondary.links.emplace_back(std::min(e.u, e.v), std::max(e.u, e.v));
  cc.secondary.pinned.clear();
  for (int k = 0; k < m; ++k) cc.secondary.pinned.push_back(k);
  microgrid::OperatingPoint op = microgrid::operating_point(cc, microgrid::ControlMode::Secondary);
  if (!op.ok())
    throw InputError(c.source + ": no secondary-control steady state on this graph (" + op.equilibrium.message + ")");
  microgrid::Model& model = *op.model;
  const int n = model.size();
  const std::vector<int> frozen = model.frozen_states();
  std::vector<int> keep;
  for (int i = 0, f = 0; i < n; ++i) {
    if (f < static_cast<int>(frozen.size()) && frozen[static_cast<std::size_t>(f)] == i) {
      ++f;
      continue;
    }
    keep.push_back(i);
  }
  const int r = static_cast<int>(keep.size());
  Eigen::MatrixXd J(n, n);
  auto reduced = [&](const std::vector<int>& pins) {
    model.set_pinned(pins);
    model.jacobian(0.0, op.equilibrium.x, J);
    Eigen::MatrixXd A(r, r);
    for (int a = 0; a < r; ++a)
      for (int b = 0; b < r; ++b) A(a, b) = J(keep[static_cast<std::size_t>(a)], keep[static_cast<std::size_t>(b)]);
    return A;
  };
  A0_ = reduced({});
  B_.reserve(static_cast<std::size_t>(m));
  for (int k = 0; k < m; ++k) B_.push_back(reduced({k}) - A0_);
}

double StabilityScreen::slowest_real_part(const pinning::PinSet& set) const {
  Eigen::MatrixXd A = A0_;
  for (int k : set) {
    if (k < 0 || k >= static_cast<int>(B_.size()))
      throw std::invalid_argument("StabilityScreen: DG index " + std::to_string(k) + " out of range");
    A += B_[static_cast<std::size_t>(k)];
  }
  return microgrid::balanced_eigenvalues(A)(0).real();
}

void StableOptions::validate() const {
  if (!(min_damping >= 0.0) || !std::isfinite(min_damping))
    throw std::invalid_argument("min_damping: expected a finite number >= 0 (1/s)");
  if (max_candidates < 0) throw std::invalid_argument("max_candidates: expected >= 0 (0 = no limit)");
}

std::vector<StableCandidate> ordered_feasible_sets(const pinning::Graph& g, const pinning::RateParams& params) {
  const int n = g.n_agents();
  if (n > 16) throw std::invalid_argument("ordered_feasible_sets: at most 16 agents, got " + std::to_string(n));
  Eigen::MatrixXd L(n, n);
  g.laplacian(L);
  std::vector<StableCandidate> out;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es;
  for (unsigned mask = 1; mask < (1u << n); ++mask) {
    Eigen::MatrixXd M = L;
    pinning::PinSet s;
    for (int i = 0; i < n; ++i)
      if (mask & (1u << i)) {
        M(i, i) += params.pinning_gain;
        s.push_back(i);
      }
    es.compute(M, Eigen::EigenvaluesOnly);
    const double rate = params.control_gain * es.eigenvalues()(0);
    // The feasibility rule of pinning::RateEvaluator: rate >= rho* up to a relative 1e-12.
    if (rate >= params.rho_star * (1.0 - 1e-12)) out.push_back({std::move(s), rate, 0.0});
  }
  std::sort(out.begin(), out.end(), [](const StableCandidate& a, const StableCandidate& b) {
    if (a.set.size() != b.set.size()) return a.set.size() < b.set.size();
    if (std::abs(a.rate - b.rate) > 1e-12 * std::max(std::abs(a.rate), std::abs(b.rate))) return a.rate > b.rate;
    return a.set < b.set;
  });
  return out;
}

StableDecision decide_stable(const StabilityScreen& screen, const pinning::Graph& g, const pinning::RateParams& params,
                             const StableOptions& opt) {
  opt.validate();
  const auto t0 = std::chrono::steady_clock::now();
  StableDecision d;
  const std::vector<StableCandidate> cands = ordered_feasible_sets(g, params);
  if (!cands.empty()) d.k_star = static_cast<int>(cands.front().set.size());
  for (const StableCandidate& c : cands) {
    if (opt.max_candidates > 0 && static_cast<int>(d.checked.size()) >= opt.max_candidates) break;
    StableCandidate k = c;
    k.slowest_real = screen.slowest_real_part(k.set);
    d.checked.push_back(k);
    if (k.slowest_real <= -opt.min_damping) {
      d.found = true;
      d.set = k.set;
      d.rate = k.rate;
      d.slowest_real = k.slowest_real;
      break;
    }
  }
  d.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return d;
}

StableDecision decide_stable(const microgrid::Case& c, const pinning::Graph& g, const pinning::RateParams& params,
                             const StableOptions& opt) {
  opt.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const StabilityScreen screen(c, g);
  StableDecision d = decide_stable(screen, g, params, opt);
  d.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return d;
}

namespace {
std::vector<int> one_based(const pinning::PinSet& s) {
  std::vector<int> v;
  for (int i : s) v.push_back(i + 1);
  return v;
}
std::string dg_list(const pinning::PinSet& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", DG" : "DG") + std::to_string(s[i] + 1);
  return out.empty() ? "(none)" : out;
}
}  // namespace

nlohmann::json to_json(const StableDecision& d, const StableOptions& opt) {
  nlohmann::json j;
  j["found"] = d.found;
  j["pinning"] = one_based(d.set);
  j["rate"] = d.rate;
  j["slowest_real"] = d.slowest_real;
  j["min_damping"] = opt.min_damping;
  j["k_star"] = d.k_star;
  nlohmann::json c = nlohmann::json::array();
  for (const StableCandidate& k : d.checked)
    c.push_back({{"pinning", one_based(k.set)}, {"rate", k.rate}, {"slowest_real", k.slowest_real}});
  j["checked"] = c;
  j["elapsed_us"] = d.elapsed_s * 1e6;
  return j;
}

void write_stable_decision(std::ostream& os, const StableDecision& d, const StableOptions& opt,
                           const pinning::RateParams& params) {
  os << "stability-constrained pinning: rate >= rho* = " << params.rho_star << " 1/s and slowest real part <= "
     << (opt.min_damping > 0.0 ? -opt.min_damping : 0.0) << " 1/s\n";
  os << "candidates checked (exact order, k* = " << d.k_star << "):\n";
  for (const StableCandidate& k : d.checked)
    os << "  {" << dg_list(k.set) << "}  rate " << k.rate << " 1/s, slowest real part " << k.slowest_real << " 1/s"
       << (k.slowest_real <= -opt.min_damping ? "  <- meets the margin" : "") << "\n";
  if (d.found)
    os << "pinning set:  {" << dg_list(d.set) << "}\nrate:         " << d.rate << " 1/s\nslowest real: " << d.slowest_real
       << " 1/s\n";
  else
    os << "pinning set:  none meets rho* with that margin\n";
  os << "time:         " << d.elapsed_s * 1e3 << " ms (linearisation included)\n";
}

}  // namespace pdma::simulation
