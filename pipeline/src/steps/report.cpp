// The report step: OUT/report.md from the stamps of every step before it (pdma/pipeline/report.hpp).
#include <string>
#include <utility>
#include <vector>

#include "../step.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/pipeline/report.hpp"

namespace pdma::pipeline::detail {
namespace {

using nlohmann::json;

class ReportStep final : public Step {
 public:
  ReportStep(const PipelineConfig& config, std::vector<std::string> names) : cfg_(config), names_(std::move(names)) {}

  std::string name() const override { return "report"; }
  json config() const override { return {{"pipeline", cfg_.to_json()}}; }
  json inputs(const StepContext& ctx) const override {
    json in = json::object();
    for (const auto& [name, st] : ctx.done) {
      std::string outs = st.key;
      for (const auto& o : st.outputs) outs += o.sha256;
      in[name] = sha256_hex(outs);
    }
    return in;
  }

  StepResult run(const StepContext& ctx, bool) const override {
    std::vector<Stamp> ordered;
    for (const auto& n : names_)
      if (n != "report") ordered.push_back(ctx.done.at(n));
    ReportContext rc;
    rc.config = &cfg_;
    rc.stamps = ordered;
    rc.out_dir = ctx.out;
    rc.command_line = ctx.options.command_line;
    rc.config_text = read_text(cfg_.source);
    write_file_atomic(ctx.out / "report.md", write_report(rc));
    StepResult r;
    r.outputs = {"report.md"};
    r.info = json::object();
    return r;
  }

  std::string brief(const StepContext& ctx, const json&) const override { return (ctx.out / "report.md").string(); }

 private:
  const PipelineConfig& cfg_;
  std::vector<std::string> names_;
};

}  // namespace

std::unique_ptr<Step> make_report_step(const PipelineConfig& config, std::vector<std::string> names) {
  return std::make_unique<ReportStep>(config, std::move(names));
}

}  // namespace pdma::pipeline::detail
