// The main job: dataset -> test set -> training -> evaluation -> Case 1 / Case 2 runs ->
// figures -> report, in OUT (default out/). Every step is skipped when its stamp is up to date (stamp.hpp); a killed
// or interrupted pipeline resumes where it stopped (the generator resumes inside its dataset, the other steps are
// redone whole). Layout of OUT and the steps: docs/pipeline.md.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "pdma/pipeline/config.hpp"

namespace pdma::pipeline {

/// How to run the pipeline (not part of any output).
struct PipelineOptions {
  std::filesystem::path out_dir = "out";
  bool force = false;                          ///< rerun every step
  std::vector<std::string> rerun;              ///< rerun these steps (names as in step_names())
  std::optional<int> threads;                  ///< overrides the config's threads
  const std::atomic<bool>* stop = nullptr;     ///< set by a signal handler: stop at the next safe point
  int stop_signal = 0;                         ///< filled by the caller after a stop (for the message only)
  std::function<void(const std::string&)> log; ///< one line per call (no trailing newline); silent when empty
  std::string command_line;                    ///< how the pipeline was invoked (recorded in the report)
};

/// What happened to one step in this invocation.
struct StepOutcome {
  std::string name;
  bool ran = false;          ///< false: up to date
  std::string reason;        ///< why it ran ("no stamp", "config changed", "input 'dataset' changed", "forced")
  double seconds = 0.0;      ///< wall time of this invocation's handling of the step (check or run)
};

struct PipelineResult {
  std::vector<StepOutcome> steps;
  double seconds = 0.0;
  bool interrupted = false;  ///< stopped through PipelineOptions::stop; rerun to continue
  std::string interrupted_step;
  std::filesystem::path report;
  std::vector<std::filesystem::path> figures;  ///< the PNG files of the figures step (empty without one)
};

/// The step names of `config`, in order: dataset, test_set, train, evaluate, run:<name>..., figures, report.
std::vector<std::string> step_names(const PipelineConfig& config);

/// Runs (or skips) every step. Throws pdma::InputError for bad input (exit 2 in the CLI), std::runtime_error when a
/// step fails; a failing step leaves the outputs of the steps before it and its own previous outputs intact.
/// Refuses to run when another pipeline holds OUT/.lock.
PipelineResult run_pipeline(const PipelineConfig& config, const PipelineOptions& options);

}  // namespace pdma::pipeline
