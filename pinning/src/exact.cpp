// Exact solver for (33)-(34) by a depth-first search over pin/no-pin decisions with an incremental (right-looking)
// LDL^T elimination. See docs/pinning.md for the argument that the result is optimal.
//
// M_S(t) = L + C Psi_S - t I. Agents are decided in a fixed order; after the first i are eliminated, the Schur
// complement T_i depends on later pins only through +C on their diagonal, so each search node costs one rank-one
// update. A non-positive pivot means the leading block is not positive definite, hence lambda_min(M_S) <= t for every
// completion (Cauchy interlacing), and the subtree is cut; a Schur-diagonal look-ahead and a Rayleigh-quotient bound
// cut more, and are evaluated on a child's diagonal before its rank-one update is paid for. Every cut is a proof that
// no set below it passes t, so a search at threshold t reaches exactly the sets with lambda_min > t (up to the
// rounding of the pivots), whatever the order of agents and branches. For each cardinality k (from a Rayleigh lower
// bound upwards) the search runs with t = mu* (1 - 1e-12); the first size with a set reached is k*.
//
// The plain search (N <= kPlainMaxAgents) runs in the agents' own order, pin branch first, so sets of one size are
// met in lexicographic order of their agent lists. Once a set is reached, t becomes a certified lower bound on the
// incumbent's lambda_min (lambda (1 - 1e-14), certified by the very factorisation that refactors the path): a later
// leaf replaces the incumbent only when it is better by more than the tie tolerance (1e-12 relative), decided at the
// leaf from an inverse-iteration upper bound — the record rule, which is the tie rule (lexicographically smallest
// agent list) because of the visiting order.
//
// Above kPlainMaxAgents the same search runs on the graph relabelled in a fail-first order (the smallest Schur
// diagonal of the Kron-reduced Laplacian first), each node visiting first the child with the larger Rayleigh slack,
// and collects instead: t is held at (best so far) (1 - kCollectWindow), so
// every set within that window of the final maximum lambda* is reached and stored with its inverse-iteration
// lambda_min. The stored sets above lambda* (1 - kCollectWindow) (1 + 1e-12) are all the sets there are in that range;
// sorted by their agent lists they are replayed under the plain search's record rule. The plain search meets the
// first of them holding at most an incumbent below that range (every earlier set is below it), so that set is its
// record whenever it clears the range by the tie tolerance, and from there on the plain search's records are
// decided among the stored sets alone (a set below the range can never beat a record inside it). When the first
// stored set does not clear the range by the tolerance, or more than kMaxCandidates sets are in the window (ties by
// symmetry), the plain search decides.
#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>

// No auto-vectorisation in this file. Its loops run over the trailing agents of a row (1-19 at N <= 20, ~3 on
// average at N = 10), and GCC's -O3 vectorised versions (alias checks, peeling, epilogue) cost more than they save
// (instruction counts in docs/benchmarks/2026-12-13-to-18-performance.md). Set before the kernels of
// detail/ldlt.hpp are included, so their copies here (the leaf's LDL^T solve, the polish) are compiled the same way.
// Floating-point results are unchanged (no reassociation either way).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC optimize("no-tree-vectorize")
#endif

#include "pdma/pinning/detail/ldlt.hpp"
#include "pdma/pinning/detail/tolerance.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::pinning {

namespace {

// Relative width of the window of near-best sets the collecting search keeps (see ExactSearch::leaf_collect()).
constexpr double kCollectWindow = 1e-9;
// At most this many sets are collected; a graph with more sets within the window (tied by symmetry, e.g. a star's
// leaves) is decided by the plain search, which discards ties at the leaves without keeping them.
constexpr std::size_t kMaxCandidates = 4096;
// Up to this many agents the size-k* search is the plain one in the agents' own order (its lambda_min bits are the
// golden record); above, the collecting search on the degree-ordered graph (ExactSolver::solve_impl).
constexpr int kPlainMaxAgents = 16;

// A set of agents as bits: agent i is bit i % 64 of word i / 64 (N <= ExactSolver::kMaxAgents).
class AgentMask {
 public:
  static constexpr int kWords = (ExactSolver::kMaxAgents + 63) / 64;
  static AgentMask first(int n) {  // agents 0..n-1
    AgentMask m;
    for (int w = 0; w < kWords; ++w) {
      const int bits = std::clamp(n - 64 * w, 0, 64);
      m.w_[w] = bits == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << bits) - 1;
    }
    return m;
  }
  void set(int i) { w_[i >> 6] |= std::uint64_t{1} << (i & 63); }
  bool empty() const {
    for (std::uint64_t x : w_)
      if (x) return false;
    return true;
  }
  /// The lowest agent in the set; the set must not be empty.
  int lowest() const {
    int w = 0;
    while (!w_[w]) ++w;
    return 64 * w + std::countr_zero(w_[w]);
  }
  /// Calls f(i) for every agent i in the set, increasing.
  template <class F>
  void for_each(F&& f) const {
    for (int w = 0; w < kWords; ++w)
      for (std::uint64_t x = w_[w]; x; x &= x - 1) f(64 * w + std::countr_zero(x));
  }
  AgentMask& operator|=(const AgentMask& o) {
    for (int w = 0; w < kWords; ++w) w_[w] |= o.w_[w];
    return *this;
  }
  AgentMask without(const AgentMask& o) const {
    AgentMask m;
    for (int w = 0; w < kWords; ++w) m.w_[w] = w_[w] & ~o.w_[w];
    return m;
  }
  bool operator==(const AgentMask&) const = default;
  /// Lexicographic order of the agent lists of two sets of one size: the set holding the lowest differing agent.
  bool lex_before(const AgentMask& o) const {
    for (int w = 0; w < kWords; ++w)
      if (const std::uint64_t d = w_[w] ^ o.w_[w]) return (w_[w] & d & (~d + 1)) != 0;
    return false;
  }

 private:
  std::array<std::uint64_t, kWords> w_{};
};

