// Pinning decisions from a Model: the forward pass, then certified (default) or raw decoding.
//
// Threading: a Model is immutable and shared freely; a Decider holds the per-call workspace (forward-pass scratch,
// the N x N Laplacian, the LDL^T and eigen-solver storage and the Decision it returns, behind a pointer) and is used
// by one thread at a time. Make one Decider per thread, or copy one (a copy owns a workspace of its own; they are
// cheap: a few KiB) — construction and copying allocate, decide() never does.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"

namespace pdma::infer {

enum class Decoding {
  certified,     ///< threshold, repair by score until rho* holds, drop by reverse score while it holds, then the
                 ///< score-guided, exchange and swap searches of DecideOptions (the default)
  raw,           ///< threshold only: for evaluation; may miss rho*
  guided_exact,  ///< the exact solver (pinning::ExactSolver) warm-started with the scores (branching priority) and
                 ///< the add/drop set (incumbent): the optimum of (33)-(34), identical to the unhinted solver's;
                 ///< any N <= 128 (run to proof). Allocates one PinSet per decision (inside
                 ///< pinning::ExactSolver::solve).
};

/// Agents up to which the rank-window searches (DecideOptions::search_budget, rate_candidates) run by default, and
/// past which the exchange and swap searches (exchange_pairs, rate_swaps) act.
inline constexpr int kNeighbourhoodSearchAgents = 16;

/// Settings of a Decider (validated in its constructor; std::invalid_argument names the field).
struct DecideOptions {
  Decoding decoding = Decoding::certified;
  /// Score threshold; < 0 means the model's own (0.5 unless the file says otherwise).
  float threshold = -1.0f;
  /// Also compute the rate Gc * lambda_min of the decided set (inverse iteration with a bracket certificate; a
  /// symmetric eigen-solve when that does not converge). The rate search computes lambda_min either way.
  bool compute_rate = true;
  /// Score-guided cardinality search after the add/drop pass: the most extra Cholesky checks spent on sets smaller
  /// than the add/drop result, one pin fewer first, then fewer while sets are found, never below the proven lower
  /// bound max(sum over components W of ceil(mu* |W| / C), number of Laplacian eigenvalues below mu*): a set of
  /// that size ends the search without a check (2 of 3 graphs of the n10 distribution). At each cardinality c the
  /// candidates, in order of rank sum, pin the top-scored agents and vary the rest over a window of 12 ranks: for
  /// N <= 12 the window is every agent (all subsets of size c); beyond, the top c - 6 ranks are pinned (at most
  /// N - 12) and the remaining pins chosen among the next 12 (0 disables it). Unset: 128 up to
  /// kNeighbourhoodSearchAgents agents, where it meets the certified targets on the n10 test set
  /// (cardinality-optimal >= 99%, rate ratio >= 0.99), and 0 beyond, where the exchange and swap searches find what
  /// the rank windows find and more in less time (models/README.md, N = 30). 0 and 0 give the fastest decision
  /// (docs/performance.md). Decider::options() reports the value in use.
  std::optional<int> search_budget;
  /// Rate search once the cardinality is settled: up to this many other sets of that cardinality, built from the
  /// top-scored agents in order of rank sum (the same window), are tested for a larger lambda_min (a Cholesky test of
  /// L + C Psi - lambda_best I each; an inverse iteration only when one wins); the fastest is kept (0 disables it).
  /// Raises the rate towards the optimum of (34). Unset: 12 up to kNeighbourhoodSearchAgents agents, 0 beyond.
  std::optional<int> rate_candidates;
  /// Exchange search past 16 agents, after the cardinality search: moves that drop one pin, or drop two and pin one
  /// other agent, keeping rho*, applied while one exists (never below the proven lower bound); the whole
  /// neighbourhood of a set is tested at once from K = (L + C Psi - mu* I)^{-1} (the inertia of a 1 x 1 or 2 x 2
  /// block per move; K updated by rank-one steps after a move), a few microseconds at N = 30. At most this many
  /// pairs are examined in all (0 disables it; ignored at N <= 16 and without schur_tests).
  int exchange_pairs = 1024;
  /// Swap search past 16 agents, after the rate search: up to this many swaps (one pin for another agent) that raise
  /// lambda_min by more than 1e-6 of it, each the best of all swaps of the set by the inertia of a 2 x 2 block of K
  /// just above the current lambda_min (one N x N inverse each), then the exchange search again (the drop pass when
  /// it is off); 0 disables it; ignored at N <= 16 and without schur_tests. Past 16 agents these two searches find
  /// what the rank-window searches above find and more: search_budget = rate_candidates = 0 is the faster setting
  /// there at nearly the same quality (models/README.md, N = 30), and their default.
  int rate_swaps = 4;
  /// The swap search also ends after a swap that raised lambda_min by less than this fraction of it (0: only at
  /// rate_swaps or at a local maximum). 0.005, chosen on the N = 30 tuning set (seed 3): cardinality-optimal 0.9767
  /// against 0.9772 with 0, at a lower p50 latency (models/README.md). Range [0, 1).
  double swap_min_gain = 0.005;
  /// Certified decoding: the tests of the cardinality and rate searches as Schur complements on the unpinned
  /// agents U (S passes at shift s iff I - C B_UU is positive definite, B = (L + (C - s) I)^{-1} computed once per
  /// graph and shift; a |U| x |U| LDL^T whose leading rows consecutive candidates share) instead of an N x N
  /// LDL^T each. The returned set is certified by the N x N LDL^T test either way (on failure the reference path
  /// reruns). false: every test N x N (the reference path; the same decisions, up to verdicts within rounding).
  bool schur_tests = true;
};

/// `options` with its unset fields given their defaults for N = n_agents (what Decider::options() reports).
DecideOptions resolved(DecideOptions options, int n_agents);

/// One decision. Vectors are sized at construction of the Decider; decide() only overwrites them.
struct Decision {
  pinning::PinSet pinning;       ///< sorted 0-based agent ids
  std::vector<std::uint8_t> mask;///< N entries, 1 = pinned
  std::vector<float> scores;     ///< N sigmoid scores from the network
  double rate = 0.0;             ///< Gc * lambda_min(L + C Psi) of `pinning` (1/s); NaN unless compute_rate
  bool feasible = false;         ///< rate >= rho*: a Cholesky check of L + C Psi - s I at s = mu*, or at s = a
                                 ///< certified lower bound of lambda_min that is >= mu*
  bool certified = false;        ///< certified decoding produced it and it is feasible
  bool repaired = false;         ///< certified decoding changed the thresholded set (added, dropped or searched)
  double elapsed_s = 0.0;        ///< wall time of the decision (forward pass + decoding + rate), seconds
};

/// A decision in the solvers' result form (cardinality, lambda_min = rate / Gc, feasible; optimal = false), for
/// reports that print the DNN's answer beside a solver's.
pinning::PinningResult as_pinning_result(const Decision& d, const pinning::RateParams& params);

class Decider {
 public:
  /// `model` must outlive the Decider. Allocates every buffer a decision needs (batches up to `max_batch`).
  explicit Decider(const Model& model, const DecideOptions& options = {}, std::size_t max_batch = 256);
  /// A copy owns a workspace of its own (same model, options and batch size): copies decide on different threads.
  Decider(const Decider& other);
  Decider& operator=(const Decider& other);
  Decider(Decider&&) noexcept;
  Decider& operator=(Decider&&) noexcept;
  ~Decider();

