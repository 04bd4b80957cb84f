// The main job's scheduler (pipeline.hpp, docs/pipeline.md): the steps in order, each skipped when its stamp is up
// to date, resumed when an earlier invocation stopped inside it. The steps themselves live in steps/.
#include "pdma/pipeline/pipeline.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "pdma/core/error.hpp"
#include "pdma/core/format.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/pipeline/stamp.hpp"
#include "step.hpp"

namespace pdma::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace detail {

void StepContext::log(const std::string& line) const {
  if (options.log) options.log(line);
}

void StepContext::check_stop() const {
  if (options.stop != nullptr && options.stop->load()) throw Interrupted{};
}

std::string StepContext::output_hash(const std::string& step, const std::string& rel) const {
  for (const auto& o : done.at(step).outputs)
    if (o.path == rel) return o.sha256;
  throw std::logic_error("pipeline: step " + step + " has no output " + rel);
}

std::string StepContext::dataset_hash(const std::string& step) const {
  return done.at(step).info.at("content_hash").get<std::string>();
}

std::string read_text(const fs::path& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (!f) return "";
  std::string s;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, n);
  std::fclose(f);
  return s;
}

}  // namespace detail

namespace {

using detail::Interrupted;
using detail::Step;
using detail::StepContext;
using detail::StepResult;

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// An exclusive flock on OUT/.lock for the lifetime of the object (released by the kernel if the process dies).
class OutLock {
 public:
  explicit OutLock(const fs::path& out) {
    const fs::path p = out / ".lock";
    fd_ = ::open(p.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(p.string() + ": cannot be created (" + std::strerror(errno) + ")");
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw InputError(out.string() + ": another `pdma pipeline` is running on this output folder (" + p.string() +
                       " is locked)");
    }
  }
  ~OutLock() { ::close(fd_); }
  OutLock(const OutLock&) = delete;
  OutLock& operator=(const OutLock&) = delete;

 private:
  int fd_ = -1;
};

double load_average() {
  double l[1] = {0.0};
  return getloadavg(l, 1) == 1 ? l[0] : -1.0;
}

std::string why_stale(const Stamp& s, const json& config, const json& inputs) {
  if (s.config != config) return "config changed";
  for (auto it = inputs.begin(); it != inputs.end(); ++it)
    if (!s.inputs.contains(it.key()) || s.inputs.at(it.key()) != it.value()) return "input '" + it.key() + "' changed";
  for (auto it = s.inputs.begin(); it != s.inputs.end(); ++it)
    if (!inputs.contains(it.key())) return "input '" + it.key() + "' removed";
  return "pdma version changed";
}

/// The steps of `cfg`, in the order of step_names().
std::vector<std::unique_ptr<Step>> make_steps(const PipelineConfig& cfg) {
  std::vector<std::unique_ptr<Step>> steps;
  steps.push_back(detail::make_generation_step("dataset", cfg.dataset, detail::kTrainFile));
  steps.push_back(detail::make_generation_step("test_set", cfg.test_set, detail::kTestFile));
  if (cfg.proven_test_set)
    steps.push_back(detail::make_generation_step("proven_test_set", *cfg.proven_test_set, detail::kProvenTestFile));
  steps.push_back(detail::make_train_step(cfg));
  steps.push_back(detail::make_evaluate_step(cfg, detail::TestSet::independent));
  if (cfg.proven_test_set) steps.push_back(detail::make_evaluate_step(cfg, detail::TestSet::proven));
  for (const RunSpec& spec : cfg.runs) steps.push_back(detail::make_simulation_step(cfg, spec));
  if (cfg.figures && !cfg.runs.empty()) steps.push_back(detail::make_figures_step(cfg));
  steps.push_back(detail::make_report_step(cfg, step_names(cfg)));
  return steps;
}

}  // namespace

std::vector<std::string> step_names(const PipelineConfig& config) {
  std::vector<std::string> n = {"dataset", "test_set"};
  if (config.proven_test_set) n.push_back("proven_test_set");
  n.insert(n.end(), {"train", "evaluate"});
  if (config.proven_test_set) n.push_back("evaluate_proven");
  for (const auto& r : config.runs) n.push_back("run:" + r.name);
  if (config.figures && !config.runs.empty()) n.push_back("figures");
  n.push_back("report");
  return n;
}