class ExactSearch {
 public:
  /// Loads a graph; storage is reused between calls (one search object per thread), so a warm solve allocates
  /// nothing here.
  void reset(const Graph& g, const RateParams& p) {
    n_ = g.n_agents();
    nn_ = static_cast<std::size_t>(n_) * n_;
    c_ = p.pinning_gain;
    mu_feasible_ = detail::feasibility_shift(p);
    for (auto* v : {&a_, &lcol_, &w_, &wcol_}) v->resize(nn_);
    // T_0..T_N: every entry is written before it is read, so the storage is left uninitialised (zeroing it, as a
    // vector would, made the first solve on a thread take 11 ms at N = 64 and 39 ms at N = 100 before the search).
    if (nn_ * (n_ + 1) > t_mats_size_) {
      t_mats_size_ = nn_ * (n_ + 1);
      t_mats_ = std::make_unique_for_overwrite<double[]>(t_mats_size_);
    }
    rows_.assign(nn_ + n_, nullptr);
    diag_.resize(nn_ + n_);
    complete_.assign(n_ + 1, 0);
    for (auto* v : {&d_, &x_, &y_}) v->resize(n_);
    sum_.resize(n_ + 1);
    row_sum_.assign(n_ + 1, 0.0);
    s_.assign(n_, 0);
    best_.assign(n_, 0);
    comp_of_.assign(n_, -1);
    comp_last_.assign(n_, -1);
    comp_pins_.assign(n_, 0);
    edges_.clear();
    nodes_ = eigen_solves_ = certificates_ = 0;
    best_lambda_ = 0.0;
    std::fill(a_.begin(), a_.end(), 0.0);
    for (int i = 0; i < n_; ++i) {
      a_[idx(i, i)] = static_cast<double>(g.degree(i));
      for (int j = i + 1; j < n_; ++j)
        if (g.has_edge(i, j)) {
          a_[idx(i, j)] = a_[idx(j, i)] = -1.0;
          edges_.push_back({i, j});
        }
    }
    // Connected components (labels in order of each component's smallest position), by breadth-first sweeps on
    // neighbour bit masks.
    nbr_.assign(n_, AgentMask{});
    for (const Link& e : edges_) {
      nbr_[e.u].set(e.v);
      nbr_[e.v].set(e.u);
    }
    n_comp_ = 0;
    AgentMask open = AgentMask::first(n_);
    while (!open.empty()) {
      AgentMask comp, frontier;
      comp.set(open.lowest());
      frontier = comp;
      while (!frontier.empty()) {
        AgentMask next;
        frontier.for_each([&](int v) { next |= nbr_[v]; });
        frontier = next.without(comp);
        comp |= frontier;
      }
      comp.for_each([&](int v) { comp_of_[v] = n_comp_; });
      open = open.without(comp);
      ++n_comp_;
    }
    for (int i = 0; i < n_; ++i) comp_last_[comp_of_[i]] = i;
    // Twins: agents with the same neighbours (not linked) or the same closed neighbourhoods (linked). Exchanging
    // two twins is an automorphism of the graph, so it maps a set to one with the same lambda_min. Each twin
    // class is chained in the agents' order (twin_prev_); see may_pin() for how the search uses it.
    twin_prev_.assign(n_, -1);
    for (int i = 0; i < n_; ++i) {
      AgentMask closed_i = nbr_[i];
      closed_i.set(i);
      for (int j = i - 1; j >= 0; --j) {
        AgentMask closed_j = nbr_[j];
        closed_j.set(j);
        if (nbr_[j] == nbr_[i] || closed_j == closed_i) {
          twin_prev_[i] = j;
          break;
        }
      }
    }
    for (int i = 0; i < n_; ++i)  // the strict upper triangle of T_0 = L - t I
      for (int j = i + 1; j < n_; ++j) tmat(0)[idx(i, j)] = a_[idx(i, j)];
    for (int i = 0; i < n_; ++i) row(0, i) = tmat(0) + idx(i, 0);
    for (int j = 1; j < n_; ++j) row_sum_[0] += row(0, 0)[j];
  }

  /// Stops the search (stopped() then true) once it has visited more than `node_limit` nodes (0 = no limit) or
  /// `time_limit_s` seconds have passed since `t0` (0 = no limit; the clock is read every 256 nodes).
  void set_budget(std::int64_t node_limit, double time_limit_s, std::chrono::steady_clock::time_point t0) {
    node_limit_ = node_limit;
    time_limit_s_ = time_limit_s;
    t0_ = t0;
    stopped_ = false;
    next_check_ = node_limit > 0 || time_limit_s > 0.0 ? nodes_ + 1 : std::numeric_limits<std::int64_t>::max();
  }
  bool stopped() const { return stopped_; }
  /// Scratch for the caller: the smallest feasible set known while a budgeted search runs (storage reused).
  std::vector<std::uint8_t>& known_set() { return known_; }

  int n_components() const { return n_comp_; }
  std::int64_t nodes() const { return nodes_; }
  std::int64_t eigen_solves() const { return eigen_solves_ + certificates_; }

  /// A lower bound on k*: the Rayleigh quotient of the indicator x of a component W gives
  /// lambda_min <= (x^T L x + C |S & W|) / |W| = C |S & W| / |W|, so W needs at least mu* |W| / C pins.
  int cardinality_lower_bound() const {
    int k = 0;
    for (int c = 0; c < n_comp_; ++c) {
      int w = 0;
      for (int i = 0; i < n_; ++i) w += comp_of_[i] == c;
      // Smallest integer q >= 1 with C q / |W| >= mu_feasible, with a relative slack that can only weaken it.
      const double q = mu_feasible_ * w / c_ * (1.0 - 1e-9);
      k += std::max(1, static_cast<int>(std::ceil(q)));
    }
    return std::min(k, n_);
  }

  /// Keeps the twin order (may_pin()) only where it agrees with `ids` (ids[q]: the agent id of position q), so that
  /// the set of each orbit that the search reaches is the one first in agent ids.
  void order_twins_by(const std::vector<int>& ids) {
    for (int i = 0; i < n_; ++i)
      if (twin_prev_[i] >= 0 && ids[twin_prev_[i]] > ids[i]) twin_prev_[i] = -1;
  }

  /// Searches the k-sets; true when one is feasible (then best_set() / best_lambda() hold the optimum of size k).
  bool run(int k) {
    first_only_ = false;
    return search(k);
  }

  /// Searches the k-sets collecting every set that may lie within kCollectWindow of the best (see leaf_collect()):
  /// true when one is feasible; candidates() then holds them (agent masks in this search's labels, with an upper
  /// bound rho on each set's lambda_min, converged to ~1e-15 relative) and best_lambda() their maximum.
  bool run_collect(int k) {
    first_only_ = false;
    collect_ = true;
    overflow_ = false;
    candidates_.clear();
    const bool found = search(k);
    collect_ = false;
    return found;
  }
  struct Candidate {
    AgentMask mask;
    double rho;
  };
  const std::vector<Candidate>& candidates() const { return candidates_; }
  /// The last run_collect() stopped at more than kMaxCandidates sets (its candidates are then incomplete).
  bool overflow() const { return overflow_; }

  /// Searches the k-sets for any feasible one and stops at the first (then in best_mask()); false when there is
  /// none (an exhaustive refutation).
  bool run_first(int k) {
    first_only_ = true;
    return search(k);
  }

