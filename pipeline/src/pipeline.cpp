// The pipeline's steps and their scheduling (pipeline.hpp, docs/pipeline.md).
#include "pdma/pipeline/pipeline.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <stdexcept>

#include "pdma/core/error.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/generator/generate.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pipeline/report.hpp"
#include "pdma/pipeline/stamp.hpp"
#include "pdma/simulation/plot.hpp"
#include "pdma/simulation/run_file.hpp"
#include "pdma/simulation/simulate.hpp"
#include "pdma/trainer/evaluate.hpp"
#include "pdma/trainer/trainer.hpp"

namespace pdma::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// Thrown at a safe point once PipelineOptions::stop is set.
struct Interrupted {};

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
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

struct StepResult {
  json info;
  std::vector<std::string> outputs;  ///< relative to OUT, already committed
};

struct Step {
  std::string name;
  json config;
  std::function<json()> inputs;  ///< evaluated when the step is reached (upstream stamps known)
  std::function<StepResult(bool resume)> run;
  std::function<std::string(const json& info)> brief;  ///< one-line summary of a finished step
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

std::string read_text(const fs::path& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (!f) return "";
  std::string s;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, n);
  std::fclose(f);
  return s;
}

}  // namespace

std::vector<std::string> step_names(const PipelineConfig& config) {
  std::vector<std::string> n = {"dataset", "test_set", "train", "evaluate"};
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
  auto stopping = [&] { return opt.stop != nullptr && opt.stop->load(); };
  auto check_stop = [&] {
    if (stopping()) throw Interrupted{};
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
  const fs::path work = out / ".work";  // in-progress outputs; renamed into place when complete
  fs::remove_all(work, ec);
  fs::create_directories(work);
  const fs::path stamps = out / "stamps";
  fs::create_directories(stamps);

  std::map<std::string, Stamp> done;  // stamps of the steps finished or verified so far
  auto output_hash = [&](const std::string& step, const std::string& rel) -> std::string {
    for (const auto& o : done.at(step).outputs)
      if (o.path == rel) return o.sha256;
    throw std::logic_error("pipeline: step " + step + " has no output " + rel);
  };
  // A dataset is passed on by its content hash (the data, not the attributes such as created_utc), so a dataset
  // regenerated with the same config does not make the training stale.
  auto dataset_hash = [&](const std::string& step) { return done.at(step).info.at("content_hash").get<std::string>(); };

  const std::string train_file = "data/train.h5", test_file = "data/test.h5";
  const std::string model_file = "model/model.json", history_file = "model/model.history.csv";

  // ---- dataset / test set: pdma::generator, resumable inside the step ----
  auto generation_step = [&](const std::string& name, const generator::GeneratorConfig& gc, const std::string& rel) {
    Step s;
    s.name = name;
    s.config = {{"generator", gc.to_json()}};
    s.inputs = [] { return json::object(); };
    s.run = [&, name, gc, rel](bool resume) {
      const fs::path file = out / rel;
      fs::create_directories(file.parent_path());
      if (!resume) {
        fs::remove_all(file.string() + ".parts");
        fs::remove(file);
      }
      generator::RunOptions ro;
      ro.out = file;
      ro.threads = threads;
      ro.resume = resume;
      ro.force = !resume;
      ro.stop = opt.stop;
      ro.progress_interval_s = 10.0;
      ro.on_progress = [&, name](const generator::Progress& p) {
        if (p.topologies_done <= 0 || p.topologies_done >= p.n_topologies) return;
        char line[200];
        std::snprintf(line, sizeof line, "      %s: %lld/%lld topologies, %lld samples, %.0f samples/s", name.c_str(),
                      static_cast<long long>(p.topologies_done), static_cast<long long>(p.n_topologies),
                      static_cast<long long>(p.samples_done), p.samples_per_s);
        log(line);
      };
      const generator::RunSummary g = generator::run_generation(gc, ro);
      if (g.interrupted || !g.complete) throw Interrupted{};
      StepResult r;
      r.outputs = {rel};
      r.info = {{"samples", g.samples},
                {"topologies", gc.n_topologies},
                {"seed", gc.seed},
                {"content_hash", g.content_hash},
                {"generator_seconds", g.seconds},
                {"samples_per_s", g.samples_per_s},
                {"samples_this_run", g.samples_this_run},
                {"resumed", resume},
                {"threads", g.threads}};
      return r;
    };
    s.brief = [](const json& i) {
      return std::to_string(i.at("samples").get<long long>()) + " samples, seed " +
             std::to_string(i.at("seed").get<unsigned long long>());
    };
    return s;
  };

  std::vector<Step> steps;
  steps.push_back(generation_step("dataset", cfg.dataset, train_file));
  steps.push_back(generation_step("test_set", cfg.test_set, test_file));

  // ---- training: pdma::trainer ----
  {
    Step s;
    s.name = "train";
    s.config = {{"trainer", cfg.trainer.to_json()}};
    s.config["trainer"].erase("threads");  // the model does not depend on the thread count
    s.inputs = [&] { return json{{"dataset", dataset_hash("dataset")}}; };
    s.run = [&](bool resume) {
      const trainer::TrainingData data = trainer::load_dataset(out / train_file, cfg.trainer.max_samples);
      trainer::TrainerConfig tc = cfg.trainer;
      tc.threads = threads;
      log("      train: " + std::to_string(data.size()) + " samples of N = " + std::to_string(data.n_agents));
      const trainer::ProgressFn progress = [&](const trainer::EpochLog& e) {
        char line[200];
        std::snprintf(line, sizeof line,
                      "      epoch %3d/%d  loss %.5f  val_loss %.5f  val_exact %.4f  %.1f s  %.0f samples/s", e.epoch,
                      tc.epochs, e.train_loss, e.val_loss, e.val_exact, e.seconds, e.samples_per_s);
        log(line);
      };
      // Checkpointed after every epoch and when stopped (after the current mini-batch); a rerun of the same step
      // continues from it (byte-identical to an uninterrupted run with the same thread count).
      trainer::TrainControl control;
      control.checkpoint = stamps / "train.checkpoint";
      control.resume = resume && fs::exists(control.checkpoint, ec);
      if (!resume) fs::remove(control.checkpoint, ec);
      control.stop = opt.stop;
      if (control.resume) log("      train: resuming from " + control.checkpoint.string());
      const trainer::TrainResult tr = trainer::train(data, tc, progress, control);
      if (tr.interrupted) throw Interrupted{};
      const fs::path wm = work / "model.json", wh = work / "model.history.csv";
      infer::save_model(tr.model, wm);
      trainer::write_history_csv(tr.history, wh);
      (void)infer::load_model(wm);  // the written file verifies itself (hash, test vectors)
      commit_file(wh, out / history_file);
      commit_file(wm, out / model_file);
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
      r.outputs = {model_file, history_file};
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
                {"threads", threads},
                {"resumed", tr.resumed},
                {"history", history}};
      return r;
    };
    s.brief = [](const json& i) {
      return std::to_string(i.at("epochs_run").get<int>()) + " epochs (best " +
             std::to_string(i.at("best_epoch").get<int>()) + ")";
    };
    steps.push_back(std::move(s));
  }

  // ---- evaluation on the independent test set ----
  {
    Step s;
    s.name = "evaluate";
    s.config = {{"max_samples", cfg.evaluate.max_samples},
                {"latency_samples", cfg.evaluate.latency_samples},
                {"solver_samples", cfg.evaluate.solver_samples},
                {"search_budget", cfg.evaluate.search_budget},
                {"rate_candidates", cfg.evaluate.rate_candidates}};
    s.inputs = [&] {
      return json{{"model", output_hash("train", model_file)}, {"test_set", dataset_hash("test_set")}};
    };
    s.run = [&](bool) {
      const infer::Model model = infer::load_model(out / model_file);
      const trainer::TrainingData data = trainer::load_dataset(out / test_file, cfg.evaluate.max_samples);
      trainer::EvaluateOptions eo;
      eo.max_samples = cfg.evaluate.max_samples;
      eo.latency_samples = cfg.evaluate.latency_samples;
      eo.solver_samples = cfg.evaluate.solver_samples;
      eo.certified.search_budget = cfg.evaluate.search_budget;
      eo.certified.rate_candidates = cfg.evaluate.rate_candidates;
      const trainer::EvaluationReport er = trainer::evaluate(model, data, eo);
      const json j = trainer::to_json(er);
      write_file_atomic(out / "eval/evaluation.json", j.dump(2) + "\n");
      write_file_atomic(out / "eval/evaluation.txt", trainer::to_text(er));
      StepResult r;
      r.outputs = {"eval/evaluation.json", "eval/evaluation.txt"};
      r.info = j;
      return r;
    };
    s.brief = [](const json& i) {
      return "certified feasible " + fmt("%.4f", i.at("certified").at("feasible").get<double>()) +
             ", raw exact set " + fmt("%.4f", i.at("raw").at("exact_set").get<double>());
    };
    steps.push_back(std::move(s));
  }

  // ---- time-domain runs (pdma::simulation::simulate) ----
  for (const RunSpec& spec : cfg.runs) {
    const simulation::Scenario sc = simulation::read_scenario_file(spec.scenario);
    const simulation::PolicyKind policy = spec.policy.value_or(sc.policy.kind);
    const bool dnn = policy == simulation::PolicyKind::dnn;
    Step s;
    s.name = "run:" + spec.name;
    s.config = {{"name", spec.name},
                {"policy", std::string(simulation::to_string(policy))},
                {"until", cfg.until},
                {"start", "powerflow"}};
    s.inputs = [&, spec, dnn] {
      json in = {{"case", file_sha256(cfg.case_file)}, {"scenario", file_sha256(spec.scenario)}};
      if (dnn) in["model"] = output_hash("train", model_file);  // the freshly trained model, not the scenario's
      return in;
    };
    s.run = [&, spec, dnn, policy](bool) {
      simulation::SimulateOptions so;
      so.case_path = cfg.case_file;
      so.scenario_path = spec.scenario;
      so.out = work / (spec.name + ".h5");
      so.policy = policy;
      if (dnn) so.model = std::make_shared<const infer::Model>(infer::load_model(out / model_file));
      so.until = cfg.until;
      so.write_summary = false;  // written below, next to the committed run file
      so.stop = opt.stop;
      so.log = [&](const std::string& line) { log("      " + line); };
      simulation::SimulateReport rep;
      try {
        rep = simulation::simulate(so);
      } catch (const simulation::SolverError&) {
        // Keep what the solver reached for diagnosis, outside the stamped outputs.
        if (fs::exists(so.out, ec)) {
          fs::create_directories(out / "runs");
          fs::rename(so.out, out / "runs" / (spec.name + ".failed.h5"), ec);
          if (!ec) log("      the run up to the failure: " + (out / "runs" / (spec.name + ".failed.h5")).string());
        }
        throw;
      }
      if (rep.interrupted) throw Interrupted{};
      if (!rep.complete) throw std::runtime_error("run " + spec.name + " stopped before its end time");
      const std::string h5 = "runs/" + spec.name + ".h5", sum = "runs/" + spec.name + ".summary.json";
      json summary = simulation::to_json(rep.summary);
      write_file_atomic(out / sum, summary.dump(1) + "\n");
      commit_file(rep.run_path, out / h5);
      StepResult r;
      r.outputs = {h5, sum};
      r.info = {{"case", rep.case_name},
                {"policy", std::string(simulation::to_string(rep.policy))},
                {"scenario", spec.scenario.string()},
                {"simulated_s", rep.simulated_s},
                {"run_wall_time_s", rep.result.wall_time_s},
                {"samples", rep.result.samples},
                {"segments", rep.result.segments},
                {"summary", summary}};
      return r;
    };
    s.brief = [](const json& i) {
      const double sim = i.at("simulated_s").get<double>(), wall = i.at("run_wall_time_s").get<double>();
      return fmt("%.2f s simulated", sim) + fmt(" in %.2f s wall", wall) +
             (wall > 0 ? fmt(" (%.1fx real time)", sim / wall) : std::string());
    };
    steps.push_back(std::move(s));
  }

  // ---- figures (gnuplot through pdma::simulation::plot_run) ----
  if (cfg.figures && !cfg.runs.empty()) {
    Step s;
    s.name = "figures";
    json names_json = json::array();
    for (const auto& r : cfg.runs) names_json.push_back(r.name);
    s.config = {{"runs", names_json}};
    s.inputs = [&] {
      json in = json::object();
      for (const auto& r : cfg.runs) in["run:" + r.name] = output_hash("run:" + r.name, "runs/" + r.name + ".h5");
      return in;
    };
    s.run = [&](bool) {
      (void)simulation::find_gnuplot();  // a clear message when gnuplot is missing
      StepResult r;
      const fs::path tmp = work / "figures";
      for (const auto& spec : cfg.runs) {
        check_stop();
        const simulation::RunData data = simulation::read_run(out / "runs" / (spec.name + ".h5"));
        for (const fs::path& f : simulation::plot_run(data, tmp, spec.name)) {
          const std::string rel = "figures/" + f.filename().string();
          commit_file(f, out / rel);
          r.outputs.push_back(rel);
        }
      }
      r.info = {{"files", r.outputs}};
      return r;
    };
    s.brief = [](const json& i) { return std::to_string(i.at("files").size()) + " PNG files"; };
    steps.push_back(std::move(s));
  }

  // ---- report ----
  {
    Step s;
    s.name = "report";
    s.config = {{"pipeline", cfg.to_json()}};
    s.inputs = [&] {
      json in = json::object();
      for (const auto& [name, st] : done) {
        std::string outs = st.key;
        for (const auto& o : st.outputs) outs += o.sha256;
        in[name] = sha256_hex(outs);
      }
      return in;
    };
    s.run = [&](bool) {
      std::vector<Stamp> ordered;
      for (const auto& n : names)
        if (n != "report") ordered.push_back(done.at(n));
      ReportContext rc;
      rc.config = &cfg;
      rc.stamps = ordered;
      rc.out_dir = out;
      rc.command_line = opt.command_line;
      rc.config_text = read_text(cfg.source);
      write_file_atomic(out / "report.md", write_report(rc));
      StepResult r;
      r.outputs = {"report.md"};
      r.info = json::object();
      return r;
    };
    s.brief = [&](const json&) { return (out / "report.md").string(); };
    steps.push_back(std::move(s));
  }

  PipelineResult result;
  const int n = static_cast<int>(steps.size());
  log("pdma pipeline: " + std::to_string(n) + " steps, config " + cfg.source.string() + ", output " + out.string() +
      ", " + (threads > 0 ? std::to_string(threads) : std::string("all")) + " threads");
  for (int i = 0; i < n; ++i) {
    Step& s = steps[i];
    char head[96];
    std::snprintf(head, sizeof head, "[%d/%d] %-16s", i + 1, n, s.name.c_str());
    StepOutcome outcome;
    outcome.name = s.name;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      check_stop();
      const json inputs = s.inputs();
      const std::string key = step_key(s.name, s.config, inputs);
      std::string file_name = s.name;
      std::replace(file_name.begin(), file_name.end(), ':', '-');
      const fs::path stamp_path = stamps / (file_name + ".json"), pending_path = stamps / (file_name + ".pending");
      const std::optional<Stamp> old = read_stamp(stamp_path);
      const bool forced = opt.force || std::find(opt.rerun.begin(), opt.rerun.end(), s.name) != opt.rerun.end();
      std::string reason;
      if (forced) reason = "forced";
      else if (!old) reason = "no stamp";
      else if (old->key != key) reason = why_stale(*old, s.config, inputs);
      else
        for (const auto& o : old->outputs)
          if (reason = output_change(out, o); !reason.empty()) break;
      if (reason.empty()) {
        outcome.seconds = since(t0);
        log(std::string(head) + " up to date (" + s.brief(old->info) + "; made " + old->finished_utc + " in " +
            fmt("%.1f s", old->seconds) + ")");
        done[s.name] = *old;
        result.steps.push_back(outcome);
        continue;
      }
      // A pending marker with this key means an earlier invocation was stopped inside this very step: resume it.
      const bool resume = !forced && fs::exists(pending_path, ec) && read_text(pending_path) == key;
      log(std::string(head) + " running (" + reason + (resume ? "; resuming" : "") + ")");
      outcome.ran = true;
      outcome.reason = reason;
      write_file_atomic(pending_path, key);
      fs::remove(stamp_path, ec);
      Stamp st;
      st.step = s.name;
      st.key = key;
      st.config = s.config;
      st.inputs = inputs;
      st.started_utc = dataset::utc_now_iso8601();
      const double load0 = load_average();
      StepResult r = s.run(resume);
      for (const auto& rel : r.outputs) st.outputs.push_back(record_file(out, rel));
      st.seconds = since(t0);
      st.finished_utc = dataset::utc_now_iso8601();
      st.info = std::move(r.info);
      st.info["load_average_start"] = load0;
      st.info["load_average_end"] = load_average();
      write_stamp(stamp_path, st);
      fs::remove(pending_path, ec);
      outcome.seconds = st.seconds;
      log(std::string(head) + " done in " + fmt("%.1f s", st.seconds) + " (" + s.brief(st.info) + ")");
      done[s.name] = std::move(st);
      result.steps.push_back(outcome);
    } catch (const Interrupted&) {
      outcome.seconds = since(t0);
      result.steps.push_back(outcome);
      result.interrupted = true;
      result.interrupted_step = s.name;
      log(std::string(head) + " stopped by a signal after " + fmt("%.1f s", outcome.seconds) +
          "; rerun the same command to resume");
      break;
    }
  }
  fs::remove_all(work, ec);
  result.seconds = since(t_start);
  if (!result.interrupted) {
    result.report = out / "report.md";
    int ran = 0;
    for (const auto& o : result.steps) ran += o.ran ? 1 : 0;
    log("pdma pipeline: done in " + fmt("%.1f s", result.seconds) + " (" + std::to_string(ran) + " of " +
        std::to_string(n) + " steps ran); report " + result.report.string());
  }
  return result;
}

}  // namespace pdma::pipeline
