// Certified decoding: threshold; add by score until rho* holds; drop by reverse score while it
// holds; optionally a score-guided search for a smaller feasible set among the top-scored agents. Every feasibility
// verdict is the LDL^T test of L + C Psi - mu* I (eq. 33; pinning/detail/ldlt.hpp, as pinning::RateEvaluator).
#include "pdma/infer/decide.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>

#include "kernels/inverse.hpp"
#include "pdma/core/error.hpp"
#include "pdma/pinning/detail/ldlt.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::infer {

pinning::PinningResult as_pinning_result(const Decision& d, const pinning::RateParams& params) {
  pinning::PinningResult r;
  r.pinning = d.pinning;
  r.cardinality = static_cast<int>(d.pinning.size());
  r.rate = d.rate;
  r.lambda_min = d.rate / params.control_gain;
  r.feasible = d.feasible;
  r.optimal = false;
  r.elapsed_s = d.elapsed_s;
  return r;
}

DecideOptions resolved(DecideOptions options, int n_agents) {
  // The rank-window searches by default up to kNeighbourhoodSearchAgents agents (the header says why).
  const bool small = n_agents <= kNeighbourhoodSearchAgents;
  if (!options.search_budget) options.search_budget = small ? 128 : 0;
  if (!options.rate_candidates) options.rate_candidates = small ? 12 : 0;
  return options;
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

namespace dk = pinning::detail;

/// Above this many agents the add and drop passes of SchurTests decoding run on K of the thresholded set (one sweep,
/// a rank-one update per move: add_drop_k) or as Schur complements (add_drop_schur) instead of N x N LDL^T tests; at
/// or below it the N x N tests are cheaper and the decisions stay those of the reference path bit for bit.
constexpr int kSchurAddDropAgents = kNeighbourhoodSearchAgents;

/// The swap search tests its swaps at s = lambda_min (1 + kSwapShift): a swap passes iff it raises lambda_min by
/// more than this fraction. At 1e-6 the inverse K = (A - s I)^{-1} has entries ~1e6 / lambda_min (not ~1e12, as at
/// the tie tolerance 1e-12), so a swap's inverse from K by two Sherman-Morrison steps carries ~1e-10 relative
/// rounding and its inverse iteration converges to the certified lambda_min within ~2e-10.
constexpr double kSwapShift = 1e-6;

/// Positive-definiteness of A = L + C Psi - shift I (the LDL^T test); `lap` is the N x N Laplacian, row-major,
/// `work` N x N scratch. NN > 0: N fixed at compile time.
template <int NN>
bool positive_definite(const double* lap, const std::uint8_t* pinned, int n_runtime, double c, double shift,
                       double* work) noexcept {
  const int n = NN > 0 ? NN : n_runtime;
  double* a = work;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < i; ++j) a[i * n + j] = lap[i * n + j];
    a[i * n + i] = lap[i * n + i] + (pinned[i] ? c : 0.0) - shift;
  }
  return dk::ldl_positive_definite<NN>(a, n);
}

/// Number of eigenvalues of the Laplacian below `shift` (Sylvester's law of inertia on the LDL^T factorisation of
/// L - shift I, no pivoting; 0 = no information when a pivot vanishes). By Weyl's inequality for a rank-c positive
/// semidefinite update, lambda_min(L + C Psi_S) <= lambda_{c+1}(L), so no set of fewer pins than this count meets
/// rho*: a lower bound on the cardinality that prunes the score-guided search.
int eigenvalues_below(const double* lap, int n, double shift, double* a) noexcept {
  return std::max(0, dk::ldlt_factor<0, dk::Pivots::nonzero>(lap, n, shift, a));
}

}  // namespace

/// The Decider's workspace and decoding steps. Every member is a value (vectors, the evaluator, the solver), so a
/// copy owns storage of its own.
class Decider::Impl {
 public:
  Impl(const Model& model, const DecideOptions& options, std::size_t max_batch);

  const Model& model() const noexcept { return *model_; }
  const DecideOptions& options() const noexcept { return options_; }
  void decide(const pinning::Graph& g, Decision& out);
  const Decision& decide(const pinning::Graph& g);
  const Decision& decide(std::span<const double> laplacian_vector);
  const Decision& decide(std::span<const float> laplacian_vector);
  void decide_batch(const float* laplacian_vectors, std::size_t count, std::span<Decision> out);
  void decide_batch(std::span<const pinning::Graph> graphs, std::span<Decision> out);

 private:
  void check_vector(const float* v) const;
  void load_laplacian(const float* v);
  void decode(const float* scores, Decision& out);
  /// The thresholded set: agent i pinned iff its score is >= the threshold.
  void threshold_mask(const float* scores, std::uint8_t* mask) const noexcept {
    for (int i = 0; i < n_; ++i) mask[i] = scores[i] >= threshold_ ? 1 : 0;
  }
  struct FullTests;
  struct SchurTests;
  template <class Tests>
  bool decode_certified(Decision& out, Tests& tests);
  bool add_drop(Decision& out, int& count) noexcept;
  bool add_drop_schur(Decision& out, int& count) noexcept;
  void split_by_score(const std::uint8_t* mask, int& m, int& np) noexcept;
  bool exchange_search(std::uint8_t* mask, int& count, int lower) noexcept;
  bool swap_search(std::uint8_t* mask) noexcept;
  bool mask_inverse(const std::uint8_t* mask, double shift, int negatives) noexcept;
  int mask_inverse_inertia(const std::uint8_t* mask, double shift, int max_negatives) noexcept;
  bool add_drop_k(Decision& out, int& count) noexcept;
  bool rank_one_inverse(double* k, int j, double den) noexcept;
  void k0_is(const std::uint8_t* mask) noexcept {
    std::copy_n(mask, n_, k0_mask_.data());
    k0_valid_ = true;
  }
  bool k0_of(const std::uint8_t* mask) const noexcept {
    return k0_valid_ && std::equal(mask, mask + n_, k0_mask_.data());
  }
  void load_lapc(const std::uint8_t* mask) noexcept;
  double lambda_by_k(const std::uint8_t* mask, double shift, int terms, const double* p, const double* den) noexcept;
  bool load_inverse(double shift) noexcept;
  bool load_inverse_at(double shift, double* out) noexcept;
  int factor_unpinned(const int* d, int m) noexcept;
  double factor_row(const int* d, int k) noexcept;
  int unpinned_of_ranks(std::uint32_t ranks, int* d) const noexcept;
  bool certify_lambda(const std::uint8_t* mask) noexcept;
  void finish(Decision& out);
  void decode_exact(Decision& out);
  void size_decision(Decision& d) const;
  bool feasible(const std::uint8_t* mask) noexcept;
  bool positive_definite_at(const std::uint8_t* mask, double shift) noexcept;
  double lambda_min(const std::uint8_t* mask);
  double lambda_min_from(const std::uint8_t* mask, double lower, bool certify);
  bool drop_pass(std::uint8_t* mask, int& count) noexcept;
  void rank_mask(std::uint32_t ranks, std::uint8_t* mask) const noexcept;
  void set_window(int cardinality) noexcept;
  void find_components() noexcept;
  void count_component_bound() noexcept;
  /// Lower bound on the size of every feasible set of the current graph (find_components() computes it).
  int component_bound() const noexcept { return comp_bound_; }