PipelineResult run_pipeline(const PipelineConfig& cfg, const PipelineOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  const fs::path out = opt.out_dir;
  const int threads = opt.threads.value_or(cfg.threads);
  auto log = [&](const std::string& line) {
    if (opt.log) opt.log(line);
  };
  const std::vector<std::string> names = step_names(cfg);
  for (const auto& r : opt.rerun)
    if (std::find(names.begin(), names.end(), r) == names.end()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      throw InputError("--rerun: unknown step '" + r + "' (steps: " + list + ")");
    }

  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw InputError(out.string() + ": cannot create the output folder (" + ec.message() + ")");
  OutLock lock(out);
  StepContext ctx{cfg, opt, out, out / ".work", out / "stamps", threads, {}};
  fs::remove_all(ctx.work, ec);
  fs::create_directories(ctx.work);
  fs::create_directories(ctx.stamps);
  const fs::path& stamps = ctx.stamps;
  std::map<std::string, Stamp>& done = ctx.done;  // stamps of the steps finished or verified so far
  std::vector<std::unique_ptr<Step>> steps = make_steps(cfg);

  PipelineResult result;
  const int n = static_cast<int>(steps.size());
  log("pdma pipeline: " + std::to_string(n) + " steps, config " + cfg.source.string() + ", output " + out.string() +
      ", " + (threads > 0 ? std::to_string(threads) : std::string("all")) + " threads");
  for (int i = 0; i < n; ++i) {
    const Step& s = *steps[static_cast<std::size_t>(i)];
    const std::string name = s.name();
    char head[96];
    std::snprintf(head, sizeof head, "[%d/%d] %-16s", i + 1, n, name.c_str());
    StepOutcome outcome;
    outcome.name = name;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      ctx.check_stop();
      const json config = s.config();
      const json inputs = s.inputs(ctx);
      const std::string key = step_key(name, config, inputs);
      std::string file_name = name;
      std::replace(file_name.begin(), file_name.end(), ':', '-');
      const fs::path stamp_path = stamps / (file_name + ".json"), pending_path = stamps / (file_name + ".pending");
      const std::optional<Stamp> old = read_stamp(stamp_path);
      const bool forced = opt.force || std::find(opt.rerun.begin(), opt.rerun.end(), name) != opt.rerun.end();
      std::string reason;
      if (forced) reason = "forced";
      else if (!old) reason = "no stamp";
      else if (old->key != key) reason = why_stale(*old, config, inputs);
      else
        for (const auto& o : old->outputs)
          if (reason = output_change(out, o); !reason.empty()) break;
      if (reason.empty()) {
        outcome.seconds = since(t0);
        log(std::string(head) + " up to date (" + s.brief(ctx, old->info) + "; made " + old->finished_utc + " in " +
            format_printf("%.1f s", old->seconds) + ")");
        done[name] = *old;
        result.steps.push_back(outcome);
        continue;
      }
      // A pending marker with this key means an earlier invocation was stopped inside this very step: resume it.
      const bool resume = !forced && fs::exists(pending_path, ec) && detail::read_text(pending_path) == key;
      log(std::string(head) + " running (" + reason + (resume ? "; resuming" : "") + ")");
      outcome.ran = true;
      outcome.reason = reason;
      write_file_atomic(pending_path, key);
      fs::remove(stamp_path, ec);
      Stamp st;
      st.step = name;
      st.key = key;
      st.config = config;
      st.inputs = inputs;
      st.started_utc = dataset::utc_now_iso8601();
      const double load0 = load_average();
      StepResult r = s.run(ctx, resume);
      for (const auto& rel : r.outputs) st.outputs.push_back(record_file(out, rel));
      st.seconds = since(t0);
      st.finished_utc = dataset::utc_now_iso8601();
      st.info = std::move(r.info);
      st.info["load_average_start"] = load0;
      st.info["load_average_end"] = load_average();
      write_stamp(stamp_path, st);
      fs::remove(pending_path, ec);
      outcome.seconds = st.seconds;
      log(std::string(head) + " done in " + format_printf("%.1f s", st.seconds) + " (" + s.brief(ctx, st.info) + ")");
      done[name] = std::move(st);
      result.steps.push_back(outcome);
    } catch (const Interrupted&) {
      outcome.seconds = since(t0);
      result.steps.push_back(outcome);
      result.interrupted = true;
      result.interrupted_step = name;
      log(std::string(head) + " stopped by a signal after " + format_printf("%.1f s", outcome.seconds) +
          "; rerun the same command to resume");
      break;
    }
  }
  fs::remove_all(ctx.work, ec);
  result.seconds = since(t_start);
  if (!result.interrupted) {
    result.report = out / "report.md";
    if (const auto f = done.find("figures"); f != done.end())
      for (const auto& o : f->second.outputs) result.figures.push_back(out / o.path);
    int ran = 0;
    for (const auto& o : result.steps) ran += o.ran ? 1 : 0;
    log("pdma pipeline: done in " + format_printf("%.1f s", result.seconds) + " (" + std::to_string(ran) + " of " +
        std::to_string(n) + " steps ran); report " + result.report.string());
  }
  return result;
}

}  // namespace pdma::pipeline
