// The run:NAME steps: one time-domain run each (pdma::simulation::simulate); a dnn run embeds the freshly trained
// model, not the scenario's.
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <system_error>

#include "../step.hpp"
#include "pdma/core/format.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/simulation/scenario.hpp"
#include "pdma/simulation/simulate.hpp"
#include "pdma/simulation/summary.hpp"

namespace pdma::pipeline::detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class SimulationStep final : public Step {
 public:
  SimulationStep(const PipelineConfig& config, const RunSpec& spec)
      : cfg_(config), spec_(spec),
        policy_(spec.policy.value_or(simulation::read_scenario_file(spec.scenario).policy.kind)),
        dnn_(policy_ == simulation::PolicyKind::dnn) {}

  std::string name() const override { return "run:" + spec_.name; }
  json config() const override {
    return {{"name", spec_.name},
            {"policy", std::string(simulation::to_string(policy_))},
            {"until", cfg_.until},
            {"start", "powerflow"}};
  }
  json inputs(const StepContext& ctx) const override {
    json in = {{"case", file_sha256(cfg_.case_file)}, {"scenario", file_sha256(spec_.scenario)}};
    if (dnn_) in["model"] = ctx.output_hash("train", kModelFile);
    return in;
  }

  StepResult run(const StepContext& ctx, bool) const override {
    std::error_code ec;
    simulation::SimulateOptions so;
    so.case_path = cfg_.case_file;
    so.scenario_path = spec_.scenario;
    so.out = ctx.work / (spec_.name + ".h5");
    so.policy = policy_;
    if (dnn_) so.model = std::make_shared<const infer::Model>(infer::load_model(ctx.out / kModelFile));
    so.until = cfg_.until;
    so.write_summary = false;  // written below, next to the committed run file
    so.stop = ctx.options.stop;
    so.log = [&](const std::string& line) { ctx.log("      " + line); };
    simulation::SimulateReport rep;
    try {
      rep = simulation::simulate(so);
    } catch (const simulation::SolverError&) {
      // Keep what the solver reached for diagnosis, outside the stamped outputs.
      if (fs::exists(so.out, ec)) {
        const fs::path failed = ctx.out / "runs" / (spec_.name + ".failed.h5");
        fs::create_directories(ctx.out / "runs");
        fs::rename(so.out, failed, ec);
        if (!ec) ctx.log("      the run up to the failure: " + failed.string());
      }
      throw;
    }
    if (rep.interrupted) throw Interrupted{};
    if (!rep.complete) throw std::runtime_error("run " + spec_.name + " stopped before its end time");
    const std::string h5 = "runs/" + spec_.name + ".h5", sum = "runs/" + spec_.name + ".summary.json";
    json summary = simulation::to_json(rep.summary);
    write_file_atomic(ctx.out / sum, summary.dump(1) + "\n");
    commit_file(rep.run_path, ctx.out / h5);
    StepResult r;
    r.outputs = {h5, sum};
    r.info = {{"case", rep.case_name},
              {"policy", std::string(simulation::to_string(rep.policy))},
              {"scenario", spec_.scenario.string()},
              {"simulated_s", rep.simulated_s},
              {"run_wall_time_s", rep.result.wall_time_s},
              {"samples", rep.result.samples},
              {"segments", rep.result.segments},
              {"summary", summary}};
    return r;
  }

  std::string brief(const StepContext&, const json& i) const override {
    const double sim = i.at("simulated_s").get<double>(), wall = i.at("run_wall_time_s").get<double>();
    return format_printf("%.2f s simulated", sim) + format_printf(" in %.2f s wall", wall) +
           (wall > 0 ? format_printf(" (%.1fx real time)", sim / wall) : std::string());
  }

 private:
  const PipelineConfig& cfg_;
  RunSpec spec_;
  simulation::PolicyKind policy_;
  bool dnn_;
};

}  // namespace

std::unique_ptr<Step> make_simulation_step(const PipelineConfig& config, const RunSpec& spec) {
  return std::make_unique<SimulationStep>(config, spec);
}

}  // namespace pdma::pipeline::detail
