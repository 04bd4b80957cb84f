// The pipeline configuration (JSON, docs/pipeline.md): which dataset to build, how to train, which independent test
// set to evaluate on, which case and scenarios to simulate. Typed and validated here; strings only in the file.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/generator/config.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/simulation/scenario.hpp"
#include "pdma/trainer/evaluate.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::pipeline {

/// One time-domain run of the pipeline: a scenario on the case, optionally under another pinning policy.
struct RunSpec {
  std::string name;                                ///< [a-z0-9_-]+, unique: out/runs/NAME.h5, NAME-fig7.png
  std::filesystem::path scenario;                  ///< the scenario file (resolved, see docs/pipeline.md)
  std::optional<simulation::PolicyKind> policy;    ///< overrides the scenario's; dnn = the freshly trained model
};

/// Settings of the evaluation step (pdma::trainer::evaluate on the independent test set).
struct EvaluateSettings {
  std::size_t max_samples = 0;          ///< 0 = every test sample
  std::size_t latency_samples = 5000;   ///< graphs timed one decision at a time
  std::size_t solver_samples = 1000;    ///< graphs the exact solver is timed on
  std::size_t ga_samples = 20;          ///< graphs the GA is timed on (GA-labelled test sets)
  /// Seconds each solver timing may take (fewer graphs then; 0 = no limit); the evaluation's default.
  double solver_time_limit = trainer::EvaluateOptions{}.solver_time_limit;
  /// Certified decoding: score-guided search budget (0 = off); unset: the inference library's default for the N.
  std::optional<int> search_budget;
  /// Certified decoding: same-cardinality rate search (0 = off); unset: the inference library's default for the N.
  std::optional<int> rate_candidates;
  /// Certified decoding past 16 agents: exchange search pairs (0 = off); the inference library's default.
  int exchange_pairs = infer::DecideOptions{}.exchange_pairs;
  /// Certified decoding past 16 agents: rate swaps (0 = off); the inference library's default.
  int rate_swaps = infer::DecideOptions{}.rate_swaps;
  /// Certified decoding past 16 agents: the swaps' stop at a small gain (relative); the inference library's default.
  double swap_min_gain = infer::DecideOptions{}.swap_min_gain;

  /// The certified decoder's settings these ask for (unset ones left to infer::resolved).
  infer::DecideOptions decoder() const {
    infer::DecideOptions o;
    o.search_budget = search_budget;
    o.rate_candidates = rate_candidates;
    o.exchange_pairs = exchange_pairs;
    o.rate_swaps = rate_swaps;
    o.swap_min_gain = swap_min_gain;
    return o;
  }
};

/// The whole pipeline. Everything that determines an output is here (threads only change the speed).
struct PipelineConfig {
  std::filesystem::path source;             ///< the config file ("<string>" when parsed from text)
  std::string description;
  generator::GeneratorConfig dataset;       ///< the training dataset (default: datasets/n10-ws-k4.json)
  std::string dataset_source;               ///< the file it came from, or "inline"
  generator::GeneratorConfig test_set;      ///< the independent test set: same N, model and gains, another seed
  std::string test_set_source;
  /// Optional: a second test set labelled by the exact solver (same N and gains, a seed other than the dataset's),
  /// on which the model is evaluated as well: against the true optimum where its labels are proven. For sizes
  /// whose dataset the GA labels (e.g. the first topologies of the test set, relabelled exactly).
  std::optional<generator::GeneratorConfig> proven_test_set;
  std::string proven_test_set_source;
  trainer::TrainerConfig trainer;
  std::string trainer_source;
  EvaluateSettings evaluate;
  std::filesystem::path case_file;          ///< the microgrid case of the runs (empty when there are no runs)
  std::vector<RunSpec> runs;                ///< in order; may be empty
  double until = 0.0;                       ///< s; > 0 cuts every run short there (tests); 0 = scenario durations
  bool figures = true;                      ///< render Fig. 7 / Fig. 6 of every run (gnuplot)
  int threads = 0;                          ///< generator and trainer threads (0 = all cores)

  /// Checks cross-field rules (test set comparable with and independent of the dataset, run names unique, a dnn
  /// run needs nothing else); throws pdma::InputError "<source>: field '<path>': <what>".
  void validate() const;
  /// Canonical JSON of everything that determines the outputs (resolved paths, configs with defaults filled in).
  nlohmann::json to_json() const;
};

/// Parses a pipeline config. Relative paths in it are looked up from `base_dir`, then each parent folder of it
/// (first match). Strict: unknown keys, wrong types and values out of range are pdma::InputError naming the field.
PipelineConfig parse_pipeline_config(const nlohmann::json& j, const std::string& source,
                                     const std::filesystem::path& base_dir);
/// Reads and parses a pipeline config file (paths relative to its folder and the folders above it).
PipelineConfig read_pipeline_config(const std::filesystem::path& path);

/// Looks `name` up as given when absolute, else in `base_dir` and then each of its parents; nothing when absent.
std::optional<std::filesystem::path> find_upwards(const std::filesystem::path& name,
                                                  const std::filesystem::path& base_dir);

}  // namespace pdma::pipeline
