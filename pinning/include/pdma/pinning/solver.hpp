// Pinning solvers for problems (33)-(34): the fewest pins that meet rho*, and among those the largest lambda_min.
// Every solver is a value configured in its constructor (bad settings throw std::invalid_argument naming the field),
// shares the Solver interface and returns a PinningResult. solve() is const and thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::pinning {

enum class SolverKind { exact, ga, greedy, degree };

/// "exact", "ga", "greedy", "degree"; parse throws pdma::InputError on anything else.
std::string_view to_string(SolverKind kind) noexcept;
SolverKind parse_solver_kind(std::string_view name);

/// One GA generation in the log.
struct GenerationLog {
  int generation = 0;
  std::int64_t evaluations = 0;   ///< cumulative rate evaluations
  int best_cardinality = 0;
  double best_lambda_min = 0.0;
  bool best_feasible = false;
};

/// The result every solver returns.
struct PinningResult {
  PinSet pinning;                 ///< sorted 0-based ids
  int cardinality = 0;
  double lambda_min = 0.0;        ///< lambda_min(L + C Psi) of `pinning`
  double rate = 0.0;              ///< Gc * lambda_min
  bool feasible = false;          ///< rate >= rho*; when false, `pinning` is the best achievable (e.g. all agents)
  bool optimal = false;           ///< proven optimal for (33)-(34) under the tie rule
  /// Exact solver: a proven lower bound on k* (= cardinality when optimal; N + 1 when no set is feasible).
  /// 0 from the other solvers (no bound).
  int cardinality_lower_bound = 0;
  /// Exact solver: a proven upper bound on lambda_min(L + C Psi_S) over every set S of `cardinality` pins
  /// (= lambda_min when optimal), so lambda_upper_bound - lambda_min bounds the gap to the best set of that size.
  /// 0 from the other solvers.
  double lambda_upper_bound = 0.0;
  bool stopped = false;           ///< exact solver: its budget (ExactBudget) ran out before the proof
  std::int64_t evaluations = 0;   ///< Cholesky / eigen evaluations spent
  double elapsed_s = 0.0;         ///< wall time of solve()
  std::vector<GenerationLog> log; ///< per-generation log (GA only; empty otherwise)
};

class Solver {
 public:
  virtual ~Solver() = default;
  virtual SolverKind kind() const noexcept = 0;
  /// Solves (33)-(34) on g. `stream` selects an independent random stream for stochastic solvers (the GA mixes it
  /// with its seed, so the generator can give every sample its own stream); deterministic solvers ignore it.
  virtual PinningResult solve(const Graph& g, std::uint64_t stream = 0) const = 0;
  const RateParams& params() const noexcept { return params_; }

 protected:
  explicit Solver(const RateParams& params) : params_(params) {}
  RateParams params_;
};

/// Optional warm start for ExactSolver::solve(g, hint). A hint only steers the search: the result (set,
/// cardinality, lambda_min, feasible, optimal) is the unhinted solver's for every hint, good, bad or adversarial
/// (docs/pinning.md, "Warm start"). All ids are 0-based agent ids (DG1 = 0), as in PinSet.
struct ExactHint {
  /// Agents in decreasing order of how likely they are to be pinned (e.g. a DNN's per-agent scores, highest
  /// first): the branching order of the search for k*. May be partial or empty; agents not listed follow in
  /// increasing id. Ids must be distinct and in 0..N-1 (else std::invalid_argument).
  std::vector<int> priority;
  /// A set believed feasible (rate >= rho*), e.g. a decoded prediction. Checked by the solver's own Cholesky test
  /// first: a feasible set's cardinality bounds k* from above; an infeasible one is ignored (never trusted). Empty
  /// = none. Ids must be distinct and in 0..N-1 (else std::invalid_argument); order does not matter.
  PinSet incumbent;

  /// A hint whose priority is the agents by decreasing score (ties: lower id first). scores[i] is agent i's score;
  /// throws std::invalid_argument on a NaN score.
  static ExactHint from_scores(const std::vector<double>& scores);
};

