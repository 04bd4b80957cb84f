// The dataset and test_set steps: pdma::generator::run_generation, resumable inside the step.
#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>

#include "../step.hpp"
#include "pdma/generator/generate.hpp"

namespace pdma::pipeline::detail {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class GenerationStep final : public Step {
 public:
  GenerationStep(std::string name, generator::GeneratorConfig config, std::string rel)
      : name_(std::move(name)), config_(std::move(config)), rel_(std::move(rel)) {}

  std::string name() const override { return name_; }
  json config() const override { return {{"generator", config_.to_json()}}; }
  json inputs(const StepContext&) const override { return json::object(); }

  StepResult run(const StepContext& ctx, bool resume) const override {
    const fs::path file = ctx.out / rel_;
    fs::create_directories(file.parent_path());
    if (!resume) {
      fs::remove_all(file.string() + ".parts");
      fs::remove(file);
    }
    generator::RunOptions ro;
    ro.out = file;
    ro.threads = ctx.threads;
    ro.resume = resume;
    ro.force = !resume;
    ro.stop = ctx.options.stop;
    ro.progress_interval_s = 10.0;
    ro.on_progress = [&](const generator::Progress& p) {
      if (p.topologies_done <= 0 || p.topologies_done >= p.n_topologies) return;
      char line[200];
      std::snprintf(line, sizeof line, "      %s: %lld/%lld topologies, %lld samples, %.0f samples/s", name_.c_str(),
                    static_cast<long long>(p.topologies_done), static_cast<long long>(p.n_topologies),
                    static_cast<long long>(p.samples_done), p.samples_per_s);
      ctx.log(line);
    };
    const generator::RunSummary g = generator::run_generation(config_, ro);
    if (g.interrupted || !g.complete) throw Interrupted{};
    StepResult r;
    r.outputs = {rel_};
    r.info = {{"samples", g.samples},
              {"topologies", config_.n_topologies},
              {"seed", config_.seed},
              {"content_hash", g.content_hash},
              {"generator_seconds", g.seconds},
              {"samples_per_s", g.samples_per_s},
              {"samples_this_run", g.samples_this_run},
              {"resumed", resume},
              {"threads", g.threads}};
    return r;
  }

  std::string brief(const StepContext&, const json& i) const override {
    return std::to_string(i.at("samples").get<long long>()) + " samples, seed " +
           std::to_string(i.at("seed").get<unsigned long long>());
  }

 private:
  std::string name_;
  generator::GeneratorConfig config_;
  std::string rel_;
};

}  // namespace

std::unique_ptr<Step> make_generation_step(std::string name, generator::GeneratorConfig config, std::string rel) {
  return std::make_unique<GenerationStep>(std::move(name), std::move(config), std::move(rel));
}

}  // namespace pdma::pipeline::detail
