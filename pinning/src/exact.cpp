// Exact solver for (33)-(34) by a depth-first search over pin/no-pin decisions with an incremental Cholesky
// factorisation. See docs/pinning.md for the argument that the result is optimal.
//
// M_S(t) = L + C Psi_S - t I. Agents are decided in the order 0..N-1; the leading i x i block of M_S(t) depends only
// on the decisions for agents 0..i-1, so row i of its Cholesky factor is computed once per search node. A leading
// principal block that is not positive definite means lambda_min(M_S) <= t for every completion (Cauchy interlacing),
// so the whole subtree is cut. For each cardinality k (from the number of connected components upwards) the
// search runs with t = mu* (1 - 1e-12); the first set reached is feasible and k* = k. The search then continues
// in the same order with t raised to lambda_min(best) (1 + 1e-12): a later set replaces the incumbent only when it is
// better by more than the tie tolerance, which is the tie rule (lexicographically smallest agent list) because
// sets of one size are visited in lexicographic order (pin branch first).
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

#include "pdma/pinning/detail/cholesky.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::pinning {

namespace {

class ExactSearch {
 public:
  ExactSearch(const Graph& g, const RateParams& p)
      : n_(g.n_agents()), c_(p.pinning_gain), a_(static_cast<std::size_t>(n_) * n_), r_(a_.size()), s_(n_, 0),
        best_(n_, 0), comp_last_(n_, -1), comp_of_(n_), comp_pins_(n_, 0) {
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j)
        a_[idx(i, j)] = i == j ? static_cast<double>(g.degree(i)) : (g.has_edge(i, j) ? -1.0 : 0.0);
    comp_of_ = g.component_labels();
    for (int i = 0; i < n_; ++i) comp_last_[comp_of_[i]] = i;
    n_comp_ = 0;
    for (int c : comp_of_) n_comp_ = std::max(n_comp_, c + 1);
    mu_feasible_ = detail::feasibility_shift(p);
  }

  int n_components() const { return n_comp_; }
  std::int64_t nodes() const { return nodes_; }
  std::int64_t eigen_solves() const { return eigen_solves_; }

  /// Searches the k-sets; true when one is feasible (then best_set() / best_lambda() hold the optimum of size k).
  bool run(int k) {
    k_ = k;
    t_ = mu_feasible_;
    found_ = false;
    cut_ = n_;
    std::fill(comp_pins_.begin(), comp_pins_.end(), 0);
    dfs(0, 0);
    return found_;
  }

  PinSet best_set() const {
    PinSet s;
    for (int i = 0; i < n_; ++i)
      if (best_[i]) s.push_back(i);
    return s;
  }
  double best_lambda() const { return best_lambda_; }

