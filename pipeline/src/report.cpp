// OUT/report.md from the step stamps (report.hpp).
#include "pdma/pipeline/report.hpp"

#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "pdma/core/sha256.hpp"
#include "pdma/core/version.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/simulation/integrator.hpp"

namespace pdma::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string f(const char* format, double v) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

double num(const json& j, const char* key, double fallback = NAN) {
  if (!j.is_object() || !j.contains(key) || !j.at(key).is_number()) return fallback;
  return j.at(key).get<double>();
}

std::string opt_time(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || !j.at(key).is_number()) return "not settled";
  return f("%.3f s", j.at(key).get<double>());
}

std::string first_line_of_file(const char* path, const char* prefix) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(prefix, 0) == 0) {
      const auto colon = line.find(':');
      std::string v = colon == std::string::npos ? line : line.substr(colon + 1);
      while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.erase(v.begin());
      return v;
    }
  return "";
}

const Stamp* find(const ReportContext& c, const std::string& step) {
  for (const auto& s : c.stamps)
    if (s.step == step) return &s;
  return nullptr;
}

std::string set_text(const json& set) {
  std::string s = "{";
  for (std::size_t i = 0; i < set.size(); ++i) s += (i ? ", " : "") + std::string("DG") + std::to_string(set[i].get<int>());
  return s + "}";
}

std::string quote_arg(const std::string& a) {
  if (a.find_first_of(" \t\"'$\\") == std::string::npos) return a;
  return "'" + a + "'";
}

}  // namespace

std::string machine_description() {
  char host[256] = "?";
  (void)gethostname(host, sizeof host - 1);
  struct utsname u {};
  std::string os = "?";
  if (uname(&u) == 0) os = std::string(u.sysname) + " " + u.release + " " + u.machine;
  std::string cpu = first_line_of_file("/proc/cpuinfo", "model name");
  if (cpu.empty()) cpu = "unknown CPU";
  std::string mem = first_line_of_file("/proc/meminfo", "MemTotal");
  double gib = NAN;
  if (!mem.empty()) gib = std::strtod(mem.c_str(), nullptr) / (1024.0 * 1024.0);
  return std::string(host) + ", " + os + ", " + cpu + ", " + std::to_string(std::thread::hardware_concurrency()) +
         " logical cores, " + f("%.1f GiB", gib);
}

