// The pinning policy engine: at t = 0 and at every communication change, a decider picks the pinning set for the
// current communication graph; the set takes effect `decision_delay` seconds later (the initial decision at once).
// Every decision is recorded with its rate Gc * lambda_min(L + C Psi) (eq. 30) on the graph it was made for, its
// feasibility against rho* (33) and the decider's wall-clock latency.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "pdma/microgrid/case.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/simulation/scenario.hpp"

namespace pdma::simulation {

/// The hook for the embedded DNN (pdma::infer): maps a communication graph to a pinning set (0-based agents of that
/// graph). The inference library's certified decide() is wrapped into one of these by the caller.
using DnnFunction = std::function<pinning::PinSet(const pinning::Graph&)>;

/// Picks a pinning set for a graph. One implementation per PolicyKind.
class PinningDecider {
 public:
  virtual ~PinningDecider() = default;
  virtual PolicyKind kind() const noexcept = 0;
  /// The set for `g` (0-based agents of g). Agent i of g is DG original_ids[i] of the microgrid (g is the graph
  /// induced on the connected DGs). `index` numbers the decisions of a run (a random stream for the GA).
  virtual pinning::PinSet decide(const pinning::Graph& g, const std::vector<int>& original_ids, std::uint64_t index) = 0;
};

/// A decider for `spec`: fixed (the given set), exact (pinning::ExactSolver), ga (pinning::GaSolver with the spec's
/// settings), dnn (`dnn`, which must be set; throws pdma::InputError otherwise). `params` carries Gc, C and rho*.
std::unique_ptr<PinningDecider> make_decider(const PolicySpec& spec, const pinning::RateParams& params,
                                             DnnFunction dnn = {});

/// The same, with the microgrid whose closed loop exact-stable (and dnn with stability_screen) keep small-signal
/// stable (stable_pinning.hpp; linearised at the case's nominal operating point on each decision's graph). When a
/// DG is disconnected the screen is skipped (the plain exact / dnn set). When no set meets rho* and the margin,
/// exact-stable falls back to the exact solver's set and dnn keeps its certified set. Throws pdma::InputError for
/// exact-stable without a case.
std::unique_ptr<PinningDecider> make_decider(const PolicySpec& spec, const pinning::RateParams& params, DnnFunction dnn,
                                             const microgrid::Case* plant_case);

/// One recorded decision.
struct Decision {
  double time = 0.0;            ///< s: when the communication change was detected
  double effective_time = 0.0;  ///< s: when the set takes effect (time + delay; time for the initial decision)
  PolicyKind policy = PolicyKind::exact;
  pinning::PinSet set;          ///< 0-based DG ids of the whole microgrid
  double lambda_min = 0.0;      ///< of L + C Psi on the graph of the active DGs
  double rate = 0.0;            ///< Gc * lambda_min (1/s)
  bool feasible = false;        ///< rate >= rho*
  double latency_us = 0.0;      ///< wall time of the decider (microseconds)
  int n_links = 0;              ///< links of the graph decided on
};

/// Rate and feasibility of a set on a graph restricted to the active DGs.
struct RateInForce {
  double lambda_min = 0.0;
  double rate = 0.0;
  bool feasible = false;
};

/// Records decisions and evaluates the rate of whichever set is in force. Disconnected DGs (active[i] == false) are
/// left out: the decision and the rate use the graph induced on the active DGs.
class PolicyEngine {
 public:
  /// Throws std::invalid_argument unless decider is set and delay >= 0.
  PolicyEngine(std::unique_ptr<PinningDecider> decider, const pinning::RateParams& params, double decision_delay);

  /// Decides for graph g at time t (all DGs active when `active` is empty). The first decision of a run is
  /// effective immediately (`initial` = true), later ones at t + delay.
  const Decision& decide(double t, const pinning::Graph& g, const std::vector<bool>& active = {}, bool initial = false);
  /// The rate of `set` on g restricted to the active DGs (pins of inactive DGs are ignored).
  RateInForce evaluate(const pinning::Graph& g, const pinning::PinSet& set, const std::vector<bool>& active = {}) const;

  const std::vector<Decision>& decisions() const noexcept { return decisions_; }
  const pinning::RateParams& params() const noexcept { return params_; }
  double decision_delay() const noexcept { return delay_; }
  PolicyKind kind() const noexcept { return decider_->kind(); }

 private:
  std::unique_ptr<PinningDecider> decider_;
  pinning::RateParams params_;
  double delay_;
  std::vector<Decision> decisions_;
};

/// The graph induced on the active DGs (relabelled 0..k-1 in id order) and the map back to the original ids.
pinning::Graph induced_subgraph(const pinning::Graph& g, const std::vector<bool>& active, std::vector<int>& original_ids);

}  // namespace pdma::simulation