  const Model* model_;
  DecideOptions options_;
  float threshold_;
  int n_;
  int d_;
  std::size_t max_batch_;
  std::vector<float> input_, scratch_, batch_in_, batch_out_, batch_scratch_;
  std::vector<double> lap_, chol_;   // the Laplacian (row-major) and the LDL^T workspace
  double shift_ = 0.0;
  Eigen::MatrixXd laplacian_;
  pinning::RateEvaluator evaluator_; // lambda_min by a full eigen-solve: the fallback of lambda_min_from()
  bool evaluator_loaded_ = false;
  std::vector<int> order_;           // agents by descending score
  std::vector<std::uint8_t> trial_;
  std::vector<int> combo_;
  std::vector<std::uint8_t> best_;
  double lambda_ = 0.0;   // lambda_min of the decided set when the rate search computed it
  bool have_lambda_ = false;
  bool lambda_certified_ = false;  // lambda_ carries the bracket certificate (else finish() tests it)
  // Inverse iteration (lambda_min_from): the matrix L + C Psi, two LDL^T factors, two vectors.
  std::vector<double> amat_, fac_a_, fac_b_, vec_u_, vec_w_;
  // Subsets of `search_ranks_` consecutive ranks as bit masks, per cardinality, by rank sum (then lexicographic):
  // subsets_[c] for c = 0..search_ranks_. Built in the constructor. Bit b of a candidate is rank rank_base_ + b;
  // ranks below rank_base_ are pinned in every candidate, ranks past the window in none (set_window()).
  int search_ranks_ = 0;
  int rank_base_ = 0;
  std::vector<std::vector<std::uint32_t>> subsets_;
  // Connected components of the current graph (labels, and the agents of each) for pruning the searches.
  std::vector<int> comp_, comp_stack_, comp_next_;
  std::vector<std::uint64_t> adj_;  // N <= 64: row i's neighbours as bits (find_components)
  int n_comp_ = 0;
  // Decoding::guided_exact: the solver and its warm start (vectors reserved at construction).
  pinning::ExactSolver exact_;
  pinning::ExactHint hint_;
  pinning::Graph graph_, empty_graph_;  // the current graph, rebuilt from the Laplacian (storage reused)
  int comp_bound_ = 1;
  // Schur-complement tests (SchurTests): B = (L + (C - s) I)^{-1} at the shift `inv_shift_`; a set S is
  // feasible at s iff I - C B_UU is positive definite, U the unpinned agents (Haynsworth inertia additivity), a
  // |U| x |U| LDL^T instead of an N x N one. The LDL^T rows of the last tested U are kept: a U sharing a leading
  // run of agents with it reuses those rows (`fac_len_` valid rows of `fac_u_`, lower factor in `sfac_`, the
  // pivots' inverses in `spiv_`). `lapc_` (L + C I, or L + C Psi_S for mask_inverse) and `inv_work_` (2 N) are the
  // inverses' input and scratch.
  std::vector<double> lapc_, inv_work_, binv_, binv2_, sfac_, swk_, spiv_;
  std::vector<double> kinv_;  // (L + C Psi_S - s I)^{-1} of the exchange and swap searches (mask_inverse)
  detail::InverseKernels kern_;  // the sweep, rank-one update and K u, for the model's instruction set
  std::vector<double> pvec_;  // swap_search: the two rank-one terms of a swap's inverse (2 N)
  std::vector<double> kmu_;   // K at mu* while the swap search uses kinv_ at other shifts (swap_search)
  // kinv_ is K at mu* of the set k0_mask_ when k0_valid_ (k0_of(mask): of `mask`); any other write of kinv_ clears it.
  bool k0_valid_ = false;
  std::vector<std::uint8_t> k0_mask_;
  std::vector<int> fac_u_, list_u_;
  int fac_len_ = 0;
  bool fac_fail_ = false;  // row fac_len_ (agent fac_u_[fac_len_]) had a non-positive pivot
  // Two slots: binv_ for the shift mu* (the cardinality tests), binv2_ for any other (the rate tests); B of the
  // last load_inverse() is `bcur_`. inv_loaded_[k]: slot k holds B at inv_at_[k] for the current graph (inv_ok_[k]:
  // it exists).
  double inv_shift_ = 0.0;
  const double* bcur_ = nullptr;
  bool inv_loaded_[2] = {false, false};
  bool inv_ok_[2] = {false, false};
  double inv_at_[2] = {0.0, 0.0};
  // Exchange search: K_xx over the unpinned agents U (xgd_) and K_xa per pinned agent a (xw_, row a: over U); the
  // pinned agents in ascending score (xp_; the unpinned in list_u_: split_by_score, shared with the swap search);
  // a pair's repair scores over U (xh_).
  std::vector<double> xw_, xgd_, xh_;
  std::vector<int> xp_;
  std::vector<std::uint32_t> comp_ranks_;  // per component: the window bits of its agents
  std::vector<std::uint8_t> comp_fixed_;   // per component: pinned below the window
  Decision decision_;
};

bool Decider::Impl::positive_definite_at(const std::uint8_t* mask, double shift) noexcept {
  const double c = model_->decision().pinning_gain;
  switch (n_) {
    case 10: return positive_definite<10>(lap_.data(), mask, n_, c, shift, chol_.data());
    case 30: return positive_definite<30>(lap_.data(), mask, n_, c, shift, chol_.data());
    default: return positive_definite<0>(lap_.data(), mask, n_, c, shift, chol_.data());
  }
}

double Decider::Impl::lambda_min_from(const std::uint8_t* mask, double lower, bool certify) {
  const double c = model_->decision().pinning_gain;
  for (int i = 0; i < n_; ++i) {
    const double* row = lap_.data() + static_cast<std::size_t>(i) * n_;
    double* dst = amat_.data() + static_cast<std::size_t>(i) * n_;
    for (int j = 0; j < n_; ++j) dst[j] = row[j];
    dst[i] += mask[i] ? c : 0.0;
  }
  const auto iterate = [&]<int NN>() {
    return dk::inverse_iteration<NN>(amat_.data(), n_, lower, certify, fac_a_.data(), fac_b_.data(), vec_u_.data(),
                                     vec_w_.data());
  };
  const double lam = n_ == 10   ? iterate.template operator()<10>()
                     : n_ == 30 ? iterate.template operator()<30>()
                                : iterate.template operator()<0>();
  if (std::isfinite(lam)) return lam;
  return lambda_min(mask);  // no convergence (clustered spectrum): the full eigen-solve
}

void Decider::Impl::rank_mask(std::uint32_t ranks, std::uint8_t* mask) const noexcept {
  for (int i = 0; i < n_; ++i) mask[i] = 0;
  for (int r = 0; r < rank_base_; ++r) mask[order_[r]] = 1;
  for (int r = rank_base_; ranks != 0; ++r, ranks >>= 1)
    if (ranks & 1u) mask[order_[r]] = 1;
}

void Decider::Impl::set_window(int cardinality) noexcept {
  // Sets of `cardinality` pins: the top ranks fixed, the last ~search_ranks_ / 2 pins varied over the window. While
  // N <= search_ranks_ the window is every rank (base 0).
  rank_base_ = n_ > search_ranks_ ? std::min(std::max(0, cardinality - search_ranks_ / 2), n_ - search_ranks_) : 0;
  for (int q = 0; q < n_comp_; ++q) comp_ranks_[q] = 0, comp_fixed_[q] = 0;
  for (int r = 0; r < rank_base_; ++r) comp_fixed_[comp_[order_[r]]] = 1;
  for (int b = 0; b < search_ranks_; ++b) comp_ranks_[comp_[order_[rank_base_ + b]]] |= 1u << b;
}

void Decider::Impl::find_components() noexcept {
  n_comp_ = 0;
  if (n_ <= 64) {
    // Breadth-first on the adjacency bit rows, from the lowest agent not yet labelled (the labels of the search below).
    for (int i = 0; i < n_; ++i) {
      const double* row = lap_.data() + static_cast<std::size_t>(i) * n_;
      std::uint64_t bits = 0;
      for (int j = 0; j < n_; ++j) bits |= static_cast<std::uint64_t>(row[j] != 0.0) << j;
      adj_[i] = bits & ~(std::uint64_t{1} << i);
    }
    std::uint64_t unseen = n_ == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n_) - 1;
    while (unseen != 0) {
      std::uint64_t frontier = unseen & (~unseen + 1);
      while (frontier != 0) {
        unseen &= ~frontier;
        std::uint64_t next = 0;
        for (std::uint64_t f = frontier; f != 0; f &= f - 1) {
          const int v = std::countr_zero(f);
          comp_[v] = n_comp_;
          next |= adj_[v];
        }
        frontier = next & unseen;
      }
      ++n_comp_;
    }
    count_component_bound();
    return;
  }
  for (int i = 0; i < n_; ++i) comp_[i] = -1;
  for (int s = 0; s < n_; ++s) {
    if (comp_[s] >= 0) continue;
    int top = 0;
    comp_stack_[top++] = s;
    comp_[s] = n_comp_;
    while (top > 0) {
      const int v = comp_stack_[--top];
      const double* row = lap_.data() + static_cast<std::size_t>(v) * n_;
      for (int j = 0; j < n_; ++j)
        if (row[j] != 0.0 && j != v && comp_[j] < 0) {
          comp_[j] = n_comp_;
          comp_stack_[top++] = j;
        }
    }
    ++n_comp_;
  }
  count_component_bound();
}

void Decider::Impl::count_component_bound() noexcept {
  // Component W (indicator x): lambda_min(L + C Psi_S) <= x^T (L + C Psi_S) x / |W| = C |S & W| / |W|, so W needs
  // at least mu* |W| / C pins (and at least one); the sum over the components bounds every feasible set's size.
  const double per_agent = shift_ / model_->decision().pinning_gain * (1.0 - 1e-9);
  for (int k = 0; k < n_comp_; ++k) comp_next_[k] = 0;
  for (int i = 0; i < n_; ++i) ++comp_next_[comp_[i]];
  int bound = 0;
  for (int k = 0; k < n_comp_; ++k)
    bound += std::max(1, static_cast<int>(std::ceil(per_agent * static_cast<double>(comp_next_[k]))));
  comp_bound_ = std::min(bound, n_);
}