/// An optional budget for ExactSolver (validated in its constructor; std::invalid_argument names the field). When
/// it runs out, solve() returns the best set found so far with optimal = false, stopped = true and proven bounds
/// (PinningResult::cardinality_lower_bound, lambda_upper_bound). Zero = no limit: the search runs to proof.
struct ExactBudget {
  std::int64_t node_limit = 0;  ///< search nodes per solve (deterministic: same graph, same result)
  double time_limit_s = 0.0;    ///< wall seconds per solve (the result then depends on the machine's speed)
  /// Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
};

/// Exact solver: proven optimal (k*, then max lambda_min; ties within 1e-12 relative go to the lexicographically
/// smallest agent list) unless an ExactBudget runs out. Any N <= kMaxAgents (the search is exponential in the worst
/// case, so large graphs are solved under a budget; docs/pinning.md gives measured times); throws
/// std::invalid_argument above `max_agents`.
class ExactSolver final : public Solver {
 public:
  /// The largest graph the solver takes (its agent sets are 128-bit masks; its search storage per thread is
  /// ~(N + 1) N^2 doubles, 17 MB at N = 128).
  static constexpr int kMaxAgents = 128;
  explicit ExactSolver(const RateParams& params = {}, int max_agents = kMaxAgents, const ExactBudget& budget = {});
  const ExactBudget& budget() const noexcept { return budget_; }
  SolverKind kind() const noexcept override { return SolverKind::exact; }
  PinningResult solve(const Graph& g, std::uint64_t stream = 0) const override;
  /// The same result as solve(g), reached with a warm start (see ExactHint). Throws std::invalid_argument when the
  /// hint names an agent outside 0..N-1 or one twice.
  PinningResult solve(const Graph& g, const ExactHint& hint) const;

 private:
  PinningResult solve_impl(const Graph& g, const ExactHint* hint) const;
  int max_agents_;
  ExactBudget budget_;
};

/// GA settings (validated in the constructor).
struct GaSettings {
  int population = 60;
  int generations = 80;
  int tournament = 3;
  double crossover_rate = 0.9;
  double mutation_rate = -1.0;    ///< per-bit; < 0 means 1/N
  int elites = 2;
  int stall_generations = 25;     ///< stop after this many generations without improvement (0 = never)
  std::uint64_t seed = 1;

  GaSettings() = default;
  /// Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
};

/// The paper's genetic algorithm (Section IV-C, Fig. 4), any N.
class GaSolver final : public Solver {
 public:
  GaSolver(const RateParams& params, const GaSettings& settings);
  SolverKind kind() const noexcept override { return SolverKind::ga; }
  PinningResult solve(const Graph& g, std::uint64_t stream = 0) const override;
  const GaSettings& settings() const noexcept { return settings_; }

 private:
  GaSettings settings_;
};

/// Greedy baseline: add the agent that raises lambda_min most until feasible, then drop pins not needed.
class GreedySolver final : public Solver {
 public:
  explicit GreedySolver(const RateParams& params = {});
  SolverKind kind() const noexcept override { return SolverKind::greedy; }
  PinningResult solve(const Graph& g, std::uint64_t stream = 0) const override;
};

/// Degree baseline: pin the highest-degree agents (ties: lower id) until feasible.
class DegreeSolver final : public Solver {
 public:
  explicit DegreeSolver(const RateParams& params = {});
  SolverKind kind() const noexcept override { return SolverKind::degree; }
  PinningResult solve(const Graph& g, std::uint64_t stream = 0) const override;
};

/// A solver of the given kind (GA settings used only for SolverKind::ga).
std::unique_ptr<Solver> make_solver(SolverKind kind, const RateParams& params, const GaSettings& ga = {});

/// Evaluates a given set: its lambda_min, rate and feasibility (optimal = false, evaluations = 1).
PinningResult evaluate_set(const Graph& g, const PinSet& pins, const RateParams& params);

/// Reference brute force over all 2^N subsets with full eigen-decompositions (tests and benchmarks; N <= 16).
PinningResult brute_force_solve(const Graph& g, const RateParams& params);

}  // namespace pdma::pinning