  /// S (pinned[i] != 0 for agent i) is feasible: L + C Psi_S - mu* (1 - 1e-12) I positive
  /// definite, by the same LDL^T test as the search. Uses the scratch matrix.
  bool feasible(const std::uint8_t* pinned) {
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j <= i; ++j)
        w_[idx(i, j)] = a_[idx(i, j)] + (i == j ? (pinned[i] ? c_ : 0.0) - mu_feasible_ : 0.0);
    return detail::ldl_positive_definite(w_.data(), n_);
  }

  /// Greedy drop pass on a feasible set S (pinned, modified in place): while some pinned agent can be unpinned with
  /// S staying feasible, the one that leaves the most slack is (ties: the later in `order`, which lists every
  /// agent). With A = L + C Psi_S - mu* (1 - 1e-12) I positive definite and K = A^{-1}, unpinning a leaves
  /// A - C e_a e_a^T positive definite iff d_a = 1 - C K_aa > 0 (the one eigenvalue of A^{-1/2} (A - C e_a e_a^T)
  /// A^{-1/2} other than 1, and det(A - C e_a e_a^T) = d_a det A); K then takes the rank-one update
  /// K + C K e_a e_a^T K / d_a. Drops need d_a > 1e-9 (rounding of the updates), and the result must pass the LDL^T
  /// test of feasible(); otherwise S is left as it was. O(N^3) once, O(N^2) per drop and per scan. Returns the
  /// number of agents dropped.
  int drop_pass(std::uint8_t* pinned, const std::vector<int>& order) {
    thread_local std::vector<double> k, work;
    k.resize(nn_);
    work.resize(2 * static_cast<std::size_t>(n_));
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j <= i; ++j) w_[idx(i, j)] = a_[idx(i, j)] + (i == j && pinned[i] ? c_ : 0.0);
    if (!detail::inverse_spd(w_.data(), n_, mu_feasible_, k.data(), work.data())) return 0;
    thread_local std::vector<std::uint8_t> before;
    before.assign(pinned, pinned + n_);
    int dropped = 0;
    for (;;) {
      int a = -1;
      double d = 1e-9;
      for (auto it = order.rbegin(); it != order.rend(); ++it)
        if (pinned[*it] && 1.0 - c_ * k[idx(*it, *it)] > d) a = *it, d = 1.0 - c_ * k[idx(*it, *it)];
      if (a < 0) break;
      detail::rank_one_inverse(k.data(), n_, a, d / c_, work.data());  // sigma = -C: den = 1/C - K_aa = d_a / C
      pinned[a] = 0;
      ++dropped;
    }
    if (dropped > 0 && !feasible(pinned)) {
      std::copy(before.begin(), before.end(), pinned);
      return 0;
    }
    return dropped;
  }

  const std::vector<std::uint8_t>& best_mask() const { return best_; }


 private:
  bool search(int k) {
    k_ = k;
    found_ = false;
    cut_ = n_;
    std::fill(comp_pins_.begin(), comp_pins_.end(), 0);
    set_threshold(mu_feasible_);
    if (root_viable(k)) free_order_ ? dfs<true>(0, 0) : dfs<false>(0, 0);
    return found_;
  }

 public:

  PinSet best_set() const {
    PinSet s;
    s.reserve(static_cast<std::size_t>(k_));
    for (int i = 0; i < n_; ++i)
      if (best_[i]) s.push_back(i);
    return s;
  }
  double best_lambda() const { return best_lambda_; }

  /// An upper bound on lambda_min(L + C Psi_S) over every k-set S: Weyl's inequality for the rank-k positive
  /// semidefinite update C Psi_S gives lambda_1(L + C Psi_S) <= lambda_{k+1}(L) (k < N), and the Rayleigh quotient
  /// of the all-ones vector gives <= C k / N (L's rows sum to zero). With a relative slack 1e-9 for the eigen-solve.
  double lambda_upper_bound(int k) {
    double ub = c_ * k / n_;
    if (k < n_ && n_ > 1) {
      ++eigen_solves_;
      Eigen::MatrixXd m(n_, n_);
      for (int i = 0; i < n_; ++i)
        for (int j = 0; j < n_; ++j) m(i, j) = a_[idx(i, j)];
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(m, Eigen::EigenvaluesOnly);
      ub = std::min(ub, es.eigenvalues()(k));
    }
    return ub * (1.0 + 1e-9) + 1e-12;
  }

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
  struct Link {
    int u, v;
  };

  std::size_t idx(int i, int j) const { return static_cast<std::size_t>(i) * n_ + j; }
  double* tmat(int depth) { return t_mats_.get() + static_cast<std::size_t>(depth) * nn_; }
  double* diag(int depth) { return diag_.data() + static_cast<std::size_t>(depth) * n_; }
  const double* diag(int depth) const { return diag_.data() + static_cast<std::size_t>(depth) * n_; }

  // T_0 = L - t I. T_i is the Schur complement of M_S(t) after eliminating agents 0..i-1; a pin on agent j >= i
  // only adds C to T_i(j, j), so T_i does not depend on pins of agents >= i. Storage: the diagonal T_i(j, j) in
  // diag(i)[j]; the strict upper triangle by rows, row j at row(i, j) (T_i(j, l) at row(i, j)[l], l > j): in
  // tmat(i), or in the collecting search where a row is T_{i-1}'s unchanged (agents i-1 and j not coupled), that
  // row's storage. A row so shared is never rewritten while T_i is in use: T_{i-1} is formed anew only with a new
  // T_i. A node at depth i needs only T_i's diagonal and row i (its children's tests and its own elimination);
  // rows i+1.. are formed when the search descends from it (complete_rows), so a node whose children are all cut
  // never pays for them.
  // T_0's off-diagonal part is L's whatever t (written once per graph, in reset()).
  void set_threshold(double t) {
    t_ = t;
    double* d0 = diag(0);
    for (int i = 0; i < n_; ++i) d0[i] = a_[idx(i, i)] - t;
    complete_[0] = 1;
    sum_[0] = -t * n_;  // the rows of L sum to zero
  }

  // Rows i+1..N-1 of T_i from T_{i-1} (complete) and agent i-1's factor column: row r of T_i is row r of T_{i-1}
  // minus T_{i-1}(i-1, r) times the column — the operations of a right-looking update, in the same order.
  template <bool Free>
  void complete_rows(int i) {
    complete_[i] = 1;
    double* dst = tmat(i);
    const double* col = &lcol_[idx(i - 1, 0)];
    const double* pivot_row = row(i - 1, i - 1);
    for (int r = i + 1; r < n_; ++r) {
      const double f = pivot_row[r];
      const double* sr = row(i - 1, r);
      if (Free && f == 0.0) {  // agents i-1, r not coupled: the row is unchanged (sr - 0 col = sr), shared
        row(i, r) = sr;
        continue;
      }
      double* o = dst + idx(r, 0);
      for (int l = r + 1; l < n_; ++l) o[l] = sr[l] - f * col[l];
      row(i, r) = o;
    }
  }

  // A child of a node at depth i: agent i eliminated with pivot d > 0 (T_i(i, i), plus C when pinned), r the
  // off-diagonal sum of row i of T_i (row_sum_[i]). Its reciprocal pivot and the sum of T_{i+1}'s entries,
  // sum(T_i restricted to > i) - r^2 / d, are shared by the child's tests and its elimination (the same bits).
  struct Child {
    double d, inv, sum;
  };
  Child child(int i, double d, double r) const { return {d, 1.0 / d, sum_[i] - diag(i)[i] - 2.0 * r - r * r / d}; }

  // Eliminates agent i as `ch`: T_{i+1} = T_i - T_i(:, i) T_i(i, :) / d on rows/columns > i, keeping the LDL^T
  // factor column of agent i. Forms T_{i+1}'s diagonal and row i+1 only (the rest when the search descends below
  // i+1); completes T_i first if needed.
  template <bool Free = false>
  void eliminate(int i, const Child& ch) {
    const double* ri = row(i, i);
    const double* di = diag(i);
    double* dn = diag(i + 1);
    double* col = &lcol_[idx(i, 0)];
    const double inv = ch.inv;
    for (int j = i + 1; j < n_; ++j) {
      const double v = ri[j];
      col[j] = v * inv;
      dn[j] = di[j] - v * col[j];
    }
    finish_elimination<Free>(i, ch);
  }

  // The rest of eliminate() once agent i's factor column and T_{i+1}'s diagonal are formed.
  template <bool Free>
  void finish_elimination(int i, const Child& ch) {
    if (!complete_[i]) complete_rows<Free>(i);
    d_[i] = ch.d;
    if (i + 1 < n_) {
      const double* col = &lcol_[idx(i, 0)];
      const double f = row(i, i)[i + 1];
      const double* sr = row(i, i + 1);
      // The row's off-diagonal sum as it is formed, in the order of a sum over the row (the same bits).
      double r = 0.0;
      if (Free && f == 0.0) {
        row(i + 1, i + 1) = sr;
        for (int l = i + 2; l < n_; ++l) r += sr[l];
      } else {
        double* o = tmat(i + 1) + idx(i + 1, 0);
        for (int l = i + 2; l < n_; ++l) {
          o[l] = sr[l] - f * col[l];
          r += o[l];
        }
        row(i + 1, i + 1) = o;
      }
      row_sum_[i + 1] = r;
      complete_[i + 1] = 0;
    }
    sum_[i + 1] = ch.sum;
  }

  // Inverse iteration at a leaf, where the LDL^T factor of M_S - t I (positive definite, t < lambda_min) is at hand,
  // from the all-ones vector (lambda_min's eigenvector is positive on a connected component). With
  // y = (M_S - t I)^{-1} x, the Rayleigh quotient of y is t + x.y / y.y, an O(N) by-product of the solve (rounding
  // ~1e-15 relative; the value returned in rho is recomputed exactly as a sum of squares, rayleigh()).
  // Returns worse when the quotient falls clearly below `bar` (S cannot beat the incumbent), settled when it
  // has converged (remaining decrease, extrapolated geometrically, below 1e-15 relative), else unsettled.
  enum class Iter { worse, settled, unsettled };
  Iter inverse_iteration(double bar, double& rho) {
    const double inv = 1.0 / std::sqrt(static_cast<double>(n_));
    for (int i = 0; i < n_; ++i) x_[i] = inv;
    double prev = 0.0, dprev = 0.0;
    Iter state = Iter::unsettled;
    for (int it = 0; it < 24; ++it) {
      detail::ldlt_solve<0, detail::Storage::columns>(lcol_.data(), d_.data(), n_, x_.data(), y_.data());
      double xy = 0.0, yy = 0.0;
      for (int i = 0; i < n_; ++i) {
        xy += x_[i] * y_[i];
        yy += y_[i] * y_[i];
      }
      if (!(yy > 0.0) || !std::isfinite(yy)) break;
      const double est = t_ + xy / yy;
      const double norm = 1.0 / std::sqrt(yy);
      for (int i = 0; i < n_; ++i) x_[i] = y_[i] * norm;
      if (est <= bar * (1.0 - 1e-11)) return Iter::worse;  // margin: est carries the solve's rounding
      if (it > 0) {
        const double d = prev - est;
        if (d <= 1e-15 * est) {
          state = Iter::settled;
          break;
        }
        if (it > 1 && d < dprev) {
          const double q = d / dprev;
          if (d * q / (1.0 - q) <= 1e-15 * est) {
            state = Iter::settled;
            break;
          }
        }
        dprev = d;
      }
      prev = est;
    }
    rho = rayleigh(x_.data());
    return state;
  }

  // Rayleigh-quotient iteration from x_ (unpivoted LDL^T of M_S - rho I in scratch storage): lowers the upper
  // bound rho when inverse iteration converged slowly.
  void polish(double& rho) {
    for (int i = 0; i < n_; ++i) {  // lower triangle of M_S into w_
      const double* ai = &a_[idx(i, 0)];
      double* wi = &w_[idx(i, 0)];
      for (int j = 0; j < i; ++j) wi[j] = ai[j];
      wi[i] = ai[i] + (s_[i] ? c_ : 0.0);
    }
    for (int it = 0; it < 8; ++it) {
      // An exactly singular M_S - rho I: rho is an eigenvalue.
      if (detail::ldlt_factor<0, detail::Pivots::nonzero>(w_.data(), n_, rho, wcol_.data()) < 0) break;
      detail::ldlt_solve(wcol_.data(), nullptr, n_, x_.data(), y_.data());
      if (!normalise_into_x()) break;
      const double next = rayleigh(x_.data());
      const bool settled = std::abs(next - rho) <= 1e-15 * std::abs(rho);
      rho = std::min(rho, next);
      if (settled) break;
    }
  }

  // Refactors the current path under threshold t; returns the first agent whose pivot is not positive (N if
  // none: then M_S - t I is positive definite, i.e. lambda_min(M_S) > t).
  int refactor_path(double t) {
    set_threshold(t);
    for (int i = 0; i < n_; ++i) {
      const double d = diag(i)[i] + (s_[i] ? c_ : 0.0);
      if (!(d > 0.0)) return i;
      eliminate(i, child(i, d, row_sum_[i]));
    }
    return n_;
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

  // x^T M_S x for a unit vector x, as a sum of non-negative terms: sum over links (x_u - x_v)^2 + C sum_S x_i^2.
  double rayleigh(const double* x) const {
    double q = 0.0;
    for (const Link& e : edges_) {
      const double dx = x[e.u] - x[e.v];
      q += dx * dx;
    }
    double p = 0.0;
    for (int i = 0; i < n_; ++i)
      if (s_[i]) p += x[i] * x[i];
    return q + c_ * p;
  }

  // A leaf: S is a k-set with lambda_min(M_S) > t. It replaces the incumbent only when better by more than the
  // tie tolerance (sets are met in lexicographic order, so the earlier set wins ties). The threshold then becomes
  // a certified lower bound on lambda_min(S): the search keeps every set that could beat it by more than the
  // tolerance and decides near-ties here, at the leaves.
  [[gnu::noinline]] void leaf() {
    if (collect_) {
      leaf_collect();
      return;
    }
    if (first_only_) {  // any feasible k-set settles the question: stop the whole search (cut_ < every depth)
      found_ = true;
      best_ = s_;
      cut_ = -1;
      return;
    }
    double rho = 0.0;
    // Sets not better than the incumbent by more than the tolerance change nothing (rho >= lambda_min(S)).
    const double bar = found_ ? best_lambda_ * (1.0 + detail::kRelTol) : 0.0;
    const Iter state = inverse_iteration(bar, rho);
    if (state == Iter::worse || (found_ && rho <= bar)) return;
    if (state == Iter::unsettled) {
      polish(rho);
      if (found_ && rho <= bar) return;
    }
    const double t_old = t_;
    // Certificate lambda_min(S) > rho (1 - 1e-14), written straight into the path as the new threshold.
    ++certificates_;
    int f = refactor_path(rho * (1.0 - 1e-14));
    double lam = rho;
    if (f < n_) {  // not certified: the eigen-solver decides
      lam = lambda_of(s_);
      if (found_ && lam <= best_lambda_ * (1.0 + detail::kRelTol)) {
        f = refactor_path(t_old);  // S passed t_old: the old path comes back (f = N)
        cut_ = std::min(f, n_ - 1);
        return;
      }
      f = refactor_path(lam * (1.0 + detail::kRelTol));
    }
    found_ = true;
    best_ = s_;
    best_lambda_ = lam;
    cut_ = std::min(f, n_ - 1);
  }

  // A leaf in collecting mode: S is a k-set with lambda_min(M_S) > t. The threshold is kept at (best rho)
  // (1 - kCollectWindow) and never below mu*: every set whose lambda_min exceeds the final maximum times
  // (1 - kCollectWindow) passes every cut at all times (each threshold in force is at most that), so it reaches a
  // leaf and is stored. Sets whose quotient falls clearly below the current window are dropped (they cannot be in
  // the final window either: the best only rises).
  void leaf_collect() {
    const double bar = found_ ? best_lambda_ * (1.0 - kCollectWindow) : 0.0;
    double rho = 0.0;
    const Iter state = inverse_iteration(bar, rho);
    if (state == Iter::worse) return;
    if (state == Iter::unsettled) polish(rho);
    if (found_ && rho <= bar) return;
    AgentMask mask;
    for (int i = 0; i < n_; ++i)
      if (s_[i]) mask.set(i);
    candidates_.push_back({mask, rho});
    if (candidates_.size() > kMaxCandidates) {  // a large class of tied sets (symmetry): the plain search decides
      overflow_ = true;
      cut_ = -1;
      return;
    }
    if (found_ && rho <= best_lambda_) return;
    // A new best. Certificate lambda_min(S) > rho (1 - 1e-13), so rho is within 1e-13 of lambda_min(S) and the
    // threshold below stays under the maximum; if it fails, the eigen-solver gives lambda_min(S).
    const double t_old = t_;
    ++certificates_;
    if (refactor_path(rho * (1.0 - 1e-13)) < n_) candidates_.back().rho = rho = lambda_of(s_);
    found_ = true;
    best_ = s_;
    best_lambda_ = rho;
    cut_ = std::min(refactor_path(std::max(t_old, rho * (1.0 - kCollectWindow))), n_ - 1);
  }

  // Eliminates agent i as `ch` (eliminate()) if the trailing block can still complete to a positive definite
  // matrix with `need` more pins among agents > i; false, with nothing else done, if not. The necessary conditions
  // come from T_{i+1}'s diagonal, formed as the look-ahead scans it, and its entry sum alone, so that a child that
  // fails them costs O(N), not a rank-one update:
  //  - look-ahead: Schur-complement diagonals only fall as agents are eliminated, so an agent j with
  //    T_{i+1}(j, j) <= 0 can only be a positive pivot if pinned; more such agents than pins left, or one that a
  //    pin cannot lift, ends the branch;
  //  - Rayleigh quotient of T_{i+1} + C Psi at the all-ones vector: at most sum(T_{i+1}) + C * need, which must be
  //    positive.
  // A failing child leaves agent i's factor column and T_{i+1}'s diagonal partly written; they are read only below
  // a passing elimination of agent i, which writes them first.
  template <bool Free>
  bool eliminate_if_viable(int i, const Child& ch, int need) {
    if (i + 1 < n_ && !(ch.sum + c_ * need > 0.0)) return false;
    const double* ri = row(i, i);
    const double* di = diag(i);
    double* dn = diag(i + 1);
    double* col = &lcol_[idx(i, 0)];
    const double inv = ch.inv;
    int forced = 0;
    for (int j = i + 1; j < n_; ++j) {
      const double v = ri[j];
      col[j] = v * inv;
      const double djj = di[j] - v * col[j];
      dn[j] = djj;
      if (djj <= 0.0) {
        if (djj + c_ <= 0.0 || ++forced > need) return false;
      }
    }
    finish_elimination<Free>(i, ch);
    return true;
  }
  // Twins are pinned in their order: agent i only if its previous twin is. That leaves every orbit of the twin
  // exchanges its lexicographically first set (in agent ids; the collecting search's order keeps twins in id
  // order, ExactSolver::solve_impl), and cuts only sets that tie with an earlier one. Such a set never replaces
  // the incumbent (a record must be better by the tie tolerance), so the plain search's records, thresholds and
  // results are those of the search without the cut.
  bool may_pin(int i) const { return twin_prev_[i] < 0 || s_[twin_prev_[i]]; }
  // Row r of T_i (see set_threshold(); row i's off-diagonal sum: row_sum_[i]).
  const double*& row(int i, int r) { return rows_[static_cast<std::size_t>(i) * n_ + r]; }

  // Called when nodes_ reaches next_check_ (never without a budget): true, with the search unwinding (cut_ < every
  // depth, as after a first feasible set), once the budget is spent; else schedules the next check.
  [[gnu::noinline, gnu::cold]] bool out_of_budget() {
    if (!stopped_) {
      const bool nodes_out = node_limit_ > 0 && nodes_ > node_limit_;
      const bool time_out = time_limit_s_ > 0.0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count() > time_limit_s_;
      stopped_ = nodes_out || time_out;
    }
    if (stopped_) {
      cut_ = -1;
      return true;
    }
    // Next check: at the node limit, or in 256 nodes for the clock.
    next_check_ = time_limit_s_ > 0.0 ? nodes_ + 256 : node_limit_ + 1;
    if (node_limit_ > 0) next_check_ = std::min(next_check_, node_limit_ + 1);
    return false;
  }

  // The same conditions for T_0 = L - t I with k pins to place.
  bool root_viable(int k) const {
    const double* d0 = diag(0);
    int forced = 0;
    for (int j = 0; j < n_; ++j) {
      const double djj = d0[j];
      if (djj <= 0.0) {
        if (djj + c_ <= 0.0 || ++forced > k) return false;
      }
    }
    return sum_[0] + c_ * k > 0.0;
  }

  // Agents i.. with `used` pins so far; T_i is valid and passed eliminate_if_viable / root_viable. The plain search
  // (Free = false) takes the pin branch first, so k-sets are met in lexicographic order of their agent lists; the
  // collecting search (Free = true) the child with the larger Rayleigh slack (no order is needed: it replays).
  template <bool Free>
  void dfs(int i, int used) {
    ++nodes_;
    if (nodes_ >= next_check_) [[unlikely]] {
      if (out_of_budget()) return;
    }
    if (i == n_) {
      leaf();
      return;
    }
    const int need = k_ - used;
    const int remaining = n_ - i;
    const double* di = diag(i);
    const int comp = comp_of_[i];
    // The last agent of a component without a pin must be pinned (a component without a pin has lambda = 0).
    const bool must_pin = comp_last_[comp] == i && comp_pins_[comp] == 0;
    if constexpr (!Free) {
      if (need > 0 && di[i] + c_ > 0.0 && may_pin(i)) {
        const Child ch = child(i, di[i] + c_, row_sum_[i]);
        if (eliminate_if_viable<false>(i, ch, need - 1)) {
          s_[i] = 1;
          ++comp_pins_[comp];
          dfs<false>(i + 1, used + 1);
          --comp_pins_[comp];
          s_[i] = 0;
          if (cut_ < i) return;
          if (cut_ == i) cut_ = n_;
        }
      }
      // T_i may have been refactored under a raised threshold inside the subtree (row_sum_ with it).
      if (need < remaining && !must_pin && di[i] > 0.0) {
        const Child ch = child(i, di[i], row_sum_[i]);
        if (eliminate_if_viable<false>(i, ch, need)) {
          s_[i] = 0;
          dfs<false>(i + 1, used);
          if (cut_ == i) cut_ = n_;
        }
      }
    } else {
      // The child with the larger all-ones Rayleigh slack first (rule 3 of the cuts: sum(T_{i+1}) + C * pins
      // left): pinned iff r^2 > d (d + C), r the off-diagonal sum of row i of T_i and d = T_i(i, i).
      const double r = row_sum_[i];
      const bool pin_first = !(di[i] > 0.0) || r * r > di[i] * (di[i] + c_);
      for (int pass = 0; pass < 2; ++pass) {
        // T_i may have been refactored under a raised threshold inside the first subtree (row_sum_ with it).
        const double rs = row_sum_[i];
        if ((pass == 0) == pin_first) {
          if (need > 0 && di[i] + c_ > 0.0 && may_pin(i)) {
            const Child ch = child(i, di[i] + c_, rs);
            if (eliminate_if_viable<true>(i, ch, need - 1)) {
              s_[i] = 1;
              ++comp_pins_[comp];
              dfs<true>(i + 1, used + 1);
              --comp_pins_[comp];
              s_[i] = 0;
              if (cut_ < i) return;
              if (cut_ == i) cut_ = n_;
            }
          }
        } else if (need < remaining && !must_pin && di[i] > 0.0) {
          const Child ch = child(i, di[i], rs);
          if (eliminate_if_viable<true>(i, ch, need)) {
            s_[i] = 0;
            dfs<true>(i + 1, used);
            if (cut_ < i) return;
            if (cut_ == i) cut_ = n_;
          }
        }
      }
    }
  }

  int n_ = 0;
  std::size_t nn_ = 0;
  double c_ = 0.0;
  std::vector<double> a_;        // L, row-major (both triangles)
  std::vector<Link> edges_;      // links u < v (Rayleigh quotients as sums of squares)
  std::unique_ptr<double[]> t_mats_;  // T_0..T_N along the current path, each N x N (strict upper triangle used)
  std::size_t t_mats_size_ = 0;
  std::vector<const double*> rows_;  // where row r of T_i is: rows_[i N + r] (row())
  std::vector<double> diag_;     // their diagonals, N values each
  std::vector<std::uint8_t> complete_;  // complete_[i]: rows i+1.. of T_i formed (row i always is)
  std::vector<double> lcol_, d_; // LDL^T factor of M_S(t) along the current path: column i at lcol_[i N ..]
  std::vector<double> sum_;      // sum of all entries of T_i
  std::vector<double> row_sum_;  // sum of row i of T_i right of the diagonal (formed with the row)
  std::vector<std::uint8_t> s_, best_;
  std::vector<int> comp_last_, comp_of_, comp_pins_;
  std::vector<int> twin_prev_;  // the previous member of agent i's twin class, -1 if none
  std::vector<AgentMask> nbr_;  // agent i's neighbours
  std::vector<double> x_, y_, w_, wcol_;  // vectors; N x N scratch (feasible(), polish())
  int n_comp_ = 0;
  int k_ = 0;
  double t_ = 0.0, mu_feasible_ = 0.0, best_lambda_ = 0.0;
  bool found_ = false, first_only_ = false, collect_ = false;
 public:
  bool free_order_ = false;  // the collecting search's branch order (set by the solver; the plain search: false)
 private:
  std::vector<Candidate> candidates_;
  bool overflow_ = false;
  int cut_ = 0;
  std::int64_t nodes_ = 0, eigen_solves_ = 0, certificates_ = 0;
  std::int64_t node_limit_ = 0;
  double time_limit_s_ = 0.0;
  std::chrono::steady_clock::time_point t0_{};
  std::int64_t next_check_ = std::numeric_limits<std::int64_t>::max();  // nodes_ at which the budget is checked
  bool stopped_ = false;
  std::vector<std::uint8_t> known_;
};

}  // namespace