bool Decider::Impl::drop_pass(std::uint8_t* mask, int& count) noexcept {
  // No set of fewer than component_bound() (>= 1) pins meets rho*: the pass ends there without a test.
  bool dropped = false;
  for (int r = n_ - 1; r >= 0 && count > component_bound(); --r) {
    const int a = order_[r];
    if (!mask[a]) continue;
    mask[a] = 0;
    if (feasible(mask)) {
      --count;
      dropped = true;
    } else {
      mask[a] = 1;
    }
  }
  return dropped;
}

bool Decider::Impl::feasible(const std::uint8_t* mask) noexcept {
  const double c = model_->decision().pinning_gain;
  switch (n_) {
    case 8: return positive_definite<8>(lap_.data(), mask, n_, c, shift_, chol_.data());
    case 10: return positive_definite<10>(lap_.data(), mask, n_, c, shift_, chol_.data());
    case 12: return positive_definite<12>(lap_.data(), mask, n_, c, shift_, chol_.data());
    case 16: return positive_definite<16>(lap_.data(), mask, n_, c, shift_, chol_.data());
    case 30: return positive_definite<30>(lap_.data(), mask, n_, c, shift_, chol_.data());
    default: return positive_definite<0>(lap_.data(), mask, n_, c, shift_, chol_.data());
  }
}

double Decider::Impl::lambda_min(const std::uint8_t* mask) {
  if (!evaluator_loaded_) {
    for (int i = 0; i < n_; ++i)
      for (int j = 0; j < n_; ++j) laplacian_(i, j) = lap_[static_cast<std::size_t>(i) * n_ + j];
    evaluator_.set_laplacian(laplacian_);
    evaluator_loaded_ = true;
  }
  return evaluator_.lambda_min(mask);
}

Decider::Impl::Impl(const Model& model, const DecideOptions& options, std::size_t max_batch)
    : model_(&model), options_(resolved(options, model.n_agents())), n_(model.n_agents()), d_(model.input_size()),
      max_batch_(max_batch), evaluator_(model.n_agents(), model.decision()), exact_(model.decision()),
      kern_(detail::inverse_kernels(model.forward_kernel())) {
  if (options_.threshold >= 0.0f && !(options_.threshold > 0.0f && options_.threshold < 1.0f))
    throw std::invalid_argument("DecideOptions.threshold: expected a value in (0, 1) or < 0 for the model's, got " +
                                std::to_string(options_.threshold));
  if (*options_.rate_candidates < 0)
    throw std::invalid_argument("DecideOptions.rate_candidates: expected >= 0, got " +
                                std::to_string(*options_.rate_candidates));
  if (options_.rate_swaps < 0)
    throw std::invalid_argument("DecideOptions.rate_swaps: expected >= 0, got " + std::to_string(options_.rate_swaps));
  if (!(options_.swap_min_gain >= 0.0 && options_.swap_min_gain < 1.0))
    throw std::invalid_argument("DecideOptions.swap_min_gain: expected a value in [0, 1), got " +
                                std::to_string(options_.swap_min_gain));
  if (options_.exchange_pairs < 0)
    throw std::invalid_argument("DecideOptions.exchange_pairs: expected >= 0, got " +
                                std::to_string(options_.exchange_pairs));
  if (*options_.search_budget < 0)
    throw std::invalid_argument("DecideOptions.search_budget: expected >= 0, got " +
                                std::to_string(*options_.search_budget));
  if (max_batch_ < 1) throw std::invalid_argument("Decider: max_batch must be >= 1");
  hint_.priority.reserve(n_);
  hint_.incumbent.reserve(n_);
  graph_ = pinning::Graph(n_);
  empty_graph_ = pinning::Graph(n_);
  threshold_ = options_.threshold >= 0.0f ? options_.threshold : model.threshold();
  input_.resize(d_);
  scratch_.resize(model.scratch_size());
  batch_in_.resize(max_batch_ * d_);
  batch_out_.resize(max_batch_ * n_);
  batch_scratch_.resize(model.batch_scratch_size(max_batch_));
  laplacian_.setZero(n_, n_);
  lap_.assign(static_cast<std::size_t>(n_) * n_, 0.0);
  chol_.assign(static_cast<std::size_t>(n_) * n_, 0.0);
  // Feasible iff rate >= rho* (1 - 1e-12): the same relative tolerance as pinning::RateEvaluator::feasible.
  shift_ = model.decision().mu_star() * (1.0 - 1e-12);
  order_.resize(n_);
  trial_.resize(n_);
  combo_.resize(n_);
  best_.resize(n_);
  amat_.assign(static_cast<std::size_t>(n_) * n_, 0.0);
  fac_a_.assign(amat_.size(), 0.0);
  fac_b_.assign(amat_.size(), 0.0);
  vec_u_.assign(n_, 0.0);
  vec_w_.assign(n_, 0.0);
  comp_.assign(n_, 0);
  comp_stack_.assign(n_, 0);
  adj_.assign(n_, 0);
  comp_next_.assign(n_, 0);
  comp_ranks_.assign(n_, 0u);
  comp_fixed_.assign(n_, 0);
  lapc_.assign(amat_.size(), 0.0);
  inv_work_.assign(2 * static_cast<std::size_t>(n_), 0.0);
  binv_.assign(amat_.size(), 0.0);
  binv2_.assign(amat_.size(), 0.0);
  kinv_.assign(amat_.size(), 0.0);
  kmu_.assign(amat_.size(), 0.0);
  k0_mask_.assign(n_, 0);
  pvec_.assign(2 * static_cast<std::size_t>(n_), 0.0);
  bcur_ = binv_.data();
  sfac_.assign(amat_.size(), 0.0);
  swk_.assign(amat_.size(), 0.0);
  spiv_.assign(n_, 0.0);
  fac_u_.assign(n_, -1);
  xw_.assign(amat_.size(), 0.0);
  xgd_.assign(n_, 0.0);
  xh_.assign(n_, 0.0);
  xp_.assign(n_, 0);
  list_u_.assign(n_ + 1, 0);
  // Candidate subsets of the top-ranked agents, per cardinality, by rank sum (ties: the smaller bit pattern).
  search_ranks_ = std::min(n_, 12);
  subsets_.assign(search_ranks_ + 1, {});
  for (std::uint32_t m = 1; m < (1u << search_ranks_); ++m) subsets_[std::popcount(m)].push_back(m);
  for (auto& list : subsets_) {
    auto rank_sum = [](std::uint32_t m) {
      int s = 0;
      for (int r = 0; m != 0; ++r, m >>= 1) s += (m & 1u) ? r : 0;
      return s;
    };
    std::stable_sort(list.begin(), list.end(), [&](std::uint32_t a, std::uint32_t b) {
      const int ra = rank_sum(a), rb = rank_sum(b);
      return ra != rb ? ra < rb : a < b;
    });
  }
  size_decision(decision_);
}

void Decider::Impl::size_decision(Decision& d) const {
  if (d.scores.size() != static_cast<std::size_t>(n_)) {
    d.scores.assign(n_, 0.0f);
    d.mask.assign(n_, 0);
    d.pinning.clear();
    d.pinning.reserve(n_);
  }
}

void Decider::Impl::check_vector(const float* v) const {
  // Off-diagonal entries 0 or -1; diagonal = number of -1 in its row (vectorize_laplacian layout).
  int row_start = 0;
  for (int i = 0; i < n_; ++i) {
    for (int j = i + 1; j < n_; ++j) {
      const float x = v[row_start + (j - i)];
      if (x != 0.0f && x != -1.0f)
        throw InputError("Laplacian vector entry (" + std::to_string(i + 1) + ", " + std::to_string(j + 1) +
                         ") is " + std::to_string(x) + ", expected 0 or -1 (the Laplacian of a simple graph)");
    }
    row_start += n_ - i;
  }
  row_start = 0;
  for (int i = 0; i < n_; ++i) {
    int degree = 0;
    // Row i: entries (k, i) for k < i live in earlier rows, (i, j) for j > i in this one.
    int rs = 0;
    for (int k = 0; k < i; ++k) {
      degree += v[rs + (i - k)] != 0.0f;
      rs += n_ - k;
    }
    for (int j = i + 1; j < n_; ++j) degree += v[row_start + (j - i)] != 0.0f;
    if (v[row_start] != static_cast<float>(degree))
      throw InputError("Laplacian vector entry (" + std::to_string(i + 1) + ", " + std::to_string(i + 1) + ") is " +
                       std::to_string(v[row_start]) + ", expected the degree " + std::to_string(degree));
    row_start += n_ - i;
  }
}

