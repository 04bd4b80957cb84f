// `pdma pipeline` end to end on tiny configs: outputs against independent runs of the parts, skipping of up-to-date
// steps (stamps), reruns after a stale input / modified output / --force, SIGTERM and SIGKILL followed by a resume,
// and bad configs (exit 2, message naming the file and the field).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "pdma/generator/dataset.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pipeline/config.hpp"
#include "pdma/pipeline/stamp.hpp"
#include "pdma/simulation/run_file.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kRoot = PDMA_SOURCE_DIR;

fs::path scratch(const std::string& name) {
  const fs::path d = fs::path(PDMA_TEST_TMP) / ("pipeline_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

/// Runs the pdma command; returns the exit code and the combined stdout + stderr.
int run(const std::string& args, std::string* output, const fs::path& dir) {
  const fs::path log = dir / ("cli_" + std::to_string(::getpid()) + ".txt");
  const int rc = std::system((std::string(PDMA_EXE) + " " + args + " > " + log.string() + " 2>&1").c_str());
  if (output) *output = slurp(log);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/// A tiny pipeline: N = 10 (the DG count of mg38, so the dnn policy can use the model), 30 + 8 topologies,
/// one small epoch. `runs` adds time-domain runs cut short at `until` seconds.
json tiny_config(bool runs, double until = 0.3) {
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

fs::path write_config(const fs::path& dir, const json& c, const std::string& name = "pipeline.json") {
  const fs::path p = dir / name;
  write(p, c.dump(2));
  return p;
}

std::string pipeline_args(const fs::path& cfg, const fs::path& out, const std::string& extra = "") {
  return "pipeline --config " + cfg.string() + " --out " + out.string() + " " + extra;
}

/// The step lines "[i/n] NAME  up to date|running (...)" of a pipeline's output, as NAME -> status.
std::map<std::string, std::string> statuses(const std::string& output) {
  std::map<std::string, std::string> m;
  const std::regex line(R"(\[\d+/\d+\] (\S+)\s+(up to date|running \(([^)]*)\)))");
  for (auto it = std::sregex_iterator(output.begin(), output.end(), line); it != std::sregex_iterator(); ++it)
    m[(*it)[1]] = (*it)[2] == "up to date" ? "up to date" : "running: " + (*it)[3].str();
  return m;
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, PDMA_EXE, &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/// Waits until `pred` holds or the child exits (false) or 120 s pass.
template <class Pred> bool wait_for(pid_t pid, Pred pred) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

std::string content_hash(const fs::path& h5) { return pdma::dataset::DatasetReader(h5).content_hash(); }

}  // namespace

// The data and model steps against the parts run by hand; then every step is skipped on a rerun, and exactly the
// steps downstream of a changed input, a modified output or --rerun run again.
TEST(Pipeline, StampsSkipUpToDateStepsAndRerunStaleOnes) {
  const fs::path dir = scratch("stamps");
  const fs::path out = dir / "out";
  const json cfg_json = tiny_config(false);
  const fs::path cfg = write_config(dir, cfg_json);
  std::string o;
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  auto st = statuses(o);
  for (const char* s : {"dataset", "test_set", "train", "evaluate", "report"}) EXPECT_EQ(st[s], "running: no stamp") << s;

  // Independent expectation: the dataset equals `pdma generate` on the same config (content hash), the model file
  // verifies itself and was trained on that dataset.
  write(dir / "gen.json", cfg_json["dataset"]["config"].dump());
  std::string g;
  ASSERT_EQ(run("generate --quiet --config " + (dir / "gen.json").string() + " --out " + (dir / "gen.h5").string(), &g,
                dir), 0) << g;
  EXPECT_EQ(content_hash(out / "data/train.h5"), content_hash(dir / "gen.h5"));
  EXPECT_NE(content_hash(out / "data/test.h5"), content_hash(dir / "gen.h5"));
  const pdma::infer::Model model = pdma::infer::load_model(out / "model/model.json");
  EXPECT_EQ(model.n_agents(), 10);
  EXPECT_EQ(model.training().at("dataset").at("sha256").get<std::string>(), content_hash(dir / "gen.h5"));
  // ... and the model file is byte for byte what `pdma train` makes of that data (same name "train", same seed).
  fs::create_directories(dir / "ref");
  fs::copy_file(dir / "gen.h5", dir / "ref/train.h5");
  write(dir / "trainer.json", cfg_json["train"]["config"].dump());
  ASSERT_EQ(run("train --quiet --threads 1 --data " + (dir / "ref/train.h5").string() + " --config " +
                    (dir / "trainer.json").string() + " --out " + (dir / "ref/model.json").string(), &g, dir), 0) << g;
  EXPECT_EQ(slurp(out / "model/model.json"), slurp(dir / "ref/model.json"));
  const json eval = json::parse(slurp(out / "eval/evaluation.json"));
  EXPECT_EQ(eval.at("certified").at("feasible").get<double>(), 1.0);  // certified decoding always meets rho*
  EXPECT_EQ(eval.at("raw").at("samples").get<long>(), pdma::dataset::DatasetReader(out / "data/test.h5").n_samples());
  const std::string report = slurp(out / "report.md");
  EXPECT_NE(report.find("## Evaluation on the independent test set"), std::string::npos);
  EXPECT_NE(report.find("| training | `data/train.h5` | 30 |"), std::string::npos) << report;
  EXPECT_EQ(fs::exists(out / ".work"), false);

  // Rerun: everything up to date, no output touched.
  const auto mtime = fs::last_write_time(out / "model/model.json");
  const auto report_mtime = fs::last_write_time(out / "report.md");
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  st = statuses(o);
  ASSERT_EQ(st.size(), 5u) << o;
  for (const auto& [step, status] : st) EXPECT_EQ(status, "up to date") << step;
  EXPECT_EQ(fs::last_write_time(out / "model/model.json"), mtime);
  EXPECT_EQ(fs::last_write_time(out / "report.md"), report_mtime);

  // A new mtime with the same bytes is still up to date (decided by content, not by mtime).
  fs::last_write_time(out / "eval/evaluation.txt", fs::file_time_type::clock::now());
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  EXPECT_EQ(statuses(o)["evaluate"], "up to date") << o;

  // Stale input: another trainer seed retrains; the data steps stay, the evaluation and the report follow.
  json changed = cfg_json;
  changed["train"]["config"]["seed"] = 4;
  write_config(dir, changed);
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  st = statuses(o);
  EXPECT_EQ(st["dataset"], "up to date");
  EXPECT_EQ(st["test_set"], "up to date");
  EXPECT_EQ(st["train"], "running: config changed");
  EXPECT_EQ(st["evaluate"], "running: input 'model' changed");
  EXPECT_EQ(st["report"].rfind("running: input", 0), 0u) << st["report"];
  EXPECT_EQ(pdma::infer::load_model(out / "model/model.json").training().at("config").at("seed").get<int>(), 4);

  // A modified output reruns its step (and only what depends on its content).
  {
    std::ofstream app(out / "eval/evaluation.txt", std::ios::app);
    app << "tampered\n";
  }
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  st = statuses(o);
  EXPECT_EQ(st["train"], "up to date");
  EXPECT_EQ(st["evaluate"], "running: output eval/evaluation.txt modified");
  EXPECT_EQ(slurp(out / "eval/evaluation.txt").find("tampered"), std::string::npos);

  // --rerun STEP and --force.
  ASSERT_EQ(run(pipeline_args(cfg, out, "--rerun test_set"), &o, dir), 0) << o;
  st = statuses(o);
  EXPECT_EQ(st["dataset"], "up to date");
  EXPECT_EQ(st["test_set"], "running: forced");
  EXPECT_EQ(st["evaluate"], "up to date");  // the regenerated test set has the same content hash
  ASSERT_EQ(run(pipeline_args(cfg, out, "--force"), &o, dir), 0) << o;
  for (const auto& [step, status] : statuses(o)) EXPECT_EQ(status, "running: forced") << step;

  // The stamps record the canonical config and the inputs' hashes.
  const auto stamp = pdma::pipeline::read_stamp(out / "stamps/train.json");
  ASSERT_TRUE(stamp);
  EXPECT_EQ(stamp->inputs.at("dataset").get<std::string>(), pdma::pipeline::file_sha256(out / "data/train.h5"));
  EXPECT_EQ(stamp->config.at("trainer").at("seed").get<int>(), 4);
}

// SIGTERM inside the dataset step stops cleanly (exit 143, no stamp, no half-written output); the rerun resumes the
// generator's parts and gives the same data as an uninterrupted run. SIGKILL in the training step leaves the
// earlier steps' stamps valid; the rerun redoes only the training and what follows.
TEST(Pipeline, SignalsStopCleanlyAndARerunResumes) {
  const fs::path dir = scratch("signals");
  const fs::path out = dir / "out";
  json c = tiny_config(false);
  c["threads"] = 1;
  c["dataset"]["config"]["n_topologies"] = 400;
  c["dataset"]["config"]["chunk_size"] = 10;
  c["train"]["config"]["epochs"] = 40;
  c["train"]["config"]["hidden"] = {256, 256};
  const fs::path cfg = write_config(dir, c);
  const std::vector<std::string> args = {PDMA_EXE, "pipeline", "--config", cfg.string(), "--out", out.string()};

  pid_t pid = spawn(args, dir / "run1.log");
  ASSERT_GT(pid, 0);
  const fs::path parts = out / "data/train.h5.parts";
  auto n_parts = [&] {
    std::error_code ec;
    std::size_t n = 0;
    for (auto it = fs::directory_iterator(parts, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
      n += it->path().extension() == ".h5" ? 1 : 0;
    return n;
  };
  ASSERT_TRUE(wait_for(pid, [&] { return n_parts() >= 3; })) << slurp(dir / "run1.log");
  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 143) << slurp(dir / "run1.log");
  EXPECT_NE(slurp(dir / "run1.log").find("stopped by a signal"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "stamps/dataset.json"));
  EXPECT_TRUE(fs::exists(out / "stamps/dataset.pending"));

  // Rerun: resumes, then SIGKILL as soon as training has started.
  pid = spawn(args, dir / "run2.log");
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for(pid, [&] { return slurp(dir / "run2.log").find("epoch   2/") != std::string::npos; }))
      << slurp(dir / "run2.log");
  ::kill(pid, SIGKILL);
  EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);
  const std::string log2 = slurp(dir / "run2.log");
  EXPECT_NE(log2.find("dataset          running (no stamp; resuming)"), std::string::npos) << log2;
  EXPECT_TRUE(fs::exists(out / "stamps/dataset.json"));
  EXPECT_FALSE(fs::exists(out / "stamps/train.json"));
  EXPECT_FALSE(fs::exists(out / "model/model.json"));

  // Finish with a quick training (the config change only affects the training and later steps).
  c["train"]["config"]["epochs"] = 1;
  c["train"]["config"]["hidden"] = {16};
  write_config(dir, c);
  std::string o;
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  auto st = statuses(o);
  EXPECT_EQ(st["dataset"], "up to date");
  EXPECT_EQ(st["test_set"], "up to date");
  EXPECT_EQ(st["train"], "running: no stamp");
  EXPECT_FALSE(fs::exists(out / ".work"));
  (void)pdma::infer::load_model(out / "model/model.json");

  // The resumed dataset equals an uninterrupted generation of the same config.
  write(dir / "gen.json", c["dataset"]["config"].dump());
  ASSERT_EQ(run("generate --quiet --threads 2 --config " + (dir / "gen.json").string() + " --out " +
                    (dir / "gen.h5").string(), &o, dir), 0) << o;
  EXPECT_EQ(content_hash(out / "data/train.h5"), content_hash(dir / "gen.h5"));
}

// Bad configs: exit 2 and one message naming the file and the field.
TEST(Pipeline, BadConfigsAreRefusedNamingFileAndField) {
  const fs::path dir = scratch("bad");
  struct Case {
    std::string what;
    std::function<void(json&)> edit;
    std::string expected;  // substring of the message after "<file>: "
  };
  const std::vector<Case> cases = {
      {"unknown key", [](json& c) { c["bogus"] = 1; }, "field 'bogus': unknown key"},
      {"format", [](json& c) { c["format"] = "x"; }, "field 'format': expected \"pdma-pipeline\""},
      {"missing dataset", [](json& c) { c.erase("dataset"); }, "field 'dataset'"},
      {"missing file", [](json& c) { c["dataset"]["config"] = "no-such-config.json"; },
       "field 'dataset.config': file 'no-such-config.json' not found"},
      {"config type", [](json& c) { c["train"]["config"] = 3; },
       "field 'train.config': expected a file name (string) or an inline config (object), got a number"},
      {"inline trainer field", [](json& c) { c["train"]["config"]["epochs"] = "many"; },
       "(train.config): field 'epochs': expected an integer, got a string"},
      {"same seed", [](json& c) { c["test_set"]["config"]["seed"] = 11; },
       "field 'test_set.config.seed': expected a seed different from the dataset's (11)"},
      {"other N", [](json& c) { c["test_set"]["config"]["n_agents"] = 8; },
       "field 'test_set.config.n_agents': expected the dataset's N = 10, got 8"},
      {"evaluate range", [](json& c) { c["evaluate"]["search_budget"] = -1; }, "field 'evaluate.search_budget'"},
      {"run name", [](json& c) { c["simulation"]["runs"][0]["name"] = "Case 1"; },
       "field 'simulation.runs[0].name': expected 1-64 characters"},
      {"duplicate run", [](json& c) { c["simulation"]["runs"][1]["name"] = "case1"; },
       "field 'simulation.runs[1].name': duplicate run name \"case1\""},
      {"policy", [](json& c) { c["simulation"]["runs"][1]["policy"] = "magic"; },
       "field 'simulation.runs[1].policy': expected \"fixed\", \"exact\", \"ga\" or \"dnn\", got \"magic\""},
      {"until", [](json& c) { c["simulation"]["until"] = -1; }, "field 'simulation.until'"},
      {"missing case", [](json& c) { c["simulation"].erase("case"); }, "field 'simulation.case'"},
  };
  for (const auto& k : cases) {
    json c = tiny_config(true);
    k.edit(c);
    const fs::path cfg = write_config(dir, c, "bad.json");
    std::string o;
    EXPECT_EQ(run(pipeline_args(cfg, dir / "out"), &o, dir), 2) << k.what << ": " << o;
    EXPECT_NE(o.find(cfg.string()), std::string::npos) << k.what << ": " << o;
    EXPECT_NE(o.find(k.expected), std::string::npos) << k.what << ": " << o;
    EXPECT_FALSE(fs::exists(dir / "out" / "stamps")) << k.what << ": nothing may run on a bad config";
  }
  // Not JSON, and a missing config file.
  write(dir / "bad.json", "{\"format\": ");
  std::string o;
  EXPECT_EQ(run(pipeline_args(dir / "bad.json", dir / "out"), &o, dir), 2);
  EXPECT_NE(o.find("bad.json: not valid JSON"), std::string::npos) << o;
  EXPECT_EQ(run(pipeline_args(dir / "none.json", dir / "out"), &o, dir), 2);
  EXPECT_NE(o.find("none.json: pipeline config not found"), std::string::npos) << o;
  // An unknown step for --rerun.
  const fs::path good = write_config(dir, tiny_config(false), "good.json");
  EXPECT_EQ(run(pipeline_args(good, dir / "out", "--rerun trian"), &o, dir), 2);
  EXPECT_NE(o.find("--rerun: unknown step 'trian'"), std::string::npos) << o;
}

// The shipped default config parses (paths resolved from cases/ upwards) and describes the paper's job.
TEST(Pipeline, ShippedDefaultConfig) {
  const auto c = pdma::pipeline::read_pipeline_config(kRoot + "/cases/pipeline.json");
  EXPECT_EQ(c.dataset.n_topologies, 30000);  // datasets/n10-ws-k4.json
  EXPECT_EQ(c.dataset.seed, 1u);
  EXPECT_NE(c.test_set.seed, c.dataset.seed);
  ASSERT_EQ(c.runs.size(), 4u);
  EXPECT_EQ(c.runs[0].name, "case1");
  EXPECT_EQ(c.runs[1].policy, pdma::simulation::PolicyKind::dnn);
  EXPECT_EQ(fs::path(c.case_file).filename(), "mg38.json");
  EXPECT_EQ(c.until, 0.0);
}

// End to end with short Case 1 / Case 2 runs: run files, summaries, figures and the report's sections.
TEST(Pipeline, EndToEndWithRunsFiguresAndReport) {
  const fs::path dir = scratch("e2e");
  const fs::path out = dir / "out";
  const fs::path cfg = write_config(dir, tiny_config(true, 1.6));
  std::string o;
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  for (const char* name : {"case1", "case2-dnn"}) {
    const auto data = pdma::simulation::read_run(out / "runs" / (std::string(name) + ".h5"));
    EXPECT_TRUE(data.complete) << name;
    EXPECT_NEAR(data.time[data.time.size() - 1], 1.6, 1e-9) << name;
    const json summary = json::parse(slurp(out / "runs" / (std::string(name) + ".summary.json")));
    EXPECT_EQ(summary.at("format"), "pdma-run-summary");
    for (const char* fig : {"-fig7.png", "-fig6.png"}) {
      const std::string png = slurp(out / "figures" / (std::string(name) + fig));
      ASSERT_GT(png.size(), 8u) << name << fig;
      EXPECT_EQ(png.substr(1, 3), "PNG") << name << fig;
    }
  }
  // Case 2 with dnn: the first disruption (t = 1.5 s) is re-decided by the freshly trained model and meets rho*.
  const auto dnn = pdma::simulation::read_run(out / "runs/case2-dnn.h5");
  ASSERT_GE(dnn.decisions.size(), 2u);
  for (const auto& d : dnn.decisions) {
    EXPECT_EQ(d.policy, pdma::simulation::PolicyKind::dnn);
    EXPECT_TRUE(d.feasible);
    EXPECT_GE(d.rate, 10.0 * (1 - 1e-9));
  }
  EXPECT_NEAR(dnn.decisions[1].time, 1.5, 1e-9);
  const std::string report = slurp(out / "report.md");
  for (const char* section : {"## Steps", "## Datasets", "## Training", "## Evaluation on the independent test set",
                              "## Time-domain runs", "### case1", "### case2-dnn", "Decision events",
                              "figures/case2-dnn-fig7.png", "figures/case1-fig6.png", "## Reproduce"})
    EXPECT_NE(report.find(section), std::string::npos) << section;
  // Rerun: all up to date.
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  for (const auto& [step, status] : statuses(o)) EXPECT_EQ(status, "up to date") << step;
}