void ExactBudget::validate() const {
  if (node_limit < 0)
    throw std::invalid_argument("ExactBudget.node_limit: expected >= 0 (0 = no limit), got " + std::to_string(node_limit));
  if (!(time_limit_s >= 0.0) || !std::isfinite(time_limit_s))
    throw std::invalid_argument("ExactBudget.time_limit_s: expected a finite value >= 0 (0 = no limit), got " +
                                std::to_string(time_limit_s));
}

ExactSolver::ExactSolver(const RateParams& params, int max_agents, const ExactBudget& budget)
    : Solver(params), max_agents_(max_agents), budget_(budget) {
  params_ = RateParams(params.control_gain, params.pinning_gain, params.rho_star);  // validates
  budget_.validate();
  if (max_agents < 1 || max_agents > kMaxAgents)
    throw std::invalid_argument("ExactSolver: max_agents = " + std::to_string(max_agents) + ": expected 1.." +
                                std::to_string(kMaxAgents));
}

ExactHint ExactHint::from_scores(const std::vector<double>& scores) {
  ExactHint h;
  h.priority.resize(scores.size());
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (std::isnan(scores[i]))
      throw std::invalid_argument("ExactHint::from_scores: score of agent DG" + std::to_string(i + 1) + " is NaN");
    h.priority[i] = static_cast<int>(i);
  }
  std::stable_sort(h.priority.begin(), h.priority.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  return h;
}

