// The time-domain run: a Plant (the physical model with its secondary control) integrated by CVODE in segments
// between events, the pinning policy re-deciding at every communication change, everything recorded in a run file.
//
// Segment loop: the solver runs from one boundary to the next (scenario events and delayed pinning changes), with a
// hard stop at the boundary; at the boundary the plant's parameters change and CVODE is re-initialised from the
// current state (states are continuous across events). Samples are recorded on the output grid k * output_step
// (pre-event values at an event time); the run file is flushed after every segment.
#pragma once

#include <atomic>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "pdma/pinning/graph.hpp"
#include "pdma/simulation/integrator.hpp"
#include "pdma/simulation/ode_system.hpp"
#include "pdma/simulation/policy.hpp"
#include "pdma/simulation/run_file.hpp"
#include "pdma/simulation/scenario.hpp"

namespace pdma::simulation {

/// The DG quantities of one instant, in the case's units (n_dg entries each; node_v: recorded_nodes().size()).
struct PlantOutputs {
  Eigen::VectorXd omega, v, p, q, omega_nl, v_nl, node_v;
};

/// What the physical model provides to the simulation: the ODE (OdeSystem) plus the parameter changes events make
/// and the recorded outputs. Parameter setters are only called between segments.
class Plant : public OdeSystem {
 public:
  /// Number of DGs m (DG1..DGm are agents 0..m-1 of the communication graph).
  virtual int n_dg() const = 0;
  /// Node ids whose voltage magnitude is recorded (may be empty).
  virtual std::vector<int> recorded_nodes() const { return {}; }
  /// Applies a load_change event (scenario semantics: multiplier x the case's value, or new P/Q).
  virtual void apply_load_change(const Event& e) = 0;
  /// Sets the communication graph: the adjacency A of (22) and (24). Disconnected DGs' links are still given.
  virtual void set_communication(const pinning::Graph& g) = 0;
  /// Sets the pinning matrix Psi of (23): pinned[k] = 1 pins DG k.
  virtual void set_pinning(const std::vector<std::uint8_t>& pinned) = 0;
  /// Disconnects DG k from the network (its inverter output current becomes zero) and from secondary control.
  virtual void disconnect_dg(int dg) = 0;
  /// The recorded quantities at (t, x).
  virtual void outputs(double t, ConstVectorMap x, PlantOutputs& out) = 0;
};

/// How a run is driven: cooperative stop and flush cadence.
struct RunControl {
  /// When it becomes true the run stops after the current output step: the run file is flushed (full state
  /// included) and marked "interrupted". May be null.
  const std::atomic<bool>* stop = nullptr;
  /// s of simulated time between two flushes inside a segment (every segment end flushes too); > 0.
  double flush_interval = 0.1;
};

/// What a run did.
struct SimulationResult {
  IntegratorStats stats;
  double wall_time_s = 0.0;
  long samples = 0;
  double t_end = 0.0;        ///< s, the time reached
  int segments = 0;
  bool interrupted = false;  ///< stopped through RunControl::stop before the end time
  std::vector<Decision> decisions;
};

/// Runs `scenario` on `plant` from state x0 at t = 0 up to `until` (<= scenario duration; <= 0: the duration),
/// starting from the communication graph `comm0` (n_dg agents). The policy engine decides at t = 0 and at every
/// communication change. Samples, graphs, decisions and (at every flush) the full state go to `writer`, which is
/// finished on success; on a failure (SolverError or an exception from the plant or the decider) it is aborted,
/// keeping everything up to the failure, and the exception is rethrown; on a stop request it is marked interrupted.
SimulationResult run_simulation(Plant& plant, const Eigen::VectorXd& x0, const Scenario& scenario,
                                const pinning::Graph& comm0, PolicyEngine& engine, RunWriter& writer,
                                const IntegratorSettings& settings, double until = 0.0,
                                const RunControl& control = {});

/// Integrator settings from a scenario's solver block (rtol, atol, max_step).
IntegratorSettings integrator_settings(const SolverSpec& s);

}  // namespace pdma::simulation