void Decider::Impl::load_laplacian(const float* v) {
  k0_valid_ = false;
  int idx = 0;
  for (int i = 0; i < n_; ++i)
    for (int j = i; j < n_; ++j, ++idx) {
      lap_[static_cast<std::size_t>(i) * n_ + j] = v[idx];
      lap_[static_cast<std::size_t>(j) * n_ + i] = v[idx];
    }
  evaluator_loaded_ = false;
  inv_loaded_[0] = inv_loaded_[1] = false;
}

/// The tests of the score-guided searches, every verdict an N x N LDL^T test (the reference, and the fallback of
/// SchurTests). A candidate is a set of ranks (bit r: the agent of rank r is pinned); trial_ holds its mask after a
/// passing verdict.
struct Decider::Impl::FullTests {
  Impl& d;
  static constexpr bool needs_certificate = false;  // its verdicts are the certificate
  static constexpr bool schur = false;
  bool usable() const noexcept { return true; }
  bool begin_cardinality() noexcept { return true; }
  bool feasible(std::uint32_t ranks) noexcept {
    d.rank_mask(ranks, d.trial_.data());
    return d.feasible(d.trial_.data());
  }
  bool begin_rate(double) noexcept { return true; }
  bool passes(std::uint32_t ranks, double s) noexcept {
    d.rank_mask(ranks, d.trial_.data());
    return d.positive_definite_at(d.trial_.data(), s);
  }
};

/// The same verdicts (up to rounding) as Schur complements on the unpinned agents U: S passes at shift s iff
/// I - C B_UU is positive definite, B = (L + (C - s) I)^{-1} loaded once per search (load_inverse); consecutive
/// candidates share the leading rows of the |U| x |U| LDL^T (factor_unpinned). Needs C > the shift. The rate
/// search loads B at the incumbent's shift s0 only: a candidate that fails there fails at every higher shift, and
/// one that passes is tested at a higher current shift by the N x N LDL^T. The chosen set is certified afterwards.
struct Decider::Impl::SchurTests {
  Impl& d;
  double s0 = 0.0;
  static constexpr bool needs_certificate = true;
  static constexpr bool schur = true;
  bool usable() const noexcept { return d.shift_ < d.model_->decision().pinning_gain; }
  bool begin_cardinality() noexcept { return d.load_inverse(d.shift_); }
  bool feasible(std::uint32_t ranks) noexcept {
    const int mu = d.unpinned_of_ranks(ranks, d.list_u_.data());
    if (d.factor_unpinned(d.list_u_.data(), mu) != mu) return false;
    d.rank_mask(ranks, d.trial_.data());
    return true;
  }
  bool begin_rate(double s) noexcept {
    s0 = s;
    return s < d.model_->decision().pinning_gain && d.load_inverse(s);
  }
  bool passes(std::uint32_t ranks, double s) noexcept {
    const int mu = d.unpinned_of_ranks(ranks, d.list_u_.data());
    if (d.factor_unpinned(d.list_u_.data(), mu) != mu) return false;
    d.rank_mask(ranks, d.trial_.data());
    return !(s > s0) || d.positive_definite_at(d.trial_.data(), s);
  }
};

/// Certified decoding from out.mask = the thresholded set: the add and drop passes (N x N LDL^T tests; past
/// kSchurAddDropAgents agents with SchurTests, on K of the thresholded set, or Schur complements where that is
/// refused), then the score-guided searches with `tests` as the feasibility oracle:
///  - cardinality search: one pin fewer than the add/drop result, then fewer still while a set is found (never
///    below the proven lower bound, so a set of that size ends it: it is optimal); at each cardinality the subsets
///    of the top-ranked agents by rank sum, at most search_budget tests in all;
///  - rate search at the settled cardinality: up to rate_candidates other sets, a candidate winning when
///    L + C Psi - lambda_best I is positive definite (lambda_best + 1e-12 relative), then a drop pass.
/// False when the oracle cannot be used or (Tests::needs_certificate) the chosen set fails the N x N certificate:
/// the caller then reruns with FullTests. Also true, with out.certified false, when even all agents miss rho*.
template <class Tests>
bool Decider::Impl::decode_certified(Decision& out, Tests& tests) {
  if (!tests.usable()) return false;
  std::uint8_t* mask = out.mask.data();
  int count = 0;
  bool searched = false;  // a set chosen by the oracle
  if constexpr (Tests::schur) {
    if (n_ > kSchurAddDropAgents) {
      if (!add_drop_k(out, count)) {
        threshold_mask(out.scores.data(), mask);
        if (!add_drop_schur(out, count)) return false;
      }
      searched = true;
    } else if (!add_drop(out, count)) {
      return false;  // all agents miss rho*: the reference path says so
    }
  } else if (!add_drop(out, count)) {
    return true;  // all agents miss rho*: never certified
  }
  if (*options_.search_budget > 0 || *options_.rate_candidates > 0 || options_.exchange_pairs > 0 ||
      options_.rate_swaps > 0) {
    const auto hits = [this](std::uint32_t ranks) {  // a pin in every component
      for (int q = 0; q < n_comp_; ++q)
        if (!comp_fixed_[q] && (ranks & comp_ranks_[q]) == 0) return false;
      return true;
    };
    long long budget = *options_.search_budget;
    if (budget > 0 && count > component_bound()) {
      if (!tests.begin_cardinality()) return false;
      const int lower = std::max(component_bound(), eigenvalues_below(lap_.data(), n_, shift_, chol_.data()));
      const int top = n_ > search_ranks_ ? count - 1 : std::min(count - 1, search_ranks_);
      for (int cc = top; cc >= lower && budget > 0; --cc) {
        bool found = false;
        set_window(cc);
        for (const std::uint32_t ranks : subsets_[cc - rank_base_]) {
          if (budget <= 0) break;
          if (!hits(ranks)) continue;
          --budget;
          if (tests.feasible(ranks)) {
            found = true;
            break;
          }
        }
        if (!found) break;
        for (int i = 0; i < n_; ++i) mask[i] = trial_[i];
        count = cc;
        out.repaired = true;
        searched = true;
      }
    }
    int lower = component_bound();  // with the Weyl count once an exchange search needs it
    if constexpr (Tests::schur) {
      if (options_.exchange_pairs > 0 && n_ > kSchurAddDropAgents && count > component_bound()) {
        lower = std::max(lower, eigenvalues_below(lap_.data(), n_, shift_, chol_.data()));
        if (exchange_search(mask, count, lower)) {
          out.repaired = true;
          searched = true;
        }
      }
    }
    const bool swaps = Tests::schur && options_.rate_swaps > 0 && n_ > kSchurAddDropAgents;
    if ((*options_.rate_candidates > 0 || swaps) && count < n_) {
      // From K at mu* (the exchange search's last inverse, positive definite) when it is current.
      const bool from_k0 = k0_of(mask);
      if (from_k0) dk::iteration_start(n_, vec_u_.data());
      lambda_ = from_k0 ? lambda_by_k(mask, shift_, 0, nullptr, nullptr) : std::numeric_limits<double>::quiet_NaN();
      if (!std::isfinite(lambda_)) lambda_ = lambda_min_from(mask, shift_, false);
      have_lambda_ = true;
      lambda_certified_ = false;
      for (int i = 0; i < n_; ++i) best_[i] = mask[i];
      bool changed = false;
      set_window(count);
      if (*options_.rate_candidates > 0 && count - rank_base_ <= search_ranks_) {
        // The incumbent's window bits; `outside`: it is no candidate (an agent past the window pinned, or one below
        // it not pinned).
        std::uint32_t own = 0;
        bool outside = false;
        for (int r = 0; r < n_; ++r) {
          const bool pinned = mask[order_[r]] != 0;
          if (r < rank_base_) outside = outside || !pinned;
          else if (r < rank_base_ + search_ranks_) own |= pinned ? 1u << (r - rank_base_) : 0u;
          else outside = outside || pinned;
        }
        if (!tests.begin_rate(lambda_ + 1e-12 * std::max(1.0, lambda_))) return false;
        int tested = 0;
        for (const std::uint32_t ranks : subsets_[count - rank_base_]) {
          if (tested >= *options_.rate_candidates) break;
          if ((ranks == own && !outside) || !hits(ranks)) continue;
          ++tested;
          const double s = lambda_ + 1e-12 * std::max(1.0, lambda_);
          if (!tests.passes(ranks, s)) continue;
          const double lam = lambda_min_from(trial_.data(), s, false);
          if (lam > lambda_) {
            lambda_ = lam;
            for (int i = 0; i < n_; ++i) best_[i] = trial_[i];
            changed = true;
          }
        }
      }
      if (changed) {
        for (int i = 0; i < n_; ++i) mask[i] = best_[i];
        out.repaired = true;
        searched = true;
        if (drop_pass(mask, count)) have_lambda_ = false;  // a smaller set: lambda recomputed in finish()
      }
      if (swaps && have_lambda_ && std::isfinite(lambda_) && swap_search(mask)) {
        out.repaired = true;
        searched = true;
        // A larger lambda_min leaves slack at mu*: drops and exchanges again, else the drop pass.
        bool smaller = false;
        if (count > lower)
          smaller = options_.exchange_pairs > 0 ? exchange_search(mask, count, lower) : drop_pass(mask, count);
        if (smaller) have_lambda_ = false;  // lambda recomputed in finish()
      }
    }
  }
  // The certificate of a set the oracle chose: the N x N LDL^T test of L + C Psi - mu* I (the add/drop set has had
  // it). When the rate search left an uncertified lambda_min of this set, its bracket test (finish()) is done here
  // instead: L + C Psi - (lambda - tol) I positive definite with lambda - tol >= mu* is the certificate as well.
  if (Tests::needs_certificate && searched) {
    if (options_.compute_rate && have_lambda_ && !lambda_certified_ && certify_lambda(mask)) {
      out.feasible = true;
    } else {
      out.feasible = feasible(mask);
      if (!out.feasible) return false;
    }
  }
  out.certified = true;
  return true;
}