  /// The model decisions are made with.
  const Model& model() const noexcept;
  /// The validated settings, the unset ones filled with the values in use for the model's N.
  const DecideOptions& options() const noexcept;

  /// Decides for a graph; the reference stays valid until the next call. Throws pdma::InputError when the graph's
  /// N differs from the model's. No heap allocation (Decoding::guided_exact: one, see there).
  const Decision& decide(const pinning::Graph& g);
  /// Decides for a vectorised Laplacian (pinning::vectorize_laplacian layout, N(N+1)/2 values). Throws
  /// pdma::InputError on a wrong length or an entry that is not the Laplacian of a simple graph. No allocation.
  const Decision& decide(std::span<const double> laplacian_vector);
  const Decision& decide(std::span<const float> laplacian_vector);
  /// Into a caller's Decision (its vectors are resized once, then reused).
  void decide(const pinning::Graph& g, Decision& out);

  /// Batch: `count` vectorised Laplacians (row-major count x N(N+1)/2), forward passes by matrix products in chunks
  /// of max_batch; out.size() must be >= count. No allocation once `out`'s decisions are sized.
  void decide_batch(const float* laplacian_vectors, std::size_t count, std::span<Decision> out);
  void decide_batch(std::span<const pinning::Graph> graphs, std::span<Decision> out);

 private:
  class Impl;  // the workspace and the decoding steps (src/decide.cpp)
  std::unique_ptr<Impl> impl_;
};

/// One-off convenience (allocates a Decider): decide for g with `options`.
Decision decide(const Model& model, const pinning::Graph& g, const DecideOptions& options = {});

}  // namespace pdma::infer
