// `pdma evaluate`: raw and certified metrics of a model on a labelled dataset, latency, throughput, and the exact
// solver's latency on the same graphs. Work lives in pdma::trainer (evaluate.hpp).
#include <iostream>
#include <memory>
#include <string>

#include "command.hpp"
#include "pdma/infer/decide.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/trainer/evaluate.hpp"

// A named namespace, not an anonymous one: the pdma target is a unity build (cli/CMakeLists.txt).
namespace pdma::cli::evaluate_cmd {

struct EvaluateArgs {
  std::string model, data;
  bool json = false;
  std::size_t max_samples = 0, latency_samples = 5000, solver_samples = 1000, ga_samples = 20;
  double solver_time_limit = pdma::trainer::EvaluateOptions{}.solver_time_limit;
  pdma::cli::DecoderArgs decoder;
};

void run(const EvaluateArgs& a) {
  using namespace pdma::trainer;
  const pdma::infer::Model model = pdma::infer::load_model(a.model);
  const TrainingData data = load_dataset(a.data, a.max_samples);
  EvaluateOptions o;
  o.latency_samples = a.latency_samples;
  o.solver_samples = a.solver_samples;
  o.ga_samples = a.ga_samples;
  o.solver_time_limit = a.solver_time_limit;
  a.decoder.apply(o.certified);
  const EvaluationReport r = evaluate(model, data, o);
  if (a.json) std::cout << to_json(r).dump() << "\n";
  else std::cout << to_text(r);
}

const pdma::cli::Registration reg{"evaluate", [](CLI::App& app) {
  auto args = std::make_shared<EvaluateArgs>();
  auto* sub = app.add_subcommand("evaluate", "Evaluate a model file on a labelled dataset (raw and certified)");
  sub->add_option("--model", args->model, "Model file (JSON)")->required()->check(CLI::ExistingFile);
  sub->add_option("--data", args->data, "Labelled dataset (HDF5), e.g. generated with another seed")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_flag("--json", args->json, "One JSON document instead of the text report");
  sub->add_option("--max-samples", args->max_samples, "Evaluate the first M samples only (0 = all)");
  sub->add_option("--latency-samples", args->latency_samples, "Graphs timed one decision at a time (0 = no timing)");
  sub->add_option("--solver-samples", args->solver_samples,
                  "Graphs the exact solver is timed on (N <= 24, or when every label is proven optimal)");
  sub->add_option("--ga-samples", args->ga_samples, "Graphs the GA is timed on (GA-labelled datasets)");
  sub->add_option("--solver-time-limit", args->solver_time_limit,
                  "Seconds each solver timing (exact, GA) may take: it stops after fewer graphs (0 = no limit)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  args->decoder.add_to(sub);
  sub->callback([args] { run(*args); });
}};

}  // namespace pdma::cli::evaluate_cmd