void Decider::Impl::decode(const float* scores, Decision& out) {
  for (int i = 0; i < n_; ++i) out.scores[i] = scores[i];
  // Agents by descending score (ties: lower id first); insertion sort, N is small.
  for (int i = 0; i < n_; ++i) {
    int j = i;
    while (j > 0 && scores[order_[j - 1]] < scores[i]) {
      order_[j] = order_[j - 1];
      --j;
    }
    order_[j] = i;
  }
  std::uint8_t* mask = out.mask.data();
  threshold_mask(scores, mask);
  out.repaired = false;
  out.certified = false;
  have_lambda_ = false;
  if (options_.decoding != Decoding::raw) find_components();  // component_bound() for the add and drop passes
  if (options_.decoding == Decoding::certified && options_.schur_tests) {
    SchurTests tests{*this};
    if (decode_certified(out, tests)) return;
    // The fast tests could not be used or their result failed the final certificate: the reference decoder.
    threshold_mask(scores, mask);
    out.repaired = false;
    have_lambda_ = false;
  }
  if (options_.decoding == Decoding::raw) {
    out.feasible = feasible(mask);
    return;
  }
  if (options_.decoding == Decoding::guided_exact) {
    decode_exact(out);
    return;
  }
  FullTests tests{*this};
  decode_certified(out, tests);
}

/// The add and drop passes of certified decoding, every verdict an N x N LDL^T test: pins the unpinned agents in
/// score order until rho* holds, then drop_pass(). Sets of fewer pins than component_bound() fail without a test
/// (the bound is proven), so the add pass pins up to it untested. Starts from out.mask (the thresholded set) and
/// sets out.feasible; `count` returns the number of pins. False when even all agents miss rho*.
bool Decider::Impl::add_drop(Decision& out, int& count) noexcept {
  std::uint8_t* mask = out.mask.data();
  count = 0;
  for (int i = 0; i < n_; ++i) count += mask[i];
  out.feasible = count >= component_bound() && feasible(mask);
  for (int r = 0; r < n_ && !out.feasible; ++r) {
    const int a = order_[r];
    if (mask[a]) continue;
    mask[a] = 1;
    ++count;
    out.repaired = true;
    out.feasible = count >= component_bound() && feasible(mask);
  }
  if (!out.feasible) return false;
  if (drop_pass(mask, count)) out.repaired = true;
  return true;
}

/// The add and drop passes of add_drop() as Schur complements on the unpinned agents U (the tests of SchurTests):
/// U in ascending score, pinning the top-scored unpinned agents removes U's trailing agents, so one LDL^T of
/// I - C B_UU settles the add pass (the leading blocks with positive pivots are the feasible sets); each drop
/// appends an agent to U, one row of the factor (O(|U|^2)) instead of an N x N LDL^T. Same verdicts up to rounding;
/// the caller certifies the result with the N x N test. False when B cannot be formed (C <= mu*, or rounding).
bool Decider::Impl::add_drop_schur(Decision& out, int& count) noexcept {
  if (!load_inverse(shift_)) return false;
  std::uint8_t* mask = out.mask.data();
  int* u = list_u_.data();
  int m = 0;
  count = 0;
  for (int r = n_ - 1; r >= 0; --r) {
    if (mask[order_[r]]) ++count;
    else u[m++] = order_[r];
  }
  // Feasible iff the first m - j pivots are positive after pinning the top j of U (and count + j >= the bound).
  const int p = factor_unpinned(u, m);
  const int keep = std::max(0, std::min(p, m - std::max(0, component_bound() - count)));
  for (int k = keep; k < m; ++k) mask[u[k]] = 1;
  if (keep < m) out.repaired = true;
  count += m - keep;
  m = keep;
  // Drop pass: pinned agents in ascending score, while above the bound; a drop is U + {a} with a positive pivot.
  for (int r = n_ - 1; r >= 0 && count > component_bound(); --r) {
    const int a = order_[r];
    if (!mask[a]) continue;
    u[m] = a;
    if (factor_unpinned(u, m + 1) == m + 1) {
      mask[a] = 0;
      ++m;
      --count;
      out.repaired = true;
    }
  }
  return true;
}

/// The add and drop passes of add_drop() on K = (L + C Psi_S - mu* I)^{-1} of the thresholded set S, one sweep
/// that also counts A = L + C Psi_S - mu* I's negative eigenvalues (its pivots' inertia), then a rank-one update per
/// move (rank_one_inverse). By inertia additivity (Haynsworth) on the bordered matrix, pinning x removes one
/// negative eigenvalue iff K_xx < -1/C and none otherwise, and dropping a pin from a positive definite A keeps it so
/// iff 1/C - K_aa > 0: the add pass pins in score order until no negative eigenvalue is left, the drop pass takes the
/// pins in ascending score while above component_bound(). Same verdicts as add_drop_schur() up to rounding, and K
/// at mu* of the result is left for the exchange search (k0_of). False when the sweep or an update is refused
/// (a pivot or a denominator at rounding level): the caller takes add_drop_schur().
bool Decider::Impl::add_drop_k(Decision& out, int& count) noexcept {
  std::uint8_t* mask = out.mask.data();
  const double ic = 1.0 / model_->decision().pinning_gain;
  double* k = kinv_.data();
  count = 0;
  for (int i = 0; i < n_; ++i) count += mask[i];
  int negatives = mask_inverse_inertia(mask, shift_, n_);
  if (negatives < 0) return false;
  bool repaired = false;
  for (int r = 0; r < n_ && negatives > 0; ++r) {
    const int x = order_[r];
    if (mask[x]) continue;
    const double den = -ic - k[static_cast<std::size_t>(x) * n_ + x];
    if (den > 0.0) --negatives;
    if (!rank_one_inverse(k, x, den)) return false;
    mask[x] = 1;
    ++count;
    repaired = true;
  }
  if (negatives > 0) return false;  // even all agents miss rho* within rounding: the tests decide
  for (int r = n_ - 1; r >= 0 && count > component_bound(); --r) {
    const int a = order_[r];
    if (!mask[a]) continue;
    const double den = ic - k[static_cast<std::size_t>(a) * n_ + a];
    if (!(den > 0.0)) continue;
    if (!rank_one_inverse(k, a, den)) return false;
    mask[a] = 0;
    --count;
    repaired = true;
  }
  out.repaired = out.repaired || repaired;
  k0_is(mask);
  return true;
}

/// U (unpinned, list_u_, m agents) and P (pinned, xp_, np agents) of `mask`, both in ascending score.
void Decider::Impl::split_by_score(const std::uint8_t* mask, int& m, int& np) noexcept {
  int* u = list_u_.data();
  m = 0;
  np = 0;
  for (int r = n_ - 1; r >= 0; --r) {
    if (mask[order_[r]]) xp_[np++] = order_[r];
    else u[m++] = order_[r];
  }
}

