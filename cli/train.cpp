// `pdma train`: trains the pinning MLP on a dataset file and writes a self-verifying model file plus its
// training history (NAME.history.csv next to the model). Work lives in pdma::trainer.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/signals.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/trainer/trainer.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::train_cmd {

struct TrainArgs {
  std::string data, config, out;
  std::optional<int> threads;
  std::optional<std::uint64_t> seed;
  std::optional<std::size_t> max_samples;
  bool quiet = false;
  bool resume = false;
  bool force = false;
};

/// The checkpoint next to a model: models/NAME.json -> models/NAME.checkpoint.
std::filesystem::path checkpoint_path(const std::filesystem::path& out) {
  std::filesystem::path p = out;
  p.replace_extension(".checkpoint");
  return p;
}

void run(const TrainArgs& a) {
  using namespace pdma::trainer;
  TrainerConfig config = a.config.empty() ? TrainerConfig{} : TrainerConfig::from_file(a.config);
  if (a.threads) config.threads = *a.threads;
  if (a.seed) config.seed = *a.seed;
  if (a.max_samples) config.max_samples = *a.max_samples;
  config.validate();
  const TrainingData data = load_dataset(a.data, config.max_samples);
  if (!a.quiet)
    std::fprintf(stderr, "pdma train: %zu samples of N = %d from %s\n", data.size(), data.n_agents, a.data.c_str());
  ProgressFn progress;
  if (!a.quiet)
    progress = [&](const EpochLog& e) {
      std::fprintf(stderr,
                   "epoch %3d/%d  lr %.2e  loss %.5f  val_loss %.5f  val_exact %.4f  val_bit %.4f  %.1f s  "
                   "%.0f samples/s\n",
                   e.epoch, config.epochs, e.learning_rate, e.train_loss, e.val_loss, e.val_exact, e.val_bit,
                   e.seconds, e.samples_per_s);
    };
  const std::filesystem::path out(a.out);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  TrainControl control;
  control.checkpoint = checkpoint_path(out);
  control.resume = a.resume;
  if (!a.resume && !a.force && std::filesystem::exists(control.checkpoint))
    throw pdma::InputError(control.checkpoint.string() +
                           ": a checkpoint of an interrupted run exists; pass --resume to continue it or --force to "
                           "start over");
  pdma::StopOnSignals signals;
  control.stop = signals.flag();
  const TrainResult r = train(data, config, progress, control);
  if (r.interrupted) {
    std::cerr << "pdma: train: stopped by signal after epoch " << r.history.size()
              << " (mid-epoch position kept); continue with --resume. Checkpoint: " << control.checkpoint.string()
              << "\n";
    std::cout << nlohmann::json{{"interrupted", true}, {"checkpoint", control.checkpoint.string()},
                                {"epochs_done", r.history.size()}}
                     .dump()
              << "\n";
    pdma::cli::set_exit_code(128 + (signals.signal() > 0 ? signals.signal() : 2));
    return;
  }
  pdma::infer::save_model(*r.model, out);
  write_history_csv(r.history, history_path(out));
  (void)pdma::infer::load_model(out);  // the written file verifies itself (hash, test vectors)
  std::filesystem::remove(control.checkpoint);  // the run is complete: nothing left to resume
  const nlohmann::json summary = {{"model", out.string()},
                                  {"history", history_path(out).string()},
                                  {"samples", data.size()},
                                  {"epochs_run", r.history.size()},
                                  {"resumed", r.resumed},
                                  {"best_epoch", r.best_epoch},
                                  {"metrics", r.metrics},
                                  {"seconds", r.train_seconds},
                                  {"train_samples_per_s", r.train_samples_per_s}};
  std::cout << summary.dump() << "\n";
}

const pdma::cli::Registration reg{"train", [](CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* sub = app.add_subcommand("train", "Train the pinning MLP on a dataset and write a model file");
  sub->add_option("--data", args->data, "Dataset file (HDF5, format v1)")->required()->check(CLI::ExistingFile);
  sub->add_option("--config", args->config, "Trainer configuration (JSON, docs/formats.md)")->check(CLI::ExistingFile);
  sub->add_option("--out", args->out, "Model file to write (JSON); the history goes to NAME.history.csv")->required();
  sub->add_option_function<int>("--threads", [args](int t) { args->threads = t; }, "Threads (0 = all)")
      ->check(CLI::Range(0, 1024));
  sub->add_option_function<std::uint64_t>("--seed", [args](std::uint64_t s) { args->seed = s; },
                                          "Seed (overrides the config's)");
  sub->add_option_function<std::size_t>("--max-samples", [args](std::size_t m) { args->max_samples = m; },
                                        "Use only the first M samples (learning curves)");
  sub->add_flag("--quiet", args->quiet, "No per-epoch progress on stderr");
  auto* resume = sub->add_flag("--resume", args->resume,
                               "Continue an interrupted run from NAME.checkpoint (same data and config; the model "
                               "file is byte-identical to an uninterrupted run's)");
  auto* force = sub->add_flag("--force", args->force, "Start over even if NAME.checkpoint exists");
  resume->excludes(force);
  force->excludes(resume);
  sub->callback([args] { run(*args); });
}};

}  // namespace pdma::cli::train_cmd
