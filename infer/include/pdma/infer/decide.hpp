// Pinning decisions from a Model: the forward pass, then certified (default) or raw decoding.
//
// Threading: a Model is immutable and shared freely; a Decider holds the per-call workspace (forward-pass scratch,
// the N x N Laplacian, a pinning::RateEvaluator and the Decision it returns) and is used by one thread at a time.
// Make one Decider per thread (they are cheap: a few KiB) — construction allocates, decide() never does.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "pdma/infer/model.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::infer {

enum class Decoding {
  certified,  ///< threshold, repair by score until rho* holds, drop by reverse score while it holds (the default)
  raw,        ///< threshold only: for evaluation; may miss rho*
};

/// Settings of a Decider (validated in its constructor; std::invalid_argument names the field).
struct DecideOptions {
  Decoding decoding = Decoding::certified;
  /// Score threshold; < 0 means the model's own (0.5 unless the file says otherwise).
  float threshold = -1.0f;
  /// Also compute the rate Gc * lambda_min of the decided set (a symmetric eigen-solve, the costliest step).
  bool compute_rate = true;
  /// Score-guided search after the add/drop pass: the most extra Cholesky checks spent on trying smaller sets built
  /// from the top-scored agents (0 disables it).
  int search_budget = 0;
  /// Rate search after the cardinality is settled: up to this many other feasible sets of the same cardinality,
  /// built from the top-scored agents, are compared by lambda_min (one eigen-solve each) and the fastest is kept
  /// (0 disables it). Raises the rate towards the optimum of (34) at a latency cost.
  int rate_candidates = 0;
};

/// One decision. Vectors are sized at construction of the Decider; decide() only overwrites them.
struct Decision {
  pinning::PinSet pinning;       ///< sorted 0-based agent ids
  std::vector<std::uint8_t> mask;///< N entries, 1 = pinned
  std::vector<float> scores;     ///< N sigmoid scores from the network
  double rate = 0.0;             ///< Gc * lambda_min(L + C Psi) of `pinning` (1/s); NaN unless compute_rate
  bool feasible = false;         ///< rate >= rho* (Cholesky check of L + C Psi - mu* I)
  bool certified = false;        ///< certified decoding produced it and it is feasible
  bool repaired = false;         ///< certified decoding changed the thresholded set (added, dropped or searched)
  double elapsed_s = 0.0;        ///< wall time of the decision (forward pass + decoding + rate), seconds
};

class Decider {
 public:
  /// `model` must outlive the Decider. Allocates every buffer a decision needs (batches up to `max_batch`).
  explicit Decider(const Model& model, const DecideOptions& options = {}, std::size_t max_batch = 256);

  const Model& model() const noexcept { return *model_; }
  const DecideOptions& options() const noexcept { return options_; }

  /// Decides for a graph; the reference stays valid until the next call. Throws pdma::InputError when the graph's
  /// N differs from the model's. No heap allocation.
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
  void check_vector(const float* v) const;
  void load_laplacian(const float* v);
  void decode(const float* scores, Decision& out);
  void finish(Decision& out);
  void size_decision(Decision& d) const;
  bool feasible(const std::uint8_t* mask) noexcept;
  double lambda_min(const std::uint8_t* mask);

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
  pinning::RateEvaluator evaluator_; // lambda_min (eigen-solve) for the rate
  bool evaluator_loaded_ = false;
  std::vector<int> order_;           // agents by descending score
  std::vector<std::uint8_t> trial_;
  std::vector<int> combo_;
  std::vector<std::uint8_t> best_;
  double lambda_ = 0.0;   // lambda_min of the decided set when the rate search computed it
  bool have_lambda_ = false;
  Decision decision_;
};

/// One-off convenience (allocates a Decider): decide for g with `options`.
Decision decide(const Model& model, const pinning::Graph& g, const DecideOptions& options = {});

}  // namespace pdma::infer