/// Exchange moves on a feasible set S (mask, `count` pins): a pin dropped, or two pins a, b dropped and an unpinned
/// agent x pinned, while the result is feasible and above `lower`. K = (L + C Psi_S - mu* I)^{-1} (positive definite:
/// S feasible), A = K^{-1}: the one kept by add_drop_k() or the swap search when it is S's (k0_of), else swept
/// (mask_inverse), and after each move updated by one or three rank-one steps (rank_one_inverse). By inertia
/// additivity (Haynsworth), A - C V V^T has as many negative eigenvalues as Z = 1/C I - V^T K V: with V = e_a, S - a
/// is feasible iff 1/C - K_aa > 0; with V = [e_a e_b] and det Z < 0 (one negative eigenvalue) S - a - b misses mu* by
/// one eigenvalue, and pinning x repairs it iff 1/C + K'_xx < 0, K' = (A - C V V^T)^{-1} = K + K V Z^{-1} V^T K
/// (Woodbury), so K'_xx = K_xx + k_x^T Z^{-1} k_x with k_x = (K_xa, K_xb): every x at once, O(N - |S|) per pair.
/// Pairs in ascending score of a then b, at most options_.exchange_pairs examined; x is the one with the most negative
/// K'_xx. Verdicts up to rounding: the caller certifies the result. True when S changed.
bool Decider::Impl::exchange_search(std::uint8_t* mask, int& count, int lower) noexcept {
  const int n = n_;
  const double ic = 1.0 / model_->decision().pinning_gain;
  const int* u = list_u_.data();
  const double* k_inv = kinv_.data();
  double* kd = xgd_.data();
  double* kw = xw_.data();
  long long budget = options_.exchange_pairs;
  bool changed = false;
  while (count > lower && budget > 0) {
    // K of S: kept (add_drop_k, the swap search, the last move's updates) or swept.
    if (!k0_of(mask)) {
      if (!mask_inverse(mask, shift_, 0)) break;  // S fails within rounding: left to the certificate
      k0_is(mask);
    }
    int m = 0, np = 0;
    split_by_score(mask, m, np);
    // K_xx over U and K_xa (row i: pinned agent i, over U), contiguous for the pair loop.
    for (int k = 0; k < m; ++k) kd[k] = k_inv[static_cast<std::size_t>(u[k]) * n + u[k]];
    for (int i = 0; i < np; ++i) {
      const double* ka = k_inv + static_cast<std::size_t>(xp_[i]) * n;
      for (int k = 0; k < m; ++k) kw[i * m + k] = ka[u[k]];
    }
    bool moved = false;
    for (int i = 0; i < np && !moved; ++i) {
      const int a = xp_[i];
      const double den = ic - k_inv[static_cast<std::size_t>(a) * n + a];
      if (den > 0.0) {  // a single drop
        mask[a] = 0;
        --count;
        moved = true;
        k0_valid_ = false;
        if (rank_one_inverse(kinv_.data(), a, den)) k0_is(mask);
      }
    }
    for (int i = 0; i < np && !moved && budget > 0 && count - 1 >= lower; ++i) {
      const int a = xp_[i];
      const double* ka = k_inv + static_cast<std::size_t>(a) * n;
      const double zaa = ic - ka[a];
      const double* wa = kw + i * m;
      for (int j = i + 1; j < np && !moved && budget > 0; ++j) {
        --budget;
        const double kab = ka[xp_[j]];
        const double zbb = ic - k_inv[static_cast<std::size_t>(xp_[j]) * n + xp_[j]];
        const double det = zaa * zbb - kab * kab;
        if (!(det < 0.0)) continue;  // two negative eigenvalues (or singular): no single pin repairs it
        const double inv = 1.0 / det;
        const double* wb = kw + j * m;
        const int pick = kern_.exchange_pick(kd, wa, wb, m, zaa, zbb, kab, inv, -ic, xh_.data());
        if (pick >= 0) {
          const int b = xp_[j], x = u[pick];
          mask[a] = 0;
          mask[b] = 0;
          mask[x] = 1;
          --count;
          moved = true;
          // K of S - a - b + x by three rank-one steps (kd, kw, ka are rebuilt from kinv_ after the move).
          double* kk = kinv_.data();
          k0_valid_ = false;
          if (rank_one_inverse(kk, a, zaa) && rank_one_inverse(kk, b, ic - kk[static_cast<std::size_t>(b) * n + b]) &&
              rank_one_inverse(kk, x, -ic - kk[static_cast<std::size_t>(x) * n + x]))
            k0_is(mask);
        }
      }
    }
    if (!moved) break;
    changed = true;
  }
  return changed;
}

/// Swap moves for the rate at a fixed cardinality: S (mask) with lambda_min lambda_ (uncertified), at the shift
/// s = lambda_ (1 + kSwapShift) where S itself fails, so A = L + C Psi_S - s I has one negative eigenvalue when
/// lambda_min is simple; K = A^{-1} (mask_inverse). S - a + x is A + C (e_x e_x^T - e_a e_a^T); with Q the 2 x 2
/// [[-1/C - K_xx, -K_xa], [-K_xa, 1/C - K_aa]], by inertia additivity (Haynsworth) it has as many negative
/// eigenvalues as Q, so it passes at s (lambda_min > s) iff Q is positive definite: 1/C - K_aa > 0 and
/// K'_xx = K_xx + K_xa^2 / (1/C - K_aa) < -1/C, K' = (A - C e_a e_a^T)^{-1} (Sherman-Morrison). Every swap of the
/// set at once, O(|S| (N - |S|)) after the O(N^3 / 2) inverse. The swap with the most negative K'_xx (pinned agents
/// in ascending score, then unpinned, first of ties) is made and lambda_ recomputed by inverse iteration from s with
/// the swapped set's inverse as K and two rank-one terms (lambda_by_k), at most options_.rate_swaps times, and not
/// after a swap that gained less than options_.swap_min_gain (relative). K at mu* of S, when current, is carried
/// through the swaps by rank-one updates (kmu_) for the exchange search that follows. True when S changed.
bool Decider::Impl::swap_search(std::uint8_t* mask) noexcept {
  const int n = n_;
  const double c = model_->decision().pinning_gain;
  int* u = list_u_.data();
  // K at mu* of the set (the exchange search's), kept in kmu_ through the swaps by rank-one updates: the exchange
  // search that follows starts from it instead of a sweep.
  bool mu_current = options_.exchange_pairs > 0 && k0_of(mask);
  if (mu_current) std::swap(kinv_, kmu_);
  k0_valid_ = false;
  const double* k_inv = kinv_.data();
  bool changed = false;
  for (int step = 0; step < options_.rate_swaps; ++step) {
    const double s = lambda_ + kSwapShift * std::max(1.0, lambda_);
    if (!mask_inverse(mask, s, 1)) break;
    int m = 0, np = 0;
    split_by_score(mask, m, np);
    int pa = -1, px = -1;
    double kmin = -1.0 / c;
    for (int i = 0; i < np; ++i) {
      const double* ka = k_inv + static_cast<std::size_t>(xp_[i]) * n;
      const double den = 1.0 / c - ka[xp_[i]];
      if (!(den > 0.0)) continue;
      const double inv = 1.0 / den;
      for (int k = 0; k < m; ++k) {
        const int x = u[k];
        const double kx = k_inv[static_cast<std::size_t>(x) * n + x] + ka[x] * ka[x] * inv;
        if (kx < kmin) kmin = kx, pa = i, px = k;
      }
    }
    if (pa < 0) break;
    for (int i = 0; i < n; ++i) trial_[i] = mask[i];
    trial_[xp_[pa]] = 0;
    trial_[u[px]] = 1;
    // lambda_min of S - a + x from (A - C e_a e_a^T + C e_x e_x^T - s I)^{-1} = K + k_a k_a^T / d_a + g g^T / d_x
    // (Sherman-Morrison twice): k_a = K e_a, d_a = 1/C - K_aa, g = k_x + k_a K_ax / d_a, d_x = -1/C - kmin; the
    // iteration starts from S's eigenvector (vec_u_).
    const int a = xp_[pa], x = u[px];
    double* pv = pvec_.data();
    const double* ka = k_inv + static_cast<std::size_t>(a) * n;
    const double* kx = k_inv + static_cast<std::size_t>(x) * n;
    const double da = 1.0 / c - ka[a];
    const double f = ka[x] / da;
    for (int i = 0; i < n; ++i) pv[i] = ka[i], pv[n + i] = kx[i] + ka[i] * f;
    const double dens[2] = {da, -1.0 / c - kmin};
    double lam = lambda_by_k(trial_.data(), s, 2, pv, dens);
    if (!std::isfinite(lam)) lam = lambda_min_from(trial_.data(), s, false);
    if (!(lam > lambda_)) break;  // rounding: the verdict did not hold
    const bool small = lam < lambda_ * (1.0 + options_.swap_min_gain);
    lambda_ = lam;
    for (int i = 0; i < n; ++i) mask[i] = trial_[i];
    changed = true;
    if (mu_current) {
      double* km = kmu_.data();
      mu_current = rank_one_inverse(km, a, 1.0 / c - km[static_cast<std::size_t>(a) * n + a]) &&
                   rank_one_inverse(km, x, -1.0 / c - km[static_cast<std::size_t>(x) * n + x]);
    }
    if (small) break;
  }
  if (changed && mu_current) {
    std::swap(kinv_, kmu_);
    k0_is(mask);
  }
  return changed;
}

