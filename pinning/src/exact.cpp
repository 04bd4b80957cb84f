// Exact solver for (33)-(34) by a depth-first search over pin/no-pin decisions with an incremental (right-looking)
// LDL^T elimination. See docs/pinning.md for the argument that the result is optimal.
//
// M_S(t) = L + C Psi_S - t I. Agents are decided in the order 0..N-1; after agents 0..i-1 are eliminated, the Schur
// complement T_i depends on later pins only through +C on their diagonal, so each search node costs one rank-one
// update. A non-positive pivot means the leading block is not positive definite, hence lambda_min(M_S) <= t for every
// completion (Cauchy interlacing), and the subtree is cut; a Schur-diagonal look-ahead and a Rayleigh-quotient bound
// cut more. For each cardinality k (from a Rayleigh lower bound upwards) the search runs with t = mu* (1 - 1e-12);
// the first set reached is feasible and k* = k. The search then continues in the same order with t raised to
// lambda_min(best) (1 + 1e-12): a later set replaces the incumbent only when it is better by more than the tie
// tolerance, which is the tie rule (lexicographically smallest agent list) because sets of one size are visited in
// lexicographic order (pin branch first).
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
  /// Loads a graph; storage is reused between calls (one search object per thread).
  void reset(const Graph& g, const RateParams& p) {
    n_ = g.n_agents();
    nn_ = static_cast<std::size_t>(n_) * n_;
    c_ = p.pinning_gain;
    mu_feasible_ = detail::feasibility_shift(p);
    for (auto* v : {&a_, &lf_, &w_, &wl_}) v->resize(nn_);
    t_mats_.resize(nn_ * (n_ + 1));
    for (auto* v : {&d_, &x_, &y_, &wd_}) v->resize(n_);
    sum_.resize(n_ + 1);
    s_.assign(n_, 0);
    best_.assign(n_, 0);
    comp_of_.assign(n_, -1);
    comp_last_.assign(n_, -1);
    comp_pins_.assign(n_, 0);
    nodes_ = eigen_solves_ = certificates_ = 0;
    best_lambda_ = 0.0;
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j)
        a_[idx(i, j)] = i == j ? static_cast<double>(g.degree(i)) : (g.has_edge(i, j) ? -1.0 : 0.0);
    // Connected components (labels in order of each component's smallest agent).
    n_comp_ = 0;
    stack_.clear();
    for (int r = 0; r < n_; ++r) {
      if (comp_of_[r] >= 0) continue;
      comp_of_[r] = n_comp_;
      stack_.push_back(r);
      while (!stack_.empty()) {
        const int u = stack_.back();
        stack_.pop_back();
        const double* row = &a_[idx(u, 0)];
        for (int v = 0; v < n_; ++v)
          if (row[v] != 0.0 && v != u && comp_of_[v] < 0) {
            comp_of_[v] = n_comp_;
            stack_.push_back(v);
          }
      }
      ++n_comp_;
    }
    for (int i = 0; i < n_; ++i) comp_last_[comp_of_[i]] = i;
  }

  int n_components() const { return n_comp_; }
  std::int64_t nodes() const { return nodes_; }
  std::int64_t eigen_solves() const { return eigen_solves_ + certificates_; }

  /// A lower bound on k*: the Rayleigh quotient of the indicator x of a component W gives
  /// lambda_min <= (x^T L x + C |S & W|) / |W| = C |S & W| / |W|, so W needs at least mu* |W| / C pins.
  int cardinality_lower_bound() const {
    std::vector<int> size(n_comp_, 0);
    for (int c : comp_of_) ++size[c];
    int k = 0;
    for (int w : size) {
      // Smallest integer q >= 1 with C q / |W| >= mu_feasible, with a relative slack that can only weaken it.
      const double q = mu_feasible_ * w / c_ * (1.0 - 1e-9);
      k += std::max(1, static_cast<int>(std::ceil(q)));
    }
    return std::min(k, n_);
  }

  /// Searches the k-sets; true when one is feasible (then best_set() / best_lambda() hold the optimum of size k).
  bool run(int k) {
    k_ = k;
    found_ = false;
    cut_ = n_;
    std::fill(comp_pins_.begin(), comp_pins_.end(), 0);
    set_threshold(mu_feasible_);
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

  /// lambda_min(L + C Psi_S) by the symmetric eigen-solver (the reference; used as a fallback only).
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
  double* tmat(int depth) { return t_mats_.data() + static_cast<std::size_t>(depth) * nn_; }

  // T_0 = L - t I (lower triangle). T_i is the Schur complement of M_S(t) after eliminating agents 0..i-1;
  // a pin on agent j >= i only adds C to T_i(j, j), so T_i does not depend on pins of agents >= i.
  void set_threshold(double t) {
    t_ = t;
    double* t0 = tmat(0);
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j <= i; ++j) t0[idx(i, j)] = a_[idx(i, j)] - (i == j ? t : 0.0);
    sum_[0] = -t * n_;  // the rows of L sum to zero
  }

  // Eliminates agent i with pivot d > 0: T_{i+1} = T_i - T_i(:, i) T_i(i, :) / d (lower triangle of rows > i);
  // keeps the LDL^T factor column of agent i.
  void eliminate(int i, double d) {
    const double* ti = tmat(i);
    double* tn = tmat(i + 1);
    const double inv = 1.0 / d;
    d_[i] = d;
    for (int j = i + 1; j < n_; ++j) lf_[idx(j, i)] = ti[idx(j, i)] * inv;
    double off = 0.0, diag = 0.0;
    for (int j = i + 1; j < n_; ++j) {
      const double f = ti[idx(j, i)];
      const double* src = ti + idx(j, 0);
      double* dst = tn + idx(j, 0);
      const double* col = lf_.data();
      for (int l = i + 1; l < j; ++l) {
        dst[l] = src[l] - f * col[idx(l, i)];
        off += dst[l];
      }
      dst[j] = src[j] - f * lf_[idx(j, i)];
      diag += dst[j];
    }
    sum_[i + 1] = diag + 2.0 * off;
  }

  // lambda_min(M_S) at a leaf, where the LDL^T factor of M_S - t I (positive definite) is at hand. Two steps of
  // inverse iteration with that factor, then Rayleigh-quotient iteration (unpivoted LDL^T of M_S - rho I). Every
  // rho is the Rayleigh quotient of a vector, hence an upper bound on lambda_min; the result is accepted only when
  // M_S - rho (1 - 1e-14) I is positive definite (a lower bound), else the eigen-solver decides.
  double leaf_lambda() {
    const double inv = 1.0 / std::sqrt(static_cast<double>(n_));
    for (int i = 0; i < n_; ++i) x_[i] = inv;  // lambda_min's eigenvector is positive on a connected component
    for (int it = 0; it < 2; ++it) {
      solve_ldl(lf_.data(), d_.data(), x_.data(), y_.data());
      normalise_into_x();
    }
    double rho = rayleigh(x_.data());
    for (int it = 0; it < 8; ++it) {
      if (!factor_shifted(rho)) break;  // an exactly singular M_S - rho I: rho is an eigenvalue
      solve_ldl(wl_.data(), wd_.data(), x_.data(), y_.data());
      if (!normalise_into_x()) break;
      const double next = rayleigh(x_.data());
      const bool settled = std::abs(next - rho) <= 1e-15 * std::abs(rho);
      rho = std::min(rho, next);
      if (settled) break;
    }
    if (certify_above(rho * (1.0 - 1e-14))) return rho;
    return lambda_of(s_);
  }

  // y = (L D L^T)^{-1} x for a unit lower factor l (row-major, strict lower part) and pivots d.
  void solve_ldl(const double* l, const double* d, const double* x, double* y) const {
    for (int i = 0; i < n_; ++i) {
      const double* li = l + idx(i, 0);
      double v = x[i];
      for (int q = 0; q < i; ++q) v -= li[q] * y[q];
      y[i] = v;
    }
    for (int i = 0; i < n_; ++i) y[i] /= d[i];
    for (int i = n_ - 1; i >= 0; --i) {
      double v = y[i];
      for (int q = i + 1; q < n_; ++q) v -= l[idx(q, i)] * y[q];
      y[i] = v;
    }
  }

  // x = y / |y|; false when y is not finite or zero.
  bool normalise_into_x() {
    double yy = 0.0;
    for (int i = 0; i < n_; ++i) yy += y_[i] * y_[i];
    if (!(yy > 0.0) || !std::isfinite(yy)) return false;
    const double norm = 1.0 / std::sqrt(yy);
    for (int i = 0; i < n_; ++i) x_[i] = y_[i] * norm;
    return true;
  }

  // x^T M_S x for a unit vector x.
  double rayleigh(const double* x) const {
    double q = 0.0;
    for (int i = 0; i < n_; ++i) {
      double row = (a_[idx(i, i)] + (s_[i] ? c_ : 0.0)) * x[i];
      for (int j = 0; j < n_; ++j)
        if (j != i) row += a_[idx(i, j)] * x[j];
      q += x[i] * row;
    }
    return q;
  }

  // Unpivoted LDL^T of M_S - sigma I into wl_, wd_; false on a zero or non-finite pivot.
  bool factor_shifted(double sigma) {
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j <= i; ++j) w_[idx(i, j)] = a_[idx(i, j)] + (i == j ? (s_[i] ? c_ : 0.0) - sigma : 0.0);
    for (int i = 0; i < n_; ++i) {
      const double d = w_[idx(i, i)];
      if (d == 0.0 || !std::isfinite(d)) return false;
      wd_[i] = d;
      const double invd = 1.0 / d;
      for (int j = i + 1; j < n_; ++j) wl_[idx(j, i)] = w_[idx(j, i)] * invd;
      for (int j = i + 1; j < n_; ++j) {
        const double f = w_[idx(j, i)];
        for (int l = i + 1; l <= j; ++l) w_[idx(j, l)] -= f * wl_[idx(l, i)];
      }
    }
    return true;
  }

  // True when M_S - sigma I is positive definite (scratch storage; the search state is left intact).
  bool certify_above(double sigma) {
    ++certificates_;
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j <= i; ++j) w_[idx(i, j)] = a_[idx(i, j)] + (i == j ? (s_[i] ? c_ : 0.0) - sigma : 0.0);
    return detail::ldl_positive_definite(w_.data(), n_);
  }

  void leaf() {
    const double lam = leaf_lambda();
    found_ = true;
    best_ = s_;
    best_lambda_ = lam;
    // Raise the threshold: only sets better by more than the tie tolerance may replace this one. Refactor the
    // current path under it; the first failing pivot is where the search resumes.
    set_threshold(lam * (1.0 + detail::kRelTol));
    int f = n_;
    for (int i = 0; i < n_; ++i) {
      const double d = tmat(i)[idx(i, i)] + (s_[i] ? c_ : 0.0);
      if (!(d > 0.0)) {
        f = i;
        break;
      }
      eliminate(i, d);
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
    const double* ti = tmat(i);
    // Look-ahead: Schur-complement diagonals only fall as agents are eliminated, so an agent j >= i with
    // T_i(j, j) <= 0 can only be a positive pivot if pinned; more such agents than pins left, or one that a pin
    // cannot lift, ends this branch.
    int forced = 0;
    for (int j = i; j < n_; ++j) {
      const double djj = ti[idx(j, j)];
      if (djj <= 0.0) {
        if (djj + c_ <= 0.0) return;
        ++forced;
      }
    }
    if (forced > need) return;
    // Rayleigh quotient of T_i + C Psi at the all-ones vector of agents i..N-1: at most sum(T_i) + C * need,
    // which must be positive for any completion to be positive definite.
    if (sum_[i] + c_ * need <= 0.0) return;
    const int comp = comp_of_[i];
    // The last agent of a component without a pin must be pinned (a component without a pin has lambda = 0).
    const bool must_pin = comp_last_[comp] == i && comp_pins_[comp] == 0;
    if (need > 0 && ti[idx(i, i)] + c_ > 0.0) {
      s_[i] = 1;
      ++comp_pins_[comp];
      eliminate(i, ti[idx(i, i)] + c_);
      dfs(i + 1, used + 1);
      --comp_pins_[comp];
      s_[i] = 0;
      if (cut_ < i) return;
      if (cut_ == i) cut_ = n_;
    }
    // ti(i, i) may have been refactored under a raised threshold inside the subtree.
    if (need < remaining && !must_pin && ti[idx(i, i)] > 0.0) {
      s_[i] = 0;
      eliminate(i, ti[idx(i, i)]);
      dfs(i + 1, used);
      if (cut_ == i) cut_ = n_;
    }
  }

  int n_ = 0;
  std::size_t nn_ = 0;
  double c_ = 0.0;
  std::vector<double> a_;       // L, row-major
  std::vector<double> t_mats_;  // T_0..T_N along the current path, each N x N (lower triangle used)
  std::vector<double> lf_, d_;  // LDL^T factor of M_S(t) along the current path
  std::vector<double> sum_;     // sum of all entries of T_i
  std::vector<std::uint8_t> s_, best_;
  std::vector<int> comp_last_, comp_of_, comp_pins_;
  std::vector<double> x_, y_, w_, wl_, wd_;
  std::vector<int> stack_;
  int n_comp_ = 0;
  int k_ = 0;
  double t_ = 0.0, mu_feasible_ = 0.0, best_lambda_ = 0.0;
  bool found_ = false;
  int cut_ = 0;
  std::int64_t nodes_ = 0, eigen_solves_ = 0, certificates_ = 0;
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
  thread_local ExactSearch search;  // reused storage: no allocation per solve once warm
  search.reset(g, params_);
  PinningResult r;
  bool solved = false;
  for (int k = search.cardinality_lower_bound(); k <= n && !solved; ++k) solved = search.run(k);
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
