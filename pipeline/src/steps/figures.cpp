// The figures step: Fig. 7 and Fig. 6 of every run (gnuplot through pdma::simulation::plot_run).
#include <filesystem>
#include <string>

#include "../step.hpp"
#include "pdma/simulation/plot.hpp"
#include "pdma/simulation/run_file.hpp"

namespace pdma::pipeline::detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class FiguresStep final : public Step {
 public:
  explicit FiguresStep(const PipelineConfig& config) : cfg_(config) {}

  std::string name() const override { return "figures"; }
  json config() const override {
    json names = json::array();
    for (const auto& r : cfg_.runs) names.push_back(r.name);
    return {{"runs", names}};
  }
  json inputs(const StepContext& ctx) const override {
    json in = json::object();
    for (const auto& r : cfg_.runs) in["run:" + r.name] = ctx.output_hash("run:" + r.name, "runs/" + r.name + ".h5");
    return in;
  }

  StepResult run(const StepContext& ctx, bool) const override {
    (void)find_gnuplot();  // a clear message when gnuplot is missing
    StepResult r;
    const fs::path tmp = ctx.work / "figures";
    for (const auto& spec : cfg_.runs) {
      ctx.check_stop();
      const simulation::RunData data = simulation::read_run(ctx.out / "runs" / (spec.name + ".h5"));
      for (const fs::path& f : simulation::plot_run(data, tmp, spec.name)) {
        const std::string rel = "figures/" + f.filename().string();
        commit_file(f, ctx.out / rel);
        r.outputs.push_back(rel);
      }
    }
    r.info = {{"files", r.outputs}};
    return r;
  }

  std::string brief(const StepContext&, const json& i) const override {
    return std::to_string(i.at("files").size()) + " PNG files";
  }

 private:
  const PipelineConfig& cfg_;
};

}  // namespace

std::unique_ptr<Step> make_figures_step(const PipelineConfig& config) { return std::make_unique<FiguresStep>(config); }

}  // namespace pdma::pipeline::detail
