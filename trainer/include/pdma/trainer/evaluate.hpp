// Evaluation of a model on labelled samples: raw and certified decoding against the labels,
// per-cardinality breakdown, cardinality confusion, decision latency, batch throughput, and the exact solver's
// latency on the same graphs.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::trainer {

struct EvaluateOptions {
  infer::DecideOptions certified;   ///< decoding = certified is forced
  std::size_t max_samples = 0;      ///< 0 = all
  std::size_t latency_samples = 5000;  ///< graphs timed one decision at a time (0 = no timing)
  std::size_t solver_samples = 1000;   ///< graphs the exact solver is timed on (0 = none)
  std::size_t ga_samples = 20;         ///< graphs the GA is timed on for GA-labelled datasets (0 = none)
  /// Seconds each solver timing (exact, GA) may take: no solve starts once its solves so far took this long, so it
  /// ends after fewer graphs than solver_samples / ga_samples (at least one; 0 = no limit). Validated by evaluate().
  double solver_time_limit = 300.0;
  std::size_t batch = 256;          ///< batch size of the throughput measurement
  /// Label margins (LabelMargins): every set of the label's cardinality is tested, so only for N <= 12 and
  /// proven-optimal labels.
  bool label_margins = true;
};

/// Counts for one label cardinality.
struct CardinalityRow {
  std::size_t samples = 0, exact = 0, cardinality_optimal = 0, feasible = 0;
};

struct DecodingMetrics {
  std::size_t samples = 0;
  double exact_set = 0;             ///< share whose set equals the label
  double cardinality_optimal = 0;   ///< share feasible with the label's cardinality (or fewer)
  double feasible = 0;              ///< share meeting rho* (Cholesky)
  double repaired = 0;              ///< share changed by the certified decoder
  double rate_ratio_mean = 0;       ///< mean of rate(decided) / rate(label)
  double rate_ratio_min = 0;
  double rate_ratio_mean_card_optimal = 0;  ///< same, over the cardinality-optimal decisions only
  std::map<int, CardinalityRow> by_cardinality;            ///< label cardinality -> counts
  std::map<std::pair<int, int>, std::size_t> confusion;    ///< (label cardinality, decided cardinality) -> count
};

/// How far the label stands out among the sets of its own cardinality k*: the margin of a sample is
/// (lambda_label - lambda_second) / lambda_label, lambda_second the largest lambda_min of any other set of size k*
/// (feasible or not), resolved up to 3% (larger margins are reported as 0.03). A small margin means a near-tie the
/// network has to resolve from the Laplacian alone, which bounds the raw exact-set accuracy; exact ties
/// (margin <= 1e-12, decided by the lexicographic rule) count in the first bin.
struct MarginBin {
  double upper = 0;               ///< the bin holds margins in [previous upper, upper)
  std::size_t samples = 0, raw_exact = 0, certified_exact = 0;
};
struct LabelMargins {
  std::size_t samples = 0;        ///< samples analysed (0: not computed)
  std::vector<MarginBin> bins;    ///< upper edges 1e-3, 1e-2, 3e-2, inf
  double median = 0;              ///< median margin
  double exact_ties = 0;          ///< share of samples whose margin is <= 1e-12 (another set ties the label)
  double exact_ties_disconnected = 0;  ///< share of samples that are exact ties on a disconnected graph
  double mean_sets_within_1pct = 0;  ///< mean number of other size-k* sets within 1% of lambda_label
  double mean_feasible_sets = 0;     ///< mean number of feasible sets of size k* (the label included)
};

/// Cardinalities against a proven lower bound on k* (pinning::cardinality_lower_bound): what can be said without
/// the optimum, e.g. where the labels come from the GA or a budgeted exact search.
struct BoundComparison {
  std::size_t samples = 0;
  double bound_mean = 0;            ///< mean lower bound
  double label_mean = 0;            ///< mean label cardinality
  double certified_mean = 0;        ///< mean certified cardinality (feasible decisions)
  double label_at_bound = 0;        ///< share of labels whose cardinality equals the bound (proven minimal)
  double certified_at_bound = 0;    ///< share of certified decisions at the bound
};

/// Latency percentiles in seconds.
struct Latency {
  std::size_t samples = 0;
  double p50 = 0, p99 = 0, mean = 0;
};

struct EvaluationReport {
  int n_agents = 0;
  std::string model, dataset;
  /// Evaluated samples whose label is proven optimal (the dataset's `optimal` column). When it is every sample the
  /// metrics compare with the true optimum; otherwise they compare against the labeller ("reference" in to_json).
  std::size_t labels_proven = 0;
  /// The certified decoder's settings in use: EvaluateOptions::certified with its unset fields resolved for N
  /// (infer::resolved), and the score threshold in force (the model's when the options leave it unset).
  infer::DecideOptions decoder;
  DecodingMetrics raw, certified;
  LabelMargins margins;
  BoundComparison lower_bound;
  Latency forward;                    ///< the network alone
  Latency certified_decision;         ///< decide(graph): forward + certified decoding + rate
  Latency certified_decision_no_rate; ///< the same without the eigen-solve for the rate
  Latency raw_decision;               ///< forward + threshold + one Cholesky check + rate
  double batch_decisions_per_s = 0;   ///< decide_batch, certified, with rate
  /// pinning::ExactSolver::solve on the first solver_samples of the timed graphs: for N <= 24, or at any N when
  /// every evaluated label is proven optimal (an unbudgeted solve of an unproven graph may not end).
  Latency exact_solver;
  /// pinning::GaSolver::solve (default GaSettings, the datasets' GA) on the first graphs, when the dataset was
  /// labelled by the GA (at most ga_samples graphs: a GA run takes ~0.1-1 s at N = 30).
  Latency ga_solver;
};

/// Evaluates `model` on `data` (labels must be for the same N and gains).
EvaluationReport evaluate(const infer::Model& model, const TrainingData& data, const EvaluateOptions& options = {});

nlohmann::json to_json(const EvaluationReport& report);
/// A human-readable multi-line report.
std::string to_text(const EvaluationReport& report);

}  // namespace pdma::trainer
