// `pdma pipeline`: the main job (dataset -> model -> evaluation -> Case 1 / Case 2 -> figures -> report in out/).
// Parses the arguments; the work lives in pdma::pipeline (docs/pipeline.md).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/signals.hpp"
#include "pdma/pipeline/config.hpp"
#include "pdma/pipeline/pipeline.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::pipeline_cmd {

struct PipelineArgs {
  std::string config = "cases/pipeline.json";
  std::string out = "out";
  bool force = false;
  std::vector<std::string> rerun;
  int threads = -1;
  bool quiet = false;
  std::string command_line;
};

void run(const PipelineArgs& a) {
  namespace fs = std::filesystem;
  if (!fs::exists(a.config))
    throw pdma::InputError(a.config + ": pipeline config not found (run from the repository root, or pass --config)");
  const pdma::pipeline::PipelineConfig config = pdma::pipeline::read_pipeline_config(a.config);
  pdma::StopOnSignals signals;  // SIGINT/SIGTERM: stop at the next safe point; a second one at once
  pdma::pipeline::PipelineOptions o;
  o.out_dir = a.out;
  o.force = a.force;
  o.rerun = a.rerun;
  if (a.threads >= 0) o.threads = a.threads;
  o.stop = signals.flag();
  o.command_line = a.command_line;
  if (!a.quiet)
    o.log = [](const std::string& line) {
      std::fprintf(stderr, "%s\n", line.c_str());
      std::fflush(stderr);
    };
  const pdma::pipeline::PipelineResult r = pdma::pipeline::run_pipeline(config, o);
  if (r.interrupted) {
    const int sig = signals.signal() > 0 ? signals.signal() : 2;
    std::fprintf(stderr, "pdma: pipeline: stopped by signal %d in step %s; run the same command again to resume\n",
                 sig, r.interrupted_step.c_str());
    pdma::cli::set_exit_code(128 + sig);
    return;
  }
  if (!a.quiet) {
    std::fprintf(stderr, "pdma pipeline: the report is %s\n", r.report.string().c_str());
    if (!r.figures.empty()) {
      std::fprintf(stderr, "pdma pipeline: the figures are in %s:", r.figures.front().parent_path().string().c_str());
      for (const auto& f : r.figures) std::fprintf(stderr, " %s", f.filename().string().c_str());
      std::fprintf(stderr, "\n");
    }
  }
  std::printf("%s\n", r.report.string().c_str());
}

const pdma::cli::Registration reg{"pipeline", [](CLI::App& app) {
  auto args = std::make_shared<PipelineArgs>();
  auto* sub = app.add_subcommand(
      "pipeline",
      "The main job: default dataset, training, evaluation on an independent test set, Case 1 and Case 2 runs with "
      "the fresh model, figures and a report in out/ (steps whose stamps are up to date are skipped)");
  sub->add_option("--config", args->config, "Pipeline config (JSON, docs/pipeline.md)")->capture_default_str();
  sub->add_option("--out", args->out, "Output folder")->capture_default_str();
  sub->add_flag("--force", args->force, "Rerun every step, up to date or not");
  sub->add_option("--rerun", args->rerun, "Rerun this step (repeatable): dataset, test_set, [proven_test_set,] "
                                          "train, evaluate, [evaluate_proven,] run:NAME, figures, report");
  sub->add_option("--threads", args->threads, "Generator and trainer threads (0 = all cores; default: the config's)")
      ->check(CLI::Range(0, 1024));
  sub->add_flag("--quiet", args->quiet, "No step lines on stderr (the report path is still printed)");
  sub->callback([args] {
    std::string cmd = "pdma pipeline";
    for (const auto& [name, value] : std::vector<std::pair<std::string, std::string>>{
             {"--config", args->config}, {"--out", args->out}})
      cmd += " " + name + " " + value;
    if (args->force) cmd += " --force";
    for (const auto& r : args->rerun) cmd += " --rerun " + r;
    if (args->threads >= 0) cmd += " --threads " + std::to_string(args->threads);
    args->command_line = cmd;
    run(*args);
  });
}};

}  // namespace pdma::cli::pipeline_cmd