/// lambda_min of S (mask) by inverse iteration with the operator (L + C Psi_S - shift I)^{-1} = K + sum_t p_t p_t^T /
/// den_t, K = kinv_ and `terms` (0-2) rank-one terms (p: terms x N, den: terms), one N x N product per step and no
/// factorisation, from u = vec_u_ (unit length). L + C Psi_S - shift I must be positive definite (lambda_min >
/// shift). Steps end at the residual of lambda_min_from (1e-6 max(1, rq)); the value returned is the Rayleigh
/// quotient u^T (L + C Psi_S) u of the last iterate (>= lambda_min, within ~r^2 / gap of it, whatever the rounding of
/// the operator). NaN after 40 steps (slow convergence: lambda_min far above the shift next to the second eigenvalue).
double Decider::Impl::lambda_by_k(const std::uint8_t* mask, double shift, int terms, const double* p,
                                  const double* den) noexcept {
  const int n = n_;
  const double c = model_->decision().pinning_gain;
  const double* k_inv = kinv_.data();
  double* u = vec_u_.data();
  double* w = vec_w_.data();
  for (int it = 0; it < 40; ++it) {
    for (int i = 0; i < n; ++i) w[i] = 0.0;
    kern_.add_sym_times(k_inv, n, u, w);
    for (int t = 0; t < terms; ++t) {
      const double* pt = p + static_cast<std::size_t>(t) * n;
      double z = 0.0;
      for (int j = 0; j < n; ++j) z += pt[j] * u[j];
      z /= den[t];
      for (int i = 0; i < n; ++i) w[i] += z * pt[i];
    }
    double rq = 0.0, r = 0.0;
    if (!dk::iteration_step(n, shift, u, w, rq, r)) break;
    if (r <= 1e-6 * std::max(1.0, std::abs(rq))) {
      // u^T (L + C Psi_S) u (w is free now).
      for (int i = 0; i < n; ++i) w[i] = mask[i] ? c * u[i] : 0.0;
      kern_.add_sym_times(lap_.data(), n, u, w);
      double q = 0.0;
      for (int i = 0; i < n; ++i) q += u[i] * w[i];
      return q;
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

bool Decider::Impl::mask_inverse(const std::uint8_t* mask, double shift, int negatives) noexcept {
  return mask_inverse_inertia(mask, shift, negatives) == negatives;
}

int Decider::Impl::mask_inverse_inertia(const std::uint8_t* mask, double shift, int max_negatives) noexcept {
  k0_valid_ = false;
  // K = (L + C Psi_S - shift I)^{-1}; returns its count of negative eigenvalues (-1 past max_negatives). A pivot at
  // rounding level (N eps times the largest diagonal entry) carries no sign: refused (-1).
  load_lapc(mask);
  double top = 1.0;
  for (int i = 0; i < n_; ++i) top = std::max(top, std::abs(lapc_[static_cast<std::size_t>(i) * n_ + i] - shift));
  const double floor = 4.0 * n_ * std::numeric_limits<double>::epsilon() * top;
  double* k = kinv_.data();
  return (n_ == 30 ? kern_.sweep30 : kern_.sweep)(lapc_.data(), n_, shift, k, inv_work_.data(), max_negatives, floor);
}

bool Decider::Impl::rank_one_inverse(double* k, int j, double den) noexcept {
  // den = 1/C - K_jj for a pin removed, -1/C - K_jj for one added (detail::rank_one_inverse). Refused (k unchanged)
  // when den is within 1e-6 of the terms it is the difference of: the update would carry more than ~1e-10 relative
  // rounding.
  const double kjj = k[static_cast<std::size_t>(j) * n_ + j];
  if (!(std::abs(den) > 1e-6 * (1.0 / model_->decision().pinning_gain + std::abs(kjj)))) return false;
  (n_ == 30 ? kern_.rank_one30 : kern_.rank_one)(k, n_, j, den, inv_work_.data());
  return true;
}

void Decider::Impl::load_lapc(const std::uint8_t* mask) noexcept {
  // The lower triangle of L + C Psi_S; mask nullptr: every agent pinned (L + C I).
  const double c = model_->decision().pinning_gain;
  for (int i = 0; i < n_; ++i) {
    const std::size_t row = static_cast<std::size_t>(i) * n_;
    std::copy_n(lap_.data() + row, i + 1, lapc_.data() + row);
    if (mask == nullptr || mask[i]) lapc_[row + i] += c;
  }
}

bool Decider::Impl::load_inverse(double shift) noexcept {
  fac_len_ = 0;
  fac_fail_ = false;
  const int k = shift == shift_ ? 0 : 1;
  double* slot = k == 0 ? binv_.data() : binv2_.data();
  bcur_ = slot;
  inv_shift_ = shift;
  if (inv_loaded_[k] && shift == inv_at_[k]) return inv_ok_[k];
  inv_at_[k] = shift;
  inv_loaded_[k] = true;
  inv_ok_[k] = load_inverse_at(shift, slot);
  return inv_ok_[k];
}

bool Decider::Impl::load_inverse_at(double shift, double* out) noexcept {
  load_lapc(nullptr);
  if (n_ == 10) return dk::inverse_spd<10>(lapc_.data(), n_, shift, out, inv_work_.data());
  if (n_ == 30) return dk::inverse_spd<30>(lapc_.data(), n_, shift, out, inv_work_.data());
  return dk::inverse_spd<0>(lapc_.data(), n_, shift, out, inv_work_.data());
}

int Decider::Impl::factor_unpinned(const int* d, int m) noexcept {
  // G = I - C B_UU, U = d[0..m): left-looking LDL^T, row k from rows < k (w_kj = L_kj D_j). The rows of the
  // previous call's leading agents that agree with d are kept.
  int p = 0;
  while (p < fac_len_ && p < m && fac_u_[p] == d[p]) ++p;
  // The previous call failed at row fac_len_ with agent fac_u_[fac_len_]: the same leading agents fail again.
  if (p == fac_len_ && p < m && fac_fail_ && fac_u_[p] == d[p]) return p;
  fac_fail_ = false;
  for (int k = p; k < m; ++k) {
    const double dk = factor_row(d, k);
    fac_u_[k] = d[k];
    if (!(dk > 0.0)) {
      fac_len_ = k;
      fac_fail_ = true;
      return k;
    }
    spiv_[k] = 1.0 / dk;
  }
  fac_len_ = m;
  return m;
}

double Decider::Impl::factor_row(const int* d, int k) noexcept {
  // Row k of the left-looking LDL^T of G = I - C B_UU, U = d[0..k], from rows < k (w_kj = L_kj D_j): stores L_kj
  // and w_kj, returns the pivot D_k (the caller stores its inverse).
  const int n = n_;
  const double c = model_->decision().pinning_gain;
  const double* brow = bcur_ + static_cast<std::size_t>(d[k]) * n;
  double* lf = sfac_.data();
  const double* piv = spiv_.data();
  double* lk = lf + static_cast<std::size_t>(k) * n;
  double* wk = swk_.data() + static_cast<std::size_t>(k) * n;
  double dk = 1.0 - c * brow[d[k]];
  for (int j = 0; j < k; ++j) {
    const double* lj = lf + static_cast<std::size_t>(j) * n;
    double w = -c * brow[d[j]];
    for (int t = 0; t < j; ++t) w -= wk[t] * lj[t];
    wk[j] = w;
    lk[j] = w * piv[j];
    dk -= w * lk[j];
  }
  return dk;
}

int Decider::Impl::unpinned_of_ranks(std::uint32_t ranks, int* d) const noexcept {
  // Lowest score first: the agents that stay unpinned across the candidates lead, so their LDL^T rows are shared.
  int m = 0;
  for (int r = n_ - 1; r >= rank_base_; --r)
    if (r >= rank_base_ + search_ranks_ || !((ranks >> (r - rank_base_)) & 1u)) d[m++] = order_[r];
  return m;
}

void Decider::Impl::decode_exact(Decision& out) {
  std::uint8_t* mask = out.mask.data();
  // Incumbent: the add/drop set (a feasible one bounds k* from above; the solver re-checks it, never trusts it).
  int count = 0;
  add_drop(out, count);
  hint_.priority.assign(order_.begin(), order_.end());
  hint_.incumbent.clear();
  if (out.feasible)
    for (int i = 0; i < n_; ++i)
      if (mask[i]) hint_.incumbent.push_back(i);
  for (int i = 0; i < n_; ++i) trial_[i] = mask[i];
  graph_ = empty_graph_;  // same sizes: no allocation
  for (int i = 0; i < n_; ++i)
    for (int j = i + 1; j < n_; ++j)
      if (lap_[static_cast<std::size_t>(i) * n_ + j] != 0.0) graph_.add_edge(i, j);
  const pinning::PinningResult r = exact_.solve(graph_, hint_);
  for (int i = 0; i < n_; ++i) mask[i] = 0;
  for (const int a : r.pinning) mask[a] = 1;
  // The library's own certificate of the returned set (the solver's verdict is not taken on trust).
  out.feasible = feasible(mask);
  out.certified = out.feasible;
  for (int i = 0; i < n_; ++i) out.repaired = out.repaired || trial_[i] != mask[i];
  lambda_ = r.lambda_min;
  have_lambda_ = true;
  lambda_certified_ = true;
}

bool Decider::Impl::certify_lambda(const std::uint8_t* mask) noexcept {
  // lambda_ is a Rayleigh quotient of this set (>= its lambda_min): the bracket test proves lambda_min in
  // (lambda_ - tol, lambda_]; a pass at a shift >= mu* also proves feasibility.
  const double tol = 1e-11 * std::max(1.0, std::abs(lambda_));
  lambda_certified_ = std::isfinite(lambda_) && lambda_ - tol >= shift_ && positive_definite_at(mask, lambda_ - tol);
  return lambda_certified_;
}

void Decider::Impl::finish(Decision& out) {
  out.pinning.clear();
  for (int i = 0; i < n_; ++i)
    if (out.mask[i]) out.pinning.push_back(i);
  if (!options_.compute_rate) {
    out.rate = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  double lam = lambda_;
  if (have_lambda_ && !lambda_certified_ && !certify_lambda(out.mask.data())) have_lambda_ = false;
  // A set that misses rho* (raw decoding): L + C Psi is positive semidefinite (lambda_min = 0 when a component has
  // no pin), so the inverse iteration starts below 0, at -1e-3 max(1, C) (positive definite).
  if (!have_lambda_)
    lam = lambda_min_from(out.mask.data(),
                          out.feasible ? shift_ : -1e-3 * std::max(1.0, model_->decision().pinning_gain), true);
  out.rate = model_->decision().control_gain * lam;
}

void Decider::Impl::decide(const pinning::Graph& g, Decision& out) {
  const auto t0 = Clock::now();
  if (g.n_agents() != n_)
    throw InputError("the graph has N = " + std::to_string(g.n_agents()) + " agents, the model" +
                     (model_->source().empty() ? std::string() : " " + model_->source()) + " is for N = " +
                     std::to_string(n_));
  size_decision(out);
  pinning::vectorize_laplacian(g, input_.data());
  load_laplacian(input_.data());
  model_->forward(input_.data(), batch_out_.data(), scratch_.data());
  decode(batch_out_.data(), out);
  finish(out);
  out.elapsed_s = seconds_since(t0);
}

const Decision& Decider::Impl::decide(const pinning::Graph& g) {
  decide(g, decision_);
  return decision_;
}

const Decision& Decider::Impl::decide(std::span<const float> v) {
  const auto t0 = Clock::now();
  if (v.size() != static_cast<std::size_t>(d_))
    throw InputError("the Laplacian vector has " + std::to_string(v.size()) + " values, the model" +
                     (model_->source().empty() ? std::string() : " " + model_->source()) + " expects " +
                     std::to_string(d_) + " (N(N+1)/2 for N = " + std::to_string(n_) + ")");
  check_vector(v.data());
  load_laplacian(v.data());
  model_->forward(v.data(), batch_out_.data(), scratch_.data());
  decode(batch_out_.data(), decision_);
  finish(decision_);
  decision_.elapsed_s = seconds_since(t0);
  return decision_;
}

const Decision& Decider::Impl::decide(std::span<const double> v) {
  if (v.size() != static_cast<std::size_t>(d_))
    throw InputError("the Laplacian vector has " + std::to_string(v.size()) + " values, the model expects " +
                     std::to_string(d_) + " (N(N+1)/2 for N = " + std::to_string(n_) + ")");
  for (int i = 0; i < d_; ++i) {
    if (!std::isfinite(v[i]) || static_cast<double>(static_cast<float>(v[i])) != v[i])
      throw InputError("Laplacian vector entry " + std::to_string(i) + " is " + std::to_string(v[i]) +
                       ", expected 0, -1 or a degree");
    input_[i] = static_cast<float>(v[i]);
  }
  return decide(std::span<const float>(input_.data(), input_.size()));
}

void Decider::Impl::decide_batch(const float* vectors, std::size_t count, std::span<Decision> out) {
  if (out.size() < count)
    throw std::invalid_argument("decide_batch: " + std::to_string(out.size()) + " decisions for " +
                                std::to_string(count) + " inputs");
  for (std::size_t start = 0; start < count; start += max_batch_) {
    const std::size_t m = std::min(max_batch_, count - start);
    const float* in = vectors + start * d_;
    for (std::size_t k = 0; k < m; ++k) check_vector(in + k * d_);
    const auto t0 = Clock::now();
    model_->forward_batch(in, m, batch_out_.data(), batch_scratch_.data());
    const double forward_share = seconds_since(t0) / static_cast<double>(m);
    for (std::size_t k = 0; k < m; ++k) {
      const auto t1 = Clock::now();
      Decision& d = out[start + k];
      size_decision(d);
      load_laplacian(in + k * d_);
      decode(batch_out_.data() + k * n_, d);
      finish(d);
      d.elapsed_s = forward_share + seconds_since(t1);
    }
  }
}

void Decider::Impl::decide_batch(std::span<const pinning::Graph> graphs, std::span<Decision> out) {
  if (out.size() < graphs.size())
    throw std::invalid_argument("decide_batch: " + std::to_string(out.size()) + " decisions for " +
                                std::to_string(graphs.size()) + " graphs");
  for (std::size_t start = 0; start < graphs.size(); start += max_batch_) {
    const std::size_t m = std::min(max_batch_, graphs.size() - start);
    for (std::size_t k = 0; k < m; ++k) {
      const pinning::Graph& g = graphs[start + k];
      if (g.n_agents() != n_)
        throw InputError("graph " + std::to_string(start + k) + " has N = " + std::to_string(g.n_agents()) +
                         " agents, the model is for N = " + std::to_string(n_));
      pinning::vectorize_laplacian(g, batch_in_.data() + k * d_);
    }
    decide_batch(batch_in_.data(), m, out.subspan(start, m));
  }
}

Decider::Decider(const Model& model, const DecideOptions& options, std::size_t max_batch)
    : impl_(std::make_unique<Impl>(model, options, max_batch)) {}
Decider::Decider(const Decider& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
Decider& Decider::operator=(const Decider& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
Decider::Decider(Decider&&) noexcept = default;
Decider& Decider::operator=(Decider&&) noexcept = default;
Decider::~Decider() = default;

const Model& Decider::model() const noexcept { return impl_->model(); }
const DecideOptions& Decider::options() const noexcept { return impl_->options(); }
void Decider::decide(const pinning::Graph& g, Decision& out) { impl_->decide(g, out); }
const Decision& Decider::decide(const pinning::Graph& g) { return impl_->decide(g); }
const Decision& Decider::decide(std::span<const double> v) { return impl_->decide(v); }
const Decision& Decider::decide(std::span<const float> v) { return impl_->decide(v); }
void Decider::decide_batch(const float* v, std::size_t count, std::span<Decision> out) {
  impl_->decide_batch(v, count, out);
}
void Decider::decide_batch(std::span<const pinning::Graph> graphs, std::span<Decision> out) {
  impl_->decide_batch(graphs, out);
}

Decision decide(const Model& model, const pinning::Graph& g, const DecideOptions& options) {
  Decider decider(model, options, 1);
  Decision d;
  decider.decide(g, d);
  return d;
}

}  // namespace pdma::infer
