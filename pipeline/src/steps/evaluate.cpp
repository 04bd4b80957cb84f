// The evaluate steps: the fresh model on the independent test set, and on the proven one when the config has it
// (pdma::trainer::evaluate).
#include <string>

#include "../step.hpp"
#include "pdma/core/format.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/trainer/evaluate.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::pipeline::detail {
namespace {

using nlohmann::json;

class EvaluateStep final : public Step {
 public:
  EvaluateStep(const PipelineConfig& config, TestSet which) : cfg_(config), which_(which) {}

  std::string name() const override { return which_ == TestSet::proven ? "evaluate_proven" : "evaluate"; }
  json config() const override {
    const EvaluateSettings& e = cfg_.evaluate;
    return {{"max_samples", e.max_samples},
            {"latency_samples", e.latency_samples},
            {"solver_samples", e.solver_samples},
            {"ga_samples", e.ga_samples},
            {"solver_time_limit", e.solver_time_limit},
            {"search_budget", e.search_budget ? json(*e.search_budget) : json(nullptr)},
            {"rate_candidates", e.rate_candidates ? json(*e.rate_candidates) : json(nullptr)},
            {"exchange_pairs", e.exchange_pairs},
            {"rate_swaps", e.rate_swaps},
            {"swap_min_gain", e.swap_min_gain}};
  }
  json inputs(const StepContext& ctx) const override {
    const char* data = which_ == TestSet::proven ? "proven_test_set" : "test_set";
    return {{"model", ctx.output_hash("train", kModelFile)}, {data, ctx.dataset_hash(data)}};
  }

  StepResult run(const StepContext& ctx, bool) const override {
    const infer::Model model = infer::load_model(ctx.out / kModelFile);
    const trainer::TrainingData data = trainer::load_dataset(
        ctx.out / (which_ == TestSet::proven ? kProvenTestFile : kTestFile), cfg_.evaluate.max_samples);
    trainer::EvaluateOptions eo;
    eo.max_samples = cfg_.evaluate.max_samples;
    eo.latency_samples = cfg_.evaluate.latency_samples;
    eo.solver_samples = cfg_.evaluate.solver_samples;
    eo.ga_samples = cfg_.evaluate.ga_samples;
    eo.solver_time_limit = cfg_.evaluate.solver_time_limit;
    eo.certified = cfg_.evaluate.decoder();
    const trainer::EvaluationReport er = trainer::evaluate(model, data, eo);
    const json j = trainer::to_json(er);
    const std::string stem = which_ == TestSet::proven ? "eval/evaluation-proven" : "eval/evaluation";
    write_file_atomic(ctx.out / (stem + ".json"), j.dump(2) + "\n");
    write_file_atomic(ctx.out / (stem + ".txt"), trainer::to_text(er));
    StepResult r;
    r.outputs = {stem + ".json", stem + ".txt"};
    r.info = j;
    return r;
  }

  std::string brief(const StepContext&, const json& i) const override {
    std::string b = "certified feasible " + format_fixed(i.at("certified").at("feasible").get<double>(), 4);
    if (which_ == TestSet::proven)
      return b + ", cardinality-optimal " + format_fixed(i.at("certified").at("cardinality_optimal").get<double>(), 4) +
             " against " + i.value("reference", std::string("?"));
    return b + ", raw exact set " + format_fixed(i.at("raw").at("exact_set").get<double>(), 4);
  }

 private:
  const PipelineConfig& cfg_;
  TestSet which_;
};

}  // namespace

std::unique_ptr<Step> make_evaluate_step(const PipelineConfig& config, TestSet which) {
  return std::make_unique<EvaluateStep>(config, which);
}

}  // namespace pdma::pipeline::detail
