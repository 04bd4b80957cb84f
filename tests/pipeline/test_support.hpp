// Helpers of the `pdma pipeline` tests: scratch folders, running the CLI, tiny configs, step statuses, spawning.
#pragma once

#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "../common/process.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pipeline/config.hpp"
#include "pdma/pipeline/stamp.hpp"
#include "pdma/simulation/run_file.hpp"

namespace pipeline_test {

namespace fs = std::filesystem;
using nlohmann::json;

inline const std::string kRoot = PDMA_SOURCE_DIR;

inline fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(PDMA_TEST_TMP) / ("pipeline_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

/// Runs the pdma command; returns the exit code and the combined stdout + stderr.
inline int run(const std::string& args, std::string* output, const fs::path& dir) {
  const fs::path log = dir / ("cli_" + std::to_string(::getpid()) + ".txt");
  const int rc = std::system((std::string(PDMA_EXE) + " " + args + " > " + log.string() + " 2>&1").c_str());
  if (output) *output = slurp(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/// A tiny pipeline: N = 10 (the DG count of mg38, so the dnn policy can use the model), 30 + 8 topologies,
/// one small epoch. `runs` adds time-domain runs cut short at `until` seconds.
inline json tiny_config(bool runs, double until = 0.3) {
  json c = {
      {"format", "pdma-pipeline"},
      {"version", 1},
      {"description", "test"},
      {"threads", 2},
      {"dataset", {{"config", {{"n_agents", 10}, {"topology", {{"model", "watts_strogatz"}, {"k", 4}, {"p", 0.2}}},
                               {"n_topologies", 30}, {"disruption", {{"include_disconnected", true}}},
                               {"labeler", "exact"}, {"seed", 11}, {"chunk_size", 10}}}}},
      {"test_set", {{"config", {{"n_agents", 10}, {"topology", {{"model", "watts_strogatz"}, {"k", 4}, {"p", 0.2}}},
                                {"n_topologies", 8}, {"labeler", "exact"}, {"seed", 12}}}}},
      {"train", {{"config", {{"hidden", {16}}, {"epochs", 1}, {"batch_size", 64}, {"seed", 3},
                             {"early_stopping", {{"metric", "val_exact"}, {"patience", 0}}},
                             {"split", {{"validation", 0.2}, {"test", 0.1}}}}}}},
      {"evaluate", {{"latency_samples", 20}, {"solver_samples", 10}}}};
  if (runs)
    c["simulation"] = {{"case", kRoot + "/cases/mg38.json"},
                       {"until", until},
                       {"figures", true},
                       {"runs", {{{"name", "case1"}, {"scenario", kRoot + "/cases/scenarios/case1.json"}},
                                 {{"name", "case2-dnn"}, {"scenario", kRoot + "/cases/scenarios/case2.json"},
                                  {"policy", "dnn"}}}}};
  return c;
}

inline fs::path write_config(const fs::path& dir, const json& c, const std::string& name = "pipeline.json") {
  const fs::path p = dir / name;
  write(p, c.dump(2));
  return p;
}

inline std::string pipeline_args(const fs::path& cfg, const fs::path& out, const std::string& extra = "") {
  return "pipeline --config " + cfg.string() + " --out " + out.string() + " " + extra;
}

/// The step lines "[i/n] NAME  up to date|running (...)" of a pipeline's output, as NAME -> status. (Parsed by
/// hand: std::regex draws GCC 12 -Wmaybe-uninitialized false positives.)
inline std::map<std::string, std::string> statuses(const std::string& output) {
  std::map<std::string, std::string> m;
  std::istringstream lines(output);
  for (std::string l; std::getline(lines, l);) {
    const auto open = l.find('[');
    const auto slash = l.find('/', open);
    const auto close = l.find("] ", slash);
    if (open == std::string::npos || slash == std::string::npos || close == std::string::npos) continue;
    const auto digits = [&](std::size_t a, std::size_t b) {
      return b > a && l.find_first_not_of("0123456789", a) >= b;
    };
    if (!digits(open + 1, slash) || !digits(slash + 1, close)) continue;
    std::istringstream rest(l.substr(close + 2));
    std::string name, tail;
    rest >> name >> std::ws;
    std::getline(rest, tail);
    if (tail.rfind("up to date", 0) == 0) m[name] = "up to date";
    else if (tail.rfind("running (", 0) == 0 && tail.find(')') != std::string::npos)
      m[name] = "running: " + tail.substr(9, tail.find(')') - 9);
  }
  return m;
}

/// Starts `args` (args[0] the program) with stdout and stderr appended to `log`.
inline pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  return pdma::test_process::spawn(args, log, {}, pdma::test_process::Output::append);
}

/// Reaps the child: its exit code, or 128 + the signal that ended it.
inline int wait_exit(pid_t pid) { return pdma::test_process::wait_for(pid).status(); }

/// Waits until `pred` holds (true), or the child exits first or 120 s pass (false); the child is not reaped.
template <class Pred> inline bool wait_for(pid_t pid, Pred pred) { return pdma::test_process::wait_until(pid, pred); }

inline std::string content_hash(const fs::path& h5) { return pdma::dataset::DatasetReader(h5).content_hash(); }

}  // namespace pipeline_test

