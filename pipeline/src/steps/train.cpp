// The train step: pdma::trainer on the dataset, checkpointed after every epoch and when stopped.
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "../step.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::pipeline::detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class TrainStep final : public Step {
 public:
  explicit TrainStep(const PipelineConfig& config) : cfg_(config) {}

  std::string name() const override { return "train"; }
  json config() const override {
    json c = {{"trainer", cfg_.trainer.to_json()}};
    c["trainer"].erase("threads");  // the model does not depend on the thread count
    return c;
  }
  json inputs(const StepContext& ctx) const override { return {{"dataset", ctx.dataset_hash("dataset")}}; }

  StepResult run(const StepContext& ctx, bool resume) const override {
    std::error_code ec;
    const trainer::TrainingData data = trainer::load_dataset(ctx.out / kTrainFile, cfg_.trainer.max_samples);
    trainer::TrainerConfig tc = cfg_.trainer;
    tc.threads = ctx.threads;
    ctx.log("      train: " + std::to_string(data.size()) + " samples of N = " + std::to_string(data.n_agents));
    const trainer::ProgressFn progress = [&](const trainer::EpochLog& e) {
      char line[200];
      std::snprintf(line, sizeof line,
                    "      epoch %3d/%d  loss %.5f  val_loss %.5f  val_exact %.4f  %.1f s  %.0f samples/s", e.epoch,
                    tc.epochs, e.train_loss, e.val_loss, e.val_exact, e.seconds, e.samples_per_s);
      ctx.log(line);
    };
    // A rerun of the same step continues from the checkpoint (byte-identical to an uninterrupted run with the same
    // thread count).
    trainer::TrainControl control;
    control.checkpoint = ctx.stamps / "train.checkpoint";
    control.resume = resume && fs::exists(control.checkpoint, ec);
    if (!resume) fs::remove(control.checkpoint, ec);
    control.stop = ctx.options.stop;
    if (control.resume) ctx.log("      train: resuming from " + control.checkpoint.string());
    const trainer::TrainResult tr = trainer::train(data, tc, progress, control);
    if (tr.interrupted) throw Interrupted{};
    const fs::path wm = ctx.work / "model.json", wh = ctx.work / "model.history.csv";
    infer::save_model(*tr.model, wm);
    trainer::write_history_csv(tr.history, wh);
    (void)infer::load_model(wm);  // the written file verifies itself (hash, test vectors)
    commit_file(wh, ctx.out / kHistoryFile);
    commit_file(wm, ctx.out / kModelFile);
    fs::remove(control.checkpoint, ec);
    json history = json::array();
    for (const auto& e : tr.history)
      history.push_back({{"epoch", e.epoch},
                         {"learning_rate", e.learning_rate},
                         {"train_loss", e.train_loss},
                         {"val_loss", e.val_loss},
                         {"val_exact", e.val_exact},
                         {"val_bit", e.val_bit},
                         {"seconds", e.seconds}});
    StepResult r;
    r.outputs = {kModelFile, kHistoryFile};
    r.info = {{"samples", data.size()},
              {"dataset_hash", data.hash},
              {"epochs_run", tr.history.size()},
              {"best_epoch", tr.best_epoch},
              {"metrics", tr.metrics},
              {"train_seconds", tr.train_seconds},
              {"train_samples_per_s", tr.train_samples_per_s},
              {"graphs", {{"train", tr.split.graphs_train},
                          {"validation", tr.split.graphs_validation},
                          {"test", tr.split.graphs_test}}},
              {"threads", ctx.threads},
              {"resumed", tr.resumed},
              {"history", history}};
    return r;
  }

  std::string brief(const StepContext&, const json& i) const override {
    return std::to_string(i.at("epochs_run").get<int>()) + " epochs (best " +
           std::to_string(i.at("best_epoch").get<int>()) + ")";
  }

 private:
  const PipelineConfig& cfg_;
};

}  // namespace

std::unique_ptr<Step> make_train_step(const PipelineConfig& config) { return std::make_unique<TrainStep>(config); }

}  // namespace pdma::pipeline::detail