PinningResult ExactSolver::solve(const Graph& g, std::uint64_t /*stream*/) const { return solve_impl(g, nullptr); }

PinningResult ExactSolver::solve(const Graph& g, const ExactHint& hint) const { return solve_impl(g, &hint); }

namespace {

// Marks the agents of `ids` in `mask` (size n, zeroed here); throws naming `field` on an id out of range or twice.
void mark_agents(const std::vector<int>& ids, int n, const char* field, std::vector<std::uint8_t>& mask) {
  mask.assign(static_cast<std::size_t>(n), 0);
  for (int id : ids) {
    if (id < 0 || id >= n)
      throw std::invalid_argument(std::string("ExactHint: field '") + field + "': agent id " + std::to_string(id) +
                                  " out of range 0..N-1 = 0.." + std::to_string(n - 1) + " (ids are 0-based)");
    if (mask[id])
      throw std::invalid_argument(std::string("ExactHint: field '") + field + "': agent id " + std::to_string(id) +
                                  " listed twice");
    mask[id] = 1;
  }
}

}  // namespace

PinningResult ExactSolver::solve_impl(const Graph& g, const ExactHint* hint) const {
  const int n = g.n_agents();
  if (n < 1) throw std::invalid_argument("ExactSolver: empty graph");
  if (n > max_agents_)
    throw std::invalid_argument("ExactSolver: N = " + std::to_string(n) + " exceeds max_agents = " +
                                std::to_string(max_agents_) + " (use the GA for large graphs)");
  thread_local std::vector<std::uint8_t> listed, inc;
  thread_local std::vector<int> order;
  if (hint) {  // validated before the clock starts: bad ids are the caller's error, whatever the graph
    mark_agents(hint->priority, n, "priority", listed);
    mark_agents(hint->incumbent, n, "incumbent", inc);
  }
  const auto t0 = std::chrono::steady_clock::now();
  // Reused storage (one search object per thread): no allocation per solve once warm. Held through a pointer: with
  // the object itself thread_local, GCC specialised the search functions to its address, and in the library's
  // -fPIC build every member access then went through __tls_get_addr.
  thread_local std::unique_ptr<ExactSearch> storage;
  if (!storage) storage = std::make_unique<ExactSearch>();
  ExactSearch& search = *storage;
  search.reset(g, params_);
  search.set_budget(budget_.node_limit, budget_.time_limit_s, t0);
  PinningResult r;
  bool solved = false;
  // The size-k search for the optimum (problem (34) with the tie rule). Up to kPlainMaxAgents agents: the plain
  // search in the agents' own order. Above: the collecting search (ExactSearch::run_collect) on the graph relabelled
  // in the fail-first order below, whose candidates are then replayed in the plain search's order (lexicographic
  // agent lists) under its record rule; see docs/pinning.md for why the replay gives the plain search's answer.
  thread_local std::unique_ptr<ExactSearch> perm_storage;
  ExactSearch* perm = nullptr;
  thread_local std::vector<int> perm_order;  // perm_order[q]: the agent at position q of the relabelled graph
  PinSet best_set;
  double best_lambda = 0.0;
  auto stopped = [&] { return search.stopped() || (perm && perm->stopped()); };
  // The searches' budget: `share` of it, counted from the start of the solve over the nodes of both searches (no
  // limit without a budget). The relabelled search, when first built, gets the share in force.
  double budget_share = 1.0;
  auto give_budget = [&](double share) {
    budget_share = share;
    const std::int64_t nodes =
        budget_.node_limit > 0 ? std::max<std::int64_t>(1, static_cast<std::int64_t>(budget_.node_limit * share)) : 0;
    const double seconds = budget_.time_limit_s * share;
    search.set_budget(nodes > 0 ? std::max<std::int64_t>(1, nodes - (perm ? perm->nodes() : 0)) : 0, seconds, t0);
    if (perm) perm->set_budget(nodes > 0 ? std::max<std::int64_t>(1, nodes - search.nodes()) : 0, seconds, t0);
  };
  // The search on the graph relabelled in the fail-first order (built once per solve, when first needed).
  auto ensure_perm = [&] {
    if (!perm) {
      if (!perm_storage) perm_storage = std::make_unique<ExactSearch>();
      perm = perm_storage.get();
      perm->free_order_ = true;
      // Elimination order: repeatedly the agent with the smallest diagonal in the Schur complement of L over the
      // agents not yet ordered (the Kron-reduced Laplacian; ties to the lower id), i.e. the agent its remaining
      // links hold least, first. L is M_S(mu*) with every agent pinned at the density mu* / C that feasibility
      // needs on average (C (mu* / C) - mu* = 0). Measured against increasing degree and others in docs/pinning.md.
      thread_local std::vector<double> m;
      thread_local std::vector<int> left;  // the agents not yet ordered, increasing
      perm_order.resize(static_cast<std::size_t>(n));
      m.assign(static_cast<std::size_t>(n) * n, 0.0);
      left.resize(static_cast<std::size_t>(n));
      for (int u = 0; u < n; ++u) {
        left[u] = u;
        m[static_cast<std::size_t>(u) * n + u] = g.degree(u);
        for (int v = 0; v < n; ++v)
          if (g.has_edge(u, v)) m[static_cast<std::size_t>(u) * n + v] = -1.0;
      }
      for (int q = 0; q < n; ++q) {
        std::size_t at = 0;
        for (std::size_t p = 1; p < left.size(); ++p)
          if (m[static_cast<std::size_t>(left[p]) * n + left[p]] <
              m[static_cast<std::size_t>(left[at]) * n + left[at]] - 1e-12)
            at = p;
        const int best = left[at];
        perm_order[q] = best;
        left.erase(left.begin() + static_cast<std::ptrdiff_t>(at));
        const double* rb = &m[static_cast<std::size_t>(best) * n];
        if (!(rb[best] > 0.0)) continue;  // the last agent of a component: no coupling left
        for (int a : left) {
          double* ra = &m[static_cast<std::size_t>(a) * n];
          if (ra[best] == 0.0) continue;
          const double f = ra[best] / rb[best];
          for (int b : left) ra[b] -= f * rb[b];
        }
      }
      std::vector<int> pos(static_cast<std::size_t>(n));
      for (int q = 0; q < n; ++q) pos[perm_order[q]] = q;
      Graph h(n);
      for (int u = 0; u < n; ++u)
        for (int v = u + 1; v < n; ++v)
          if (g.has_edge(u, v)) h.add_edge(pos[u], pos[v]);
      perm->reset(h, params_);
      // Twins have the same Schur diagonals bit for bit (the reduction treats them alike), so the scan above
      // orders them by id; the call keeps the twin cut sound without relying on it.
      perm->order_twins_by(perm_order);
      give_budget(budget_share);
    }
  };
  auto optimise = [&](int k) -> bool {
    if (n <= kPlainMaxAgents) {
      const bool found = search.run(k);
      if (found) best_set = search.best_set(), best_lambda = search.best_lambda();
      return found;
    }
    ensure_perm();
    const bool found = perm->run_collect(k);
    auto to_agents = [&](const AgentMask& mask) {
      AgentMask m;
      mask.for_each([&](int q) { m.set(perm_order[q]); });
      return m;
    };
    auto to_set = [&](const AgentMask& m) {
      PinSet set;
      m.for_each([&](int i) { set.push_back(i); });
      return set;
    };
    if (perm->overflow()) {
      const bool plain = search.run(k);
      if (plain) best_set = search.best_set(), best_lambda = search.best_lambda();
      return plain;
    }
    if (!found) return false;
    if (perm->stopped()) {  // the best set so far (the result is not optimal)
      AgentMask m;
      for (int q = 0; q < n; ++q)
        if (perm->best_mask()[q]) m.set(q);
      best_set = to_set(to_agents(m));
      best_lambda = perm->best_lambda();
      return true;
    }
    // Every k-set with lambda_min above `complete` is a candidate (margin 1e-12 for the pivot tests' rounding).
    const double mu = detail::feasibility_shift(params_);
    const double complete = std::max(mu, perm->best_lambda() * (1.0 - kCollectWindow)) * (1.0 + 1e-12);
    thread_local std::vector<std::pair<AgentMask, double>> cands;
    cands.clear();
    for (const auto& c : perm->candidates())
      if (c.rho > complete || !(complete > mu * (1.0 + 1e-12))) cands.push_back({to_agents(c.mask), c.rho});
    // Lexicographic order of the agent lists (sets of one size): the set holding the lowest differing agent first.
    std::sort(cands.begin(), cands.end(), [](const auto& a, const auto& b) { return a.first.lex_before(b.first); });
    // The plain search meets the first candidate with an incumbent (if any) below `complete`: the first candidate is
    // its record unless it lies within the tie tolerance of `complete`; then the plain search decides.
    if (cands.empty() || (complete > mu * (1.0 + 1e-12) && !(cands.front().second > complete * (1.0 + 1.1e-12)))) {
      const bool plain = search.run(k);
      if (plain) best_set = search.best_set(), best_lambda = search.best_lambda();
      return plain;
    }
    std::size_t inc = 0;
    for (std::size_t j = 1; j < cands.size(); ++j)
      if (cands[j].second > cands[inc].second * (1.0 + detail::kRelTol)) inc = j;
    best_set = to_set(cands[inc].first);
    best_lambda = cands[inc].second;
    return true;
  };
  const int k_lb = search.cardinality_lower_bound();
  int proven_lb = k_lb;  // every size below it is refuted
  // The smallest feasible set known so far (from the hint or a first-feasible search): the answer of a search that
  // runs out of budget before its own optimum is found.
  std::vector<std::uint8_t>& known = search.known_set();
  int known_k = -1;
  std::int64_t extra_evals = 0;
  const bool hinted = hint && (!hint->priority.empty() || !hint->incumbent.empty());
  const bool budgeted = budget_.node_limit > 0 || budget_.time_limit_s > 0.0;
  if (hinted || budgeted) {
    // Warm start, and the anytime answer of a budgeted solve. An upper bound k_ub on k* comes from the hint's
    // incumbent (if the solver's own test finds it feasible) or else from the shortest feasible prefix of an order:
    // the hint's priority, or without a hint the fail-first order of the collecting search (agents its links hold
    // least first), less the agents a greedy drop pass then unpins (drop_pass). Then sizes k_ub - 1, k_ub - 2, ...
    // are searched for any feasible set (the search stops at the first), down to the first size with none: that
    // exhaustive refutation refutes every smaller size too (monotonicity), so k* is known without searching the sizes
    // in between. Size k* is then searched exactly as without a hint (the tie rule), so the set and lambda_min are
    // the unhinted ones. Under a budget the descent gets at most half of it; if it refutes no size, the search at the
    // smallest size found (for lambda_min) runs up to three quarters, and the search upwards from k_lb (the lower
    // bound, and the optimum) the rest, the descent's set being the answer if neither finds a better one. The descent
    // searches in the agents' own order up to kPlainMaxAgents agents (with the priority as the branching order the
    // refutation took longer: docs/benchmarks/2026-12-13-to-18-performance.md), in the fail-first relabelling above.
    int k_ub = -1;
    if (hinted && !hint->incumbent.empty()) {
      ++extra_evals;
      if (search.feasible(inc.data())) {
        k_ub = static_cast<int>(hint->incumbent.size());
        known = inc;
      }
    }
    if (k_ub < 0 && (budgeted || !hint->priority.empty())) {
      // Shortest feasible prefix of the order (a hint's unlisted agents after it, in increasing id), by bisection:
      // feasibility is monotone along the prefixes.
      order.clear();
      if (hinted && !hint->priority.empty()) {
        for (int id : hint->priority) order.push_back(id);
        for (int i = 0; i < n; ++i)
          if (!listed[i]) order.push_back(i);
      } else {
        ensure_perm();
        order = perm_order;
      }
      thread_local std::vector<std::uint8_t> prefix;
      prefix.resize(static_cast<std::size_t>(n));
      auto prefix_feasible = [&](int m) {
        ++extra_evals;
        for (int q = 0; q < n; ++q) prefix[order[q]] = q < m;
        return search.feasible(prefix.data());
      };
      if (prefix_feasible(n)) {
        int lo = std::max(k_lb, 1) - 1, hi = n;  // prefix lo infeasible (k_lb is a lower bound), prefix hi feasible
        while (hi - lo > 1) {
          const int mid = (lo + hi) / 2;
          (prefix_feasible(mid) ? hi : lo) = mid;
        }
        known.resize(static_cast<std::size_t>(n));
        for (int q = 0; q < n; ++q) known[order[q]] = q < hi;
        extra_evals += 2;  // the drop pass's factorisation and certificate
        k_ub = hi - search.drop_pass(known.data(), order);
      }
    }
    if (k_ub >= 0) {
      known_k = k_ub;
      const bool relabelled = n > kPlainMaxAgents;
      if (relabelled) ensure_perm();
      ExactSearch& down = relabelled ? *perm : search;
      give_budget(budgeted ? 0.5 : 1.0);
      int k = k_ub - 1;
      while (k >= k_lb && down.run_first(k)) {
        k_ub = k--;
        known_k = k_ub;
        if (relabelled)
          for (int q = 0; q < n; ++q) known[perm_order[q]] = down.best_mask()[q];
        else
          known = down.best_mask();
      }
      const bool refuted = !down.stopped();  // size k has no feasible set (or k < k_lb)
      if (refuted) {
        give_budget(1.0);
        proven_lb = std::max(proven_lb, k + 1);
        solved = optimise(k_ub);
      } else {  // out of its share: a larger lambda_min at the size found
        give_budget(0.75);
        if (optimise(known_k) && search.lambda_of(known) < best_lambda) {
          for (int i = 0; i < n; ++i) known[i] = 0;
          for (int a : best_set) known[a] = 1;
        }
        give_budget(1.0);
      }
      // A feasible k_ub-set exists, so the exact search at k_ub succeeds; if rounding at the feasibility boundary
      // ever made it disagree, the search from the lower bound below decides.
    }
  }
  for (int k = k_lb; k <= n && !solved && !stopped(); ++k) {
    solved = optimise(k);
    if (!solved && !stopped()) proven_lb = std::max(proven_lb, k + 1);
  }
  if (solved) {  // a feasible set of size k* (proven: every smaller size is refuted)
    r.pinning = best_set;
    r.lambda_min = best_lambda;
    r.feasible = true;
    r.optimal = !stopped();
  } else if (stopped()) {
    // Out of budget before a feasible set of the current size was found: the smallest known feasible set, else the
    // degree heuristic's (feasible whenever any set is).
    if (known_k >= 0) {
      r.pinning.clear();
      for (int i = 0; i < n; ++i)
        if (known[i]) r.pinning.push_back(i);
      r.lambda_min = search.lambda_of(known);
      r.feasible = true;
    } else {
      const PinningResult d = DegreeSolver(params_).solve(g);
      r.pinning = d.pinning;
      r.lambda_min = d.lambda_min;
      r.feasible = d.feasible;
      extra_evals += d.evaluations;
    }
    r.optimal = false;
  } else {
    // Even pinning every agent misses rho* (lambda_min(L + C I) = C < mu*): report the best achievable rate.
    r.pinning.resize(n);
    for (int i = 0; i < n; ++i) r.pinning[i] = i;
    r.lambda_min = search.lambda_of(std::vector<std::uint8_t>(n, 1));
    r.feasible = false;
    r.optimal = false;
  }
  r.stopped = stopped();
  if (r.optimal || !r.feasible) {
    r.cardinality_lower_bound = r.feasible ? static_cast<int>(r.pinning.size()) : n + 1;
    r.lambda_upper_bound = r.lambda_min;
  } else {
    r.cardinality_lower_bound = std::min(proven_lb, static_cast<int>(r.pinning.size()));
    r.lambda_upper_bound = std::max(r.lambda_min, search.lambda_upper_bound(static_cast<int>(r.pinning.size())));
  }
  r.cardinality = static_cast<int>(r.pinning.size());
  r.rate = params_.control_gain * r.lambda_min;
  r.evaluations = search.nodes() + search.eigen_solves() + extra_evals;
  if (perm) r.evaluations += perm->nodes() + perm->eigen_solves();
  r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace pdma::pinning
