// Stability-constrained pinning: the best pinning set that meets the consensus-rate target rho* (33) AND leaves the
// closed loop of the full microgrid model small-signal stable with a margin (slowest real part <= -sigma).
//
// Candidates come in the exact solver's order: increasing cardinality from k* (the minimum size meeting rho*), then
// decreasing rate Gc lambda_min(L + C Psi) (30), ties to the lexicographically smaller agent list; the first one
// whose linearised closed loop meets the margin is returned. The linearisation is shared between candidates: under
// secondary control the steady state does not depend on which DGs are pinned (any non-empty set restores omega_ref
// and V_ref, eqs. 22 and 24), and the state matrix is affine in the pinning diagonal, A(Psi) = A_0 + sum_k psi_k B_k
// (the pinning terms of (22) and (24) are linear in psi_k), so one equilibrium and m + 1 Jacobians serve every
// candidate; each candidate then costs one eigenvalue computation.
#pragma once

#include <ostream>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "pdma/microgrid/case.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"

namespace pdma::simulation {

/// The linearised closed loop of a case on one communication graph, for any pinning set.
class StabilityScreen {
 public:
  /// Builds the shared linearisation: the secondary-control equilibrium of `c` with the links of `g` (agent i =
  /// DG i) and every DG pinned, then A_0 and B_k. Throws pdma::InputError when g's size differs from the case's DG
  /// count or the steady state is not found.
  StabilityScreen(const microgrid::Case& c, const pinning::Graph& g);
  /// The largest real part of the eigenvalues of A(Psi) for `set` (0-based DG ids) [1/s].
  double slowest_real_part(const pinning::PinSet& set) const;
  /// Number of states of the reduced state matrix.
  int size() const { return static_cast<int>(A0_.rows()); }

 private:
  Eigen::MatrixXd A0_;
  std::vector<Eigen::MatrixXd> B_;
};

/// Settings of the stability-constrained decision.
struct StableOptions {
  double min_damping = 0.0;  ///< sigma [1/s]: require slowest real part <= -sigma (>= 0)
  int max_candidates = 0;    ///< stop after this many stability checks (0 = every set meeting rho*)
  /// Throws std::invalid_argument naming the field when out of range.
  void validate() const;
};

/// One candidate checked by the linearised model.
struct StableCandidate {
  pinning::PinSet set;
  double rate = 0.0;          ///< Gc lambda_min(L + C Psi) [1/s]
  double slowest_real = 0.0;  ///< largest real part of A(Psi) [1/s]
};

/// The result of the stability-constrained decision.
struct StableDecision {
  bool found = false;                    ///< a set met rho* and the margin
  pinning::PinSet set;                   ///< the chosen set (empty when none)
  double rate = 0.0;                     ///< its rate [1/s]
  double slowest_real = 0.0;             ///< its slowest real part [1/s]
  int k_star = 0;                        ///< minimum cardinality meeting rho* (0: no set meets it)
  std::vector<StableCandidate> checked;  ///< every candidate checked, in order (the last is the chosen one if found)
  double elapsed_s = 0.0;                ///< wall time, linearisation included
};

/// The sets meeting rho* on g in the exact solver's order (cardinality, then decreasing rate, then lexicographic),
/// with their rates. Exhaustive over the 2^N subsets: N <= 16 (else std::invalid_argument).
std::vector<StableCandidate> ordered_feasible_sets(const pinning::Graph& g, const pinning::RateParams& params);

/// The first set in that order whose closed loop has slowest real part <= -sigma, checked with `screen`.
StableDecision decide_stable(const StabilityScreen& screen, const pinning::Graph& g, const pinning::RateParams& params,
                             const StableOptions& opt = {});

/// The same, building the screen for case `c` on graph g.
StableDecision decide_stable(const microgrid::Case& c, const pinning::Graph& g, const pinning::RateParams& params,
                             const StableOptions& opt = {});

/// The decision as JSON: pinning (1-based ids), rate, slowest_real, found, k_star, checked[], elapsed_us.
nlohmann::json to_json(const StableDecision& d, const StableOptions& opt);

/// The decision as text (`pdma decide --stable`).
void write_stable_decision(std::ostream& os, const StableDecision& d, const StableOptions& opt,
                           const pinning::RateParams& params);

}  // namespace pdma::simulation
