// One step of the main job and what it sees. pipeline.cpp schedules the steps (stamps, skip, resume); each kind of
// step lives in a file of its own under steps/. Internal to pdma::pipeline.
#pragma once

#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/generator/config.hpp"
#include "pdma/pipeline/config.hpp"
#include "pdma/pipeline/pipeline.hpp"
#include "pdma/pipeline/stamp.hpp"

namespace pdma::pipeline::detail {

/// Thrown at a safe point once PipelineOptions::stop is set.
struct Interrupted {};

/// Files the steps hand to each other, relative to OUT.
inline constexpr const char* kTrainFile = "data/train.h5";
inline constexpr const char* kTestFile = "data/test.h5";
inline constexpr const char* kProvenTestFile = "data/test-proven.h5";
inline constexpr const char* kModelFile = "model/model.json";
inline constexpr const char* kHistoryFile = "model/model.history.csv";

/// What a step's run produced: its outputs (relative to OUT, already committed) and the facts the report uses.
struct StepResult {
  nlohmann::json info;
  std::vector<std::string> outputs;
};

/// The state every step sees: the config, the options, the folders and the stamps of the steps done so far.
struct StepContext {
  const PipelineConfig& config;
  const PipelineOptions& options;
  std::filesystem::path out;     ///< the output folder
  std::filesystem::path work;    ///< OUT/.work: in-progress outputs, renamed into place when complete
  std::filesystem::path stamps;  ///< OUT/stamps
  int threads = 0;               ///< generator and trainer threads (0 = all cores)
  std::map<std::string, Stamp> done;

  /// One line to the caller's log (nothing when it has none).
  void log(const std::string& line) const;
  /// Throws Interrupted once the stop flag is set.
  void check_stop() const;
  /// SHA-256 of output `rel` of the finished step `step`.
  std::string output_hash(const std::string& step, const std::string& rel) const;
  /// Content hash of the dataset made by `step`: the data, not attributes such as created_utc, so that a dataset
  /// regenerated with the same config does not make the steps after it stale.
  std::string dataset_hash(const std::string& step) const;
};

/// One step: its name, its config and inputs (which make its stamp key), its run, and a one-line summary.
class Step {
 public:
  virtual ~Step() = default;
  /// The step's name, as in step_names().
  virtual std::string name() const = 0;
  /// The step's canonical settings (part of its stamp key).
  virtual nlohmann::json config() const = 0;
  /// Input name -> content hash; evaluated when the step is reached (the stamps before it are known).
  virtual nlohmann::json inputs(const StepContext& ctx) const = 0;
  /// Makes the outputs; `resume` continues an earlier invocation stopped inside this step.
  virtual StepResult run(const StepContext& ctx, bool resume) const = 0;
  /// One line on a finished step, from its stamp's info.
  virtual std::string brief(const StepContext& ctx, const nlohmann::json& info) const = 0;
};

/// dataset / test_set: pdma::generator, resumable inside the step; writes `rel`.
std::unique_ptr<Step> make_generation_step(std::string name, generator::GeneratorConfig config, std::string rel);
/// train: pdma::trainer on the dataset, checkpointed; writes the model and its history.
std::unique_ptr<Step> make_train_step(const PipelineConfig& config);
/// Which test set an evaluate step uses: the test set (step "evaluate", eval/evaluation.*) or the proven one
/// (step "evaluate_proven", eval/evaluation-proven.*).
enum class TestSet { independent, proven };
/// evaluate / evaluate_proven: the model on that test set (pdma::trainer::evaluate).
std::unique_ptr<Step> make_evaluate_step(const PipelineConfig& config, TestSet which);
/// run:NAME: one time-domain run (pdma::simulation::simulate); dnn runs use the freshly trained model.
std::unique_ptr<Step> make_simulation_step(const PipelineConfig& config, const RunSpec& spec);
/// figures: Fig. 7 and Fig. 6 of every run (gnuplot).
std::unique_ptr<Step> make_figures_step(const PipelineConfig& config);
/// report: OUT/report.md from the stamps of the steps `names` (report excluded).
std::unique_ptr<Step> make_report_step(const PipelineConfig& config, std::vector<std::string> names);

/// The bytes of a file ("" when it cannot be read).
std::string read_text(const std::filesystem::path& path);

}  // namespace pdma::pipeline::detail
