// The run file (HDF5, documented in docs/formats.md, "Run file (HDF5)"): the time series of a time-domain run, one
// dataset per quantity with one column per DG, the pinning set and rate in force over time, the communication
// graph at each stage and the decision events. Written incrementally: rows are buffered and written + flushed by
// flush() (once per integration segment and at least every RunControl::flush_interval of simulated time), so a
// killed run stays readable up to its last flush; the root attribute `complete` is 0 until finish() and `status`
// says "running" (or killed), "complete", "interrupted" or "failed". The group `state` holds the full state vector at
// the last flush (a run can be restarted from it: `pdma simulate --from RUN.h5`).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pdma/pinning/graph.hpp"
#include "pdma/simulation/integrator.hpp"
#include "pdma/simulation/policy.hpp"

namespace pdma::simulation {

inline constexpr int kRunFormatVersion = 1;

/// What a run file says about itself (root attributes and static datasets).
struct RunMetadata {
  std::string case_name;
  std::string scenario_json;       ///< the scenario, canonical JSON text
  std::uint64_t seed = 0;
  std::string policy;              ///< fixed | exact | ga | dnn
  int n_dg = 0;
  std::vector<int> node_ids;       ///< nodes whose voltage is recorded (empty: no node voltages)
  Eigen::VectorXd mp;              ///< droop gains mp (rad/s/p.u. in the case's units) per DG, for mp*P
  Eigen::VectorXd nq;              ///< droop gains nq per DG
  double omega_ref = 1.0;          ///< p.u.
  double v_ref = 1.0;              ///< p.u.
  double control_gain = 30.0;      ///< Gc (1/s)
  double pinning_gain = 1.0;       ///< C
  double rho_star = 10.0;          ///< 1/s
  std::string units = "p.u.";      ///< units of every DG quantity
  // Provenance (optional; written as root attributes when not empty).
  std::string control_mode;        ///< "secondary" | "primary"
  std::string start;               ///< where the initial state came from ("powerflow", "zero", "file:<path>")
  std::string model;               ///< dnn: the model file and its sha256 ("<path> sha256:<hex>")
};

/// One recorded instant. Vectors have n_dg entries (node_v: node_ids.size()).
struct RunSample {
  double time = 0.0;
  Eigen::VectorXd omega, v, p, q, omega_nl, v_nl;  ///< DG frequency, output voltage magnitude, P, Q, set points
  Eigen::VectorXd node_v;                          ///< node voltage magnitudes (optional)
  std::vector<std::uint8_t> pinned;                ///< 1 if the DG is pinned at this instant
  double rate = 0.0;                               ///< Gc lambda_min of the set in force on the graph in force
  double lambda_min = 0.0;
};

/// Writes a run file. Not thread-safe. The destructor closes the file without marking it complete.
class RunWriter {
 public:
  /// Creates (truncates) `path` and writes the metadata with complete = 0. Throws pdma::InputError when the file
  /// cannot be created, std::invalid_argument on inconsistent metadata.
  RunWriter(const std::filesystem::path& path, const RunMetadata& meta);
  ~RunWriter();
  RunWriter(const RunWriter&) = delete;
  RunWriter& operator=(const RunWriter&) = delete;

  /// Buffers one sample (times must increase); sizes are checked.
  void append(const RunSample& s);
  /// Records the communication graph in force from time t (and which DGs are connected; empty = all).
  void record_graph(double t, const pinning::Graph& g, const std::vector<bool>& active = {});
  /// Records a decision event.
  void record_decision(const Decision& d);
  /// Writes everything buffered and flushes the file to disk (call once per segment).
  void flush();
  /// Flushes, stores the solver statistics and wall time, sets complete = 1 and closes the file.
  void finish(const IntegratorStats& stats, double wall_time_s);
  /// Flushes and stores a failure message (attribute `error`, status "failed"); complete stays 0. The file is closed.
  void abort(const std::string& error, const IntegratorStats& stats, double wall_time_s);
  /// Flushes and marks the run stopped on request (status "interrupted", attribute `error` = reason); complete
  /// stays 0. The file is closed.
  void interrupt(const std::string& reason, const IntegratorStats& stats, double wall_time_s);
  /// Stores the full state x at time t (group `state`: datasets x, names; attribute time), replacing the previous
  /// one; written to disk at the next flush. `names` must have x.size() entries and stay the same during a run.
  void set_state(double t, const Eigen::VectorXd& x, const std::vector<std::string>& names);
  /// Samples written or buffered so far.
  long samples() const noexcept;
  const std::filesystem::path& path() const noexcept { return path_; }

 private:
  struct Impl;
  void write_state();
  std::filesystem::path path_;
  std::unique_ptr<Impl> impl_;  // null once finished or aborted
  long total_ = 0;
};

/// A run file read back into memory. Matrices are samples x DGs.
struct RunData {
  RunMetadata meta;
  bool complete = false;
  std::string status;                        ///< "complete", "interrupted", "failed" or "running" (killed / live)
  std::string error;                         ///< the failure message of an aborted run, else ""
  int version = 0;
  IntegratorStats stats;                     ///< zero unless complete or aborted
  double wall_time_s = 0.0;
  Eigen::VectorXd time;
  Eigen::MatrixXd omega, v, p, q, omega_nl, v_nl, node_v;
  Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic> pinned;
  Eigen::VectorXd rate, lambda_min;
  // Communication stages: from graph_time[k] on, the graph graphs[k] with connected DGs graph_active[k].
  std::vector<double> graph_time;
  std::vector<pinning::Graph> graphs;
  std::vector<std::vector<bool>> graph_active;
  std::vector<Decision> decisions;
};

/// Reads a run file (complete or not). Throws pdma::InputError naming the file and what is wrong.
RunData read_run(const std::filesystem::path& path);

/// A full state vector with its time and state names.
struct StateSnapshot {
  double time = 0.0;                ///< s
  Eigen::VectorXd x;
  std::vector<std::string> names;
};
/// Reads the group `state` of an HDF5 file (a run file, or any file with state/x, state/names and the attribute
/// state.time). Throws pdma::InputError naming the file and what is missing.
StateSnapshot read_state(const std::filesystem::path& path);

/// Writes the time series as CSV: time, then omega/V/P/Q/omega_nl/V_nl per DG, node voltages, rate, pinned per DG.
void write_run_csv(const RunData& run, const std::filesystem::path& path);

}  // namespace pdma::simulation