  double lambda_of(const std::vector<std::uint8_t>& s) {
    ++eigen_solves_;
    if (n_ == 1) return a_[0] + (s[0] ? c_ : 0.0);
    Eigen::MatrixXd m(n_, n_);
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j) m(i, j) = a_[idx(i, j)] + (i == j && s[i] ? c_ : 0.0);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m, Eigen::EigenvaluesOnly);
    return es.eigenvalues()(0);
  }

 private:
  std::size_t idx(int i, int j) const { return static_cast<std::size_t>(i) * n_ + j; }

  // Off-diagonal part of row i of the factor of M(t) from rows 0..i-1; returns the pivot without the pin, d0.
  double factor_row(int i) {
    double* ri = &r_[idx(i, 0)];
    const double* ai = &a_[idx(i, 0)];
    double d = ai[i] - t_;
    for (int j = 0; j < i; ++j) {
      const double* rj = &r_[idx(j, 0)];
      double x = ai[j];
      for (int q = 0; q < j; ++q) x -= ri[q] * rj[q];
      x /= rj[j];
      ri[j] = x;
      d -= x * x;
    }
    return d;
  }

  double pivot_without_pin(int i) const {
    const double* ri = &r_[idx(i, 0)];
    double d = a_[idx(i, i)] - t_;
    for (int q = 0; q < i; ++q) d -= ri[q] * ri[q];
    return d;
  }

  void leaf() {
    const double lam = lambda_of(s_);
    found_ = true;
    best_ = s_;
    best_lambda_ = lam;
    // Raise the threshold: only sets better by more than the tie tolerance may replace this one.
    t_ = lam * (1.0 + detail::kRelTol);
    // Refactor the current path under the new threshold; the first failing row is where the search resumes.
    int f = n_;
    for (int i = 0; i < n_; ++i) {
      const double d = factor_row(i) + (s_[i] ? c_ : 0.0);
      if (!(d > 0.0)) {
        f = i;
        break;
      }
      r_[idx(i, i)] = std::sqrt(d);
    }
    cut_ = std::min(f, n_ - 1);
  }

  void dfs(int i, int used) {
    ++nodes_;
    if (i == n_) {
      leaf();
      return;
    }
    const int need = k_ - used;
    const int remaining = n_ - i;
    double d0 = factor_row(i);
    const int comp = comp_of_[i];
    // The last agent of a component without a pin must be pinned (a component without a pin has lambda = 0).
    const bool must_pin = comp_last_[comp] == i && comp_pins_[comp] == 0;
    if (need > 0 && d0 + c_ > 0.0) {
      s_[i] = 1;
      ++comp_pins_[comp];
      r_[idx(i, i)] = std::sqrt(d0 + c_);
      dfs(i + 1, used + 1);
      --comp_pins_[comp];
      s_[i] = 0;
      if (cut_ < i) return;
      if (cut_ == i) cut_ = n_;
      d0 = pivot_without_pin(i);  // the threshold may have risen inside the subtree
    }
    if (need < remaining && !must_pin && d0 > 0.0) {
      s_[i] = 0;
      r_[idx(i, i)] = std::sqrt(d0);
      dfs(i + 1, used);
      if (cut_ == i) cut_ = n_;
    }
  }

  int n_;
  double c_;
  std::vector<double> a_;  // L, row-major
  std::vector<double> r_;  // Cholesky factor rows of M(t) along the current path
  std::vector<std::uint8_t> s_, best_;
  std::vector<int> comp_last_, comp_of_, comp_pins_;
  int n_comp_ = 0;
  int k_ = 0;
  double t_ = 0.0, mu_feasible_ = 0.0, best_lambda_ = 0.0;
  bool found_ = false;
  int cut_ = 0;
  std::int64_t nodes_ = 0, eigen_solves_ = 0;
};

}  // namespace

ExactSolver::ExactSolver(const RateParams& params, int max_agents) : Solver(params), max_agents_(max_agents) {
  params_ = RateParams(params.control_gain, params.pinning_gain, params.rho_star);  // validates
  if (max_agents < 1 || max_agents > 64)
    throw std::invalid_argument("ExactSolver: max_agents = " + std::to_string(max_agents) + ": expected 1..64");
}

PinningResult ExactSolver::solve(const Graph& g, std::uint64_t /*stream*/) const {
  const int n = g.n_agents();
  if (n < 1) throw std::invalid_argument("ExactSolver: empty graph");
  if (n > max_agents_)
    throw std::invalid_argument("ExactSolver: N = " + std::to_string(n) + " exceeds max_agents = " +
                                std::to_string(max_agents_) + " (use the GA for large graphs)");
  const auto t0 = std::chrono::steady_clock::now();
  ExactSearch search(g, params_);
  PinningResult r;
  bool solved = false;
  for (int k = std::max(1, search.n_components()); k <= n && !solved; ++k) solved = search.run(k);
  if (solved) {
    r.pinning = search.best_set();
    r.lambda_min = search.best_lambda();
    r.feasible = true;
    r.optimal = true;
  } else {
    // Even pinning every agent misses rho* (lambda_min(L + C I) = C < mu*): report the best achievable rate.
    r.pinning.resize(n);
    for (int i = 0; i < n; ++i) r.pinning[i] = i;
    r.lambda_min = search.lambda_of(std::vector<std::uint8_t>(n, 1));
    r.feasible = false;
    r.optimal = false;
  }
  r.cardinality = static_cast<int>(r.pinning.size());
  r.rate = params_.control_gain * r.lambda_min;
  r.evaluations = search.nodes() + search.eigen_solves();
  r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace pdma::pinning