namespace {

/// The decoding, label-margin and latency tables of one evaluation (its stamp's info); `stem`: its files.
void evaluation_tables(std::ostream& o, const json& i, const std::string& stem) {
  o << "| decoding | exact set | cardinality-optimal | feasible (rate >= rho*) | repaired | rate ratio mean | "
       "rate ratio min |\n| --- | --- | --- | --- | --- | --- | --- |\n";
  for (const char* d : {"raw", "certified"}) {
    const json& m = i[d];
    o << "| " << d << " | " << f("%.4f", num(m, "exact_set")) << " | " << f("%.4f", num(m, "cardinality_optimal"))
      << " | " << f("%.4f", num(m, "feasible")) << " | " << f("%.4f", num(m, "repaired")) << " | "
      << f("%.4f", num(m, "rate_ratio_mean")) << " | " << f("%.4f", num(m, "rate_ratio_min")) << " |\n";
  }
  if (const json& lm = i.value("label_margins", json::object()); lm.value("samples", 0LL) > 0) {
    o << "\nLabel margins: how far each label's lambda_min stands above the best other set of its cardinality, "
         "relative (median "
      << f("%.4f", num(lm, "median")) << "; exact ties " << f("%.4f", num(lm, "exact_ties"))
      << "). A small margin is a near-tie that the network must resolve from the Laplacian alone.\n\n"
         "| margin | share of samples | raw exact set | certified exact set |\n| --- | --- | --- | --- |\n";
    double lower = 0;
    for (const json& b : lm["bins"]) {
      const std::string range = b["margin_below"].is_null()
                                    ? ">= " + f("%g", lower)
                                    : "[" + f("%g", lower) + ", " + f("%g", b["margin_below"].get<double>()) + ")";
      o << "| " << range << " | " << f("%.3f", num(b, "samples") / std::max(1.0, num(lm, "samples"))) << " | "
        << f("%.4f", num(b, "raw_exact_set")) << " | " << f("%.4f", num(b, "certified_exact_set")) << " |\n";
      if (!b["margin_below"].is_null()) lower = b["margin_below"].get<double>();
    }
  }
  o << "\nLatency (wall time per decision, one thread, on this machine at the load shown above):\n\n"
       "| | samples | p50 | p99 | mean |\n| --- | --- | --- | --- | --- |\n";
  const std::pair<const char*, const char*> lat[] = {
      {"forward", "network forward pass"},
      {"raw_decision", "raw decision (threshold + check + rate)"},
      {"certified_decision_no_rate", "certified decision, no rate"},
      {"certified_decision", "certified decision with rate"},
      {"exact_solver", "exact solver (pinning::ExactSolver)"},
      {"ga_solver", "GA, the labeller (pinning::GaSolver)"}};
  for (const auto& [key, label] : lat) {
    const json& l = i["latency"].value(key, json::object());
    const bool solver = std::string(key) == "exact_solver" || std::string(key) == "ga_solver";
    if (solver && l.value("samples", 0LL) == 0) continue;  // not timed on this test set
    o << "| " << label << " | " << l.value("samples", 0LL) << " | " << f("%.2f us", num(l, "p50_us")) << " | "
      << f("%.2f us", num(l, "p99_us")) << " | " << f("%.2f us", num(l, "mean_us")) << " |\n";
  }
  o << "\nBatch throughput (certified, with rate): " << f("%.0f", num(i, "batch_decisions_per_s"))
    << " decisions/s. Full report: `" << stem << ".txt`, `" << stem << ".json`.\n\n";
}

}  // namespace

