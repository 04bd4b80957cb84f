// The high-level time-domain run: case file (+ scenario) -> operating point -> microgrid Plant with PDMA
// secondary control (eqs. 22, 24) -> CVODE segment loop with the pinning policy in the loop -> run file (HDF5,
// docs/formats.md "Run file"), optional CSV, and the run summary (JSON). This is what `pdma simulate` and
// `pdma pipeline` call; everything below it (Plant, run_simulation, RunWriter, summarize) stays usable on its own.
//
// Conventions: times in seconds; DG ids 0-based in memory (1-based in files and messages); every quantity in the
// case's system per unit.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/microgrid/case.hpp"
#include "pdma/microgrid/model.hpp"
#include "pdma/simulation/integrator.hpp"
#include "pdma/simulation/policy.hpp"
#include "pdma/simulation/scenario.hpp"
#include "pdma/simulation/simulation.hpp"
#include "pdma/simulation/summary.hpp"

namespace pdma::simulation {

/// Where the initial state comes from.
enum class StartKind {
  power_flow,  ///< the steady state of the case's power flow in the run's control mode (the default)
  zero,        ///< every state 0 (the common frame at nominal frequency), set points at the case's primary values
  state_file,  ///< the final state stored in an earlier run file, or any HDF5 file with a "state" group
};
/// "powerflow", "zero", "file".
std::string_view to_string(StartKind k) noexcept;

/// Everything a run needs. Paths are used as given (relative to the working directory). validate() throws
/// pdma::InputError naming the field and what was expected; simulate() calls it.
struct SimulateOptions {
  std::filesystem::path case_path;                    ///< required: a case file (docs/cases.md)
  std::optional<std::filesystem::path> scenario_path; ///< none: no events, default_scenario(until or 1 s)
  std::filesystem::path out;                          ///< required: the run file to write (truncated)

  /// Overrides the scenario's policy kind. fixed without a set in the scenario pins the case's own set.
  std::optional<PolicyKind> policy;
  /// dnn: the model file (loaded with pdma::infer::load_model, fully verified). Empty: the scenario's "model"
  /// (resolved with resolve_model_path). Ignored when `model` is set.
  std::filesystem::path model_path;
  /// dnn: an already-loaded model (e.g. freshly trained by the pipeline); must outlive the simulate() call.
  std::shared_ptr<const infer::Model> model;
  /// dnn: decoding settings; decoding must be certified (simulate() refuses raw decoding: every in-loop decision
  /// must be certified against rho*).
  infer::DecideOptions decide_options;

  StartKind start = StartKind::power_flow;
  std::filesystem::path state_file;                   ///< start == state_file: the HDF5 file to read
  /// The control mode; none: the case's default ("control" in the case file). Primary freezes omega_nl, V_nl.
  std::optional<microgrid::ControlMode> mode;
  /// The inverter model of every DG; none: the case file's ("inverter", default pogaku).
  std::optional<microgrid::InverterModel> inverter;

  double until = 0.0;                 ///< s; > 0 stops there (<= the scenario's duration); 0 = the duration
  bool csv = false;                   ///< also write <out without .h5>.csv
  bool write_summary = true;          ///< write <out without .h5>.summary.json
  bool record_node_voltages = false;  ///< record every node's voltage magnitude (dataset node/V)

  /// Integrator overrides (none: the scenario's solver block, then IntegratorSettings' defaults).
  std::optional<double> rtol, atol, max_step;
  std::optional<long> max_steps;
  LinearSolverKind linear_solver = LinearSolverKind::automatic;  ///< Newton solver (automatic: KLU for mg38-size)
  double flush_interval = 0.1;        ///< s of simulated time between flushes of the run file (> 0)

  SummarySettings summary;            ///< settling bands and decay-fit settings of the summary

  /// Cooperative stop: when it becomes true (e.g. from a SIGINT/SIGTERM handler) the run stops at the next output
  /// step, the run file is flushed and marked interrupted, and SimulateReport::interrupted is set. May be null.
  const std::atomic<bool>* stop = nullptr;
  /// Progress lines (human readable); silent when empty.
  std::function<void(const std::string&)> log;

  /// Throws pdma::InputError naming the field unless the options are consistent (paths present, until >= 0,
  /// tolerances > 0, a state file iff start == state_file, ...). Files are opened only by simulate().
  void validate() const;
};

/// What simulate() did and wrote.
struct SimulateReport {
  SimulationResult result;          ///< solver statistics, wall time, samples, decisions
  RunSummary summary;               ///< per-event metrics (summary.hpp), computed from the run file
  std::string case_name;
  PolicyKind policy = PolicyKind::exact;
  microgrid::ControlMode mode = microgrid::ControlMode::Secondary;
  bool complete = false;            ///< the run reached its end time
  bool interrupted = false;         ///< stopped through SimulateOptions::stop
  double simulated_s = 0.0;         ///< simulated time reached (s)
  std::filesystem::path run_path;   ///< the run file
  std::filesystem::path summary_path;  ///< "" when not written
  std::filesystem::path csv_path;      ///< "" when not written
};

/// Runs one simulation as described by `opt`. Bad input (files, fields, case/scenario mismatch, a dnn model for
/// another N) throws pdma::InputError before the run file is created. A solver failure throws SolverError after the
/// run file has been closed with everything up to the failure (attribute "error" set, complete = 0). An interrupted
/// run returns normally with interrupted = true.
SimulateReport simulate(const SimulateOptions& opt);

/// The run file path with its extension replaced: e.g. sibling_path("out/run.h5", ".summary.json").
std::filesystem::path sibling_path(const std::filesystem::path& run, std::string_view suffix);

/// A DnnFunction over the embedded inference library: certified decoding by an infer::Decider built on `model`
/// (which must outlive the function). Throws pdma::InputError when the model's N differs from `n_dg`, or when
/// `options` asks for raw decoding.
DnnFunction make_dnn_function(const infer::Model& model, int n_dg, const infer::DecideOptions& options = {});

/// The Plant over pdma::microgrid::Model used by simulate() is declared in microgrid_plant.hpp.

}  // namespace pdma::simulation