std::string write_report(const ReportContext& c) {
  const PipelineConfig& cfg = *c.config;
  std::ostringstream o;
  double load[3] = {NAN, NAN, NAN};
  (void)getloadavg(load, 3);

  o << "# pdma pipeline report\n\n";
  if (!cfg.description.empty()) o << cfg.description << "\n\n";
  o << "- written: " << dataset::utc_now_iso8601() << " by pdma " << kVersion << "\n";
  o << "- machine: " << machine_description() << "\n";
  o << "- load average when the report was written: " << f("%.2f", load[0]) << ", " << f("%.2f", load[1]) << ", "
    << f("%.2f", load[2]) << " (1, 5, 15 min)\n";
  o << "- command: `" << c.command_line << "`\n";
  o << "- config: `" << cfg.source.string() << "` (SHA-256 of the file " << sha256_hex(c.config_text) << ")\n\n";

  // ---- steps ----
  o << "## Steps\n\n";
  o << "Each output was made by the step below at the time shown; a step whose stamp (config + input hashes) was "
       "up to date was skipped, so times can come from different invocations.\n\n";
  o << "| step | finished (UTC) | wall time | load avg at start | outputs |\n| --- | --- | --- | --- | --- |\n";
  double total = 0;
  for (const auto& s : c.stamps) {
    total += s.seconds;
    std::string outs;
    for (const auto& r : s.outputs) outs += (outs.empty() ? "" : ", ") + std::string("`") + r.path + "`";
    o << "| " << s.step << " | " << s.finished_utc << " | " << f("%.1f s", s.seconds) << " | "
      << f("%.2f", num(s.info, "load_average_start")) << " | " << outs << " |\n";
  }
  o << "| **sum** | | **" << f("%.1f s", total) << "** | | |\n\n";

  // ---- data ----
  o << "## Datasets\n\n";
  o << "| | file | topologies | samples | seed | content SHA-256 | generation wall time | samples/s |\n"
       "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (const char* step : {"dataset", "test_set", "proven_test_set"}) {
    const Stamp* s = find(c, step);
    if (!s) continue;
    const json& i = s->info;
    const std::string which = step;
    o << "| "
      << (which == "dataset" ? "training" : which == "test_set" ? "test (independent seed)" : "test, exact labels")
      << " | `"
      << (s->outputs.empty() ? "" : s->outputs[0].path) << "` | " << i.value("topologies", 0LL) << " | "
      << i.value("samples", 0LL) << " | " << i.value("seed", 0ULL) << " | `" << i.value("content_hash", "")
      << "` | " << f("%.1f s", s->seconds) << (i.value("resumed", false) ? " (resumed)" : "") << " | "
      << f("%.0f", num(i, "samples_per_s")) << " |\n";
  }
  o << "\nTraining dataset config (`" << cfg.dataset_source << "`), canonical:\n\n```json\n"
    << cfg.dataset.to_json().dump() << "\n```\n\nTest set config (`" << cfg.test_set_source
    << "`), canonical:\n\n```json\n" << cfg.test_set.to_json().dump() << "\n```\n\n";
  if (cfg.proven_test_set)
    o << "Test set with exact labels (`" << cfg.proven_test_set_source << "`), canonical:\n\n```json\n"
      << cfg.proven_test_set->to_json().dump() << "\n```\n\n";

  // ---- training ----
  if (const Stamp* s = find(c, "train")) {
    const json& i = s->info;
    o << "## Training\n\n";
    o << "Trainer config (`" << cfg.trainer_source << "`; seed " << cfg.trainer.seed << "):\n\n```json\n"
      << s->config.at("trainer").dump() << "\n```\n\n";
    o << "- samples: " << i.value("samples", 0LL) << " (graphs train / validation / test: "
      << i["graphs"].value("train", 0LL) << " / " << i["graphs"].value("validation", 0LL) << " / "
      << i["graphs"].value("test", 0LL) << ")\n";
    o << "- epochs run: " << i.value("epochs_run", 0) << ", best epoch: " << i.value("best_epoch", 0) << "\n";
    o << "- wall time: " << f("%.1f s", s->seconds) << " (training loop " << f("%.1f s", num(i, "train_seconds"))
      << ", " << f("%.0f", num(i, "train_samples_per_s")) << " samples/s, " << i.value("threads", 0)
      << " threads (0 = all))\n";
    if (i.contains("metrics"))
      for (const char* split : {"validation", "test"})
        if (i["metrics"].contains(split)) {
          const json& m = i["metrics"][split];
          o << "- held-out " << split << " split of the training data: exact-set accuracy "
            << f("%.4f", num(m, "exact_set_accuracy")) << ", bit accuracy " << f("%.4f", num(m, "bit_accuracy"))
            << ", loss " << f("%.5f", num(m, "loss")) << " (" << m.value("samples", 0LL) << " samples)\n";
        }
    o << "\n| epoch | learning rate | train loss | val loss | val exact set | val bit | seconds |\n"
         "| --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& e : i.value("history", json::array()))
      o << "| " << e.value("epoch", 0) << " | " << f("%.2e", num(e, "learning_rate")) << " | "
        << f("%.5f", num(e, "train_loss")) << " | " << f("%.5f", num(e, "val_loss")) << " | "
        << f("%.4f", num(e, "val_exact")) << " | " << f("%.4f", num(e, "val_bit")) << " | "
        << f("%.1f", num(e, "seconds")) << " |\n";
    o << "\nModel: `model/model.json` (self-verifying: SHA-256 and test vectors), history `model/model.history.csv`.\n\n";
  }

  // ---- evaluation ----
  if (const Stamp* s = find(c, "evaluate")) {
    const json& i = s->info;
    const infer::DecideOptions used = infer::resolved(cfg.evaluate.decoder(), cfg.dataset.n_agents);
    o << "## Evaluation on the independent test set\n\n";
    o << "`pdma::trainer::evaluate` on `data/test.h5` (" << i["raw"].value("samples", 0LL)
      << " samples, generator seed " << cfg.test_set.seed << "; the model was trained on seed " << cfg.dataset.seed
      << "). Certified decoding: search budget " << *used.search_budget << ", rate candidates "
      << *used.rate_candidates << ", exchange pairs " << cfg.evaluate.exchange_pairs
      << ", rate swaps " << cfg.evaluate.rate_swaps << " (ending at a gain below " << cfg.evaluate.swap_min_gain
      << ").\n\n";
    evaluation_tables(o, i, "eval/evaluation");
  }
  if (const Stamp* s = find(c, "evaluate_proven")) {
    const json& i = s->info;
    const bool all = i.value("reference", std::string()) == "optimum";
    o << "## Evaluation on the test set with exact labels\n\n";
    o << "`data/test-proven.h5` (" << i["raw"].value("samples", 0LL) << " samples, " << i.value("labels_proven", 0LL)
      << " labels proven optimal; generator seed " << cfg.proven_test_set->seed << "), the same decoding: "
      << (all ? "compared with the true optimum." : "not every label is proven, so compared against the labeller.")
      << "\n\n";
    evaluation_tables(o, i, "eval/evaluation-proven");
  }

  // ---- simulations ----
  bool any_run = false;
  for (const auto& spec : cfg.runs) {
    const Stamp* s = find(c, "run:" + spec.name);
    if (!s) continue;
    if (!any_run) {
      o << "## Time-domain runs\n\nCase `" << cfg.case_file.string()
        << "`, started from its power-flow steady state; CVODE (BDF, Newton, the model's analytic Jacobian; sparse "
           "KLU linear solver above "
        << simulation::kSparseThreshold
        << " states, dense below). Settling: "
           "back within ±1e-4 p.u. of omega_ref (frequency) and ±1e-3 p.u. of V_ref (DG voltages) after each "
           "event; dnn runs embed the model trained above (certified decoding).\n\n";
      o << "| run | scenario | policy | simulated | run wall time | x real time | steps | rhs | Jacobians |\n"
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
      for (const auto& sp : cfg.runs) {
        const Stamp* t = find(c, "run:" + sp.name);
        if (!t) continue;
        const json& i = t->info;
        const json& solver = i["summary"].value("solver", json::object());
        const double sim = num(i, "simulated_s"), wall = num(i, "run_wall_time_s");
        o << "| " << sp.name << " | `" << i.value("scenario", "") << "` | " << i.value("policy", "") << " | "
          << f("%.2f s", sim) << " | " << f("%.2f s", wall) << " | " << f("%.1f", wall > 0 ? sim / wall : NAN)
          << " | " << solver.value("steps", 0LL) << " | " << solver.value("rhs_evals", 0LL) << " | "
          << solver.value("jac_evals", 0LL) << " |\n";
      }
      o << "\n";
      any_run = true;
    }
    const json& sum = s->info["summary"];
    o << "### " << spec.name << " (policy " << s->info.value("policy", "") << ")\n\n";
    o << "| event at | kinds | omega nadir (p.u.) | omega peak (p.u.) | V min / max (p.u.) | settling omega | "
         "settling V | sharing spread max-min mp*P (rel.) | rate in force (1/s) | decay of omega error (1/s) |\n"
         "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& e : sum.value("events", json::array())) {
      std::string kinds;
      for (const auto& k : e.value("kinds", json::array())) kinds += (kinds.empty() ? "" : ", ") + k.get<std::string>();
      const json& d = e.contains("decay_omega") ? e["decay_omega"] : json(nullptr);
      o << "| " << f("%.3f s", num(e, "time")) << " | " << kinds << " | " << f("%.6f", num(e, "omega_nadir")) << " | "
        << f("%.6f", num(e, "omega_peak")) << " | " << f("%.4f", num(e, "V_min")) << " / " << f("%.4f", num(e, "V_max"))
        << " | " << opt_time(e, "settling_time_omega") << " | " << opt_time(e, "settling_time_V") << " | "
        << f("%.2e", num(e, "sharing_spread")) << " (" << f("%.2e", num(e, "sharing_spread_rel")) << ") | "
        << f("%.3f", num(e, "rate_in_force")) << " | " << (d.is_object() ? f("%.3f", num(d, "rate")) : "n/a")
        << " |\n";
    }
    o << "\nDecision events:\n\n| detected | effective | policy | set | rate (1/s) | feasible | latency | links |\n"
         "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& d : sum.value("decisions", json::array()))
      o << "| " << f("%.3f s", num(d, "time")) << " | " << f("%.3f s", num(d, "effective_time")) << " | "
        << d.value("policy", "") << " | " << set_text(d.value("set", json::array())) << " | "
        << f("%.4f", num(d, "rate")) << " | " << (d.value("feasible", false) ? "yes" : "**no**") << " | "
        << f("%.1f us", num(d, "latency_us")) << " | " << d.value("n_links", 0) << " |\n";
    if (const Stamp* fig = find(c, "figures")) {
      o << "\n";
      for (const auto& r : fig->outputs) {
        const std::string stem = fs::path(r.path).stem().string();
        if (stem == spec.name + "-fig7")
          o << "![" << spec.name << ": DG frequencies, voltages and mp*P (Fig. 7)](" << r.path << ")\n\n";
        else if (stem == spec.name + "-fig6")
          o << "![" << spec.name << ": communication graph stages with the pinned DGs (Fig. 6)](" << r.path << ")\n\n";
      }
    }
    o << "\nRun file `runs/" << spec.name << ".h5`, summary `runs/" << spec.name << ".summary.json`.\n\n";
  }

  // Policy comparison: settling times per event, side by side.
  if (cfg.runs.size() > 1) {
    std::map<std::string, std::vector<std::string>> by_scenario;
    for (const auto& spec : cfg.runs) by_scenario[spec.scenario.string()].push_back(spec.name);
    for (const auto& [scenario, runs] : by_scenario) {
      if (runs.size() < 2) continue;
      o << "### Policies compared on `" << scenario << "`: settling time of the frequency after each event\n\n| event at |";
      for (const auto& r : runs) o << " " << r << " |";
      o << "\n| --- |";
      for (std::size_t k = 0; k < runs.size(); ++k) o << " --- |";
      o << "\n";
      const Stamp* first = find(c, "run:" + runs[0]);
      if (!first) continue;
      const json events = first->info["summary"].value("events", json::array());
      for (std::size_t e = 0; e < events.size(); ++e) {
        o << "| " << f("%.3f s", num(events[e], "time")) << " |";
        for (const auto& r : runs) {
          const Stamp* t = find(c, "run:" + r);
          const json ev = t ? t->info["summary"].value("events", json::array()) : json::array();
          o << " " << (e < ev.size() ? opt_time(ev[e], "settling_time_omega") : "n/a") << " ("
            << (e < ev.size() ? f("%.2f", num(ev[e], "rate_in_force")) : "n/a") << " 1/s) |";
        }
        o << "\n";
      }
      o << "\n";
    }
  }

  // ---- reproduce ----
  o << "## Reproduce\n\nThe whole job: `" << c.command_line
    << "` (steps whose stamps are up to date are skipped; `--force` reruns all). The same steps by hand, from "
       "the output folder (relative paths of inputs as seen from where the pipeline ran):\n\n```sh\n";
  o << "pdma generate --config " << quote_arg(cfg.dataset_source == "inline" ? "DATASET.json" : cfg.dataset_source)
    << " --out data/train.h5\n";
  o << "pdma generate --config " << quote_arg(cfg.test_set_source == "inline" ? "TEST.json" : cfg.test_set_source)
    << " --out data/test.h5\n";
  if (cfg.proven_test_set)
    o << "pdma generate --config "
      << quote_arg(cfg.proven_test_set_source == "inline" ? "PROVEN_TEST.json" : cfg.proven_test_set_source)
      << " --out data/test-proven.h5\n";
  o << "pdma train --data data/train.h5 --config "
    << quote_arg(cfg.trainer_source == "inline" ? "TRAINER.json" : cfg.trainer_source)
    << " --out model/model.json\n";
  // Only the settings that differ from the decoder's defaults for this N (the command's own defaults).
  std::ostringstream eo;
  const infer::DecideOptions defaults = infer::resolved({}, cfg.dataset.n_agents);
  if (cfg.evaluate.search_budget && cfg.evaluate.search_budget != defaults.search_budget)
    eo << " --search-budget " << *cfg.evaluate.search_budget;
  if (cfg.evaluate.rate_candidates && cfg.evaluate.rate_candidates != defaults.rate_candidates)
    eo << " --rate-candidates " << *cfg.evaluate.rate_candidates;
  if (cfg.evaluate.exchange_pairs != defaults.exchange_pairs)
    eo << " --exchange-pairs " << cfg.evaluate.exchange_pairs;
  if (cfg.evaluate.rate_swaps != defaults.rate_swaps) eo << " --rate-swaps " << cfg.evaluate.rate_swaps;
  if (cfg.evaluate.swap_min_gain != defaults.swap_min_gain) eo << " --swap-min-gain " << cfg.evaluate.swap_min_gain;
  if (cfg.evaluate.max_samples) eo << " --max-samples " << cfg.evaluate.max_samples;
  eo << " --latency-samples " << cfg.evaluate.latency_samples << " --solver-samples " << cfg.evaluate.solver_samples
     << " --ga-samples " << cfg.evaluate.ga_samples;
  if (cfg.evaluate.solver_time_limit != trainer::EvaluateOptions{}.solver_time_limit)
    eo << " --solver-time-limit " << cfg.evaluate.solver_time_limit;
  o << "pdma evaluate --model model/model.json --data data/test.h5" << eo.str() << "\n";
  if (cfg.proven_test_set)
    o << "pdma evaluate --model model/model.json --data data/test-proven.h5" << eo.str() << "\n";
  for (const auto& spec : cfg.runs) {
    const Stamp* s = find(c, "run:" + spec.name);
    const std::string policy = s ? s->info.value("policy", "") : "";
    o << "pdma simulate --case " << quote_arg(cfg.case_file.string()) << " --scenario "
      << quote_arg(spec.scenario.string()) << " --out runs/" << spec.name << ".h5";
    if (!policy.empty()) o << " --policy " << policy;
    if (policy == "dnn") o << " --model model/model.json";
    if (cfg.until > 0) o << " --until " << cfg.until;
    o << "\n";
    if (cfg.figures) o << "pdma plot runs/" << spec.name << ".h5 --out figures\n";
  }
  o << "```\n\n(DATASET.json, TEST.json" << (cfg.proven_test_set ? ", PROVEN_TEST.json" : "")
    << ", TRAINER.json: the inline configs shown above, when the pipeline config gives them inline.) Seeds: "
       "training dataset "
    << cfg.dataset.seed << ", test set " << cfg.test_set.seed;
  if (cfg.proven_test_set) o << ", test set with exact labels " << cfg.proven_test_set->seed;
  o << ", trainer " << cfg.trainer.seed << "; scenario seeds are in the scenario files.\n\n";
  o << "Pipeline config as written:\n\n```json\n" << c.config_text << (c.config_text.empty() || c.config_text.back() == '\n' ? "" : "\n")
    << "```\n";
  return o.str();
}

}  // namespace pdma::pipeline
