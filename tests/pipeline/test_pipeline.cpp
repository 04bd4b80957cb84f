// `pdma pipeline` on tiny configs without time-domain runs: outputs against independent runs of the parts, skipping
// of up-to-date steps (stamps), reruns after a stale input / modified output / --rerun / --force, bad configs (exit 2,
// message naming the file and the field), the shipped default config.
#include "test_support.hpp"

using namespace pipeline_test;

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
  EXPECT_EQ(st["report"], "running: config changed");  // the report shows the whole pipeline config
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
  EXPECT_EQ(stamp->inputs.at("dataset").get<std::string>(), content_hash(out / "data/train.h5"));
  const auto eval_stamp = pdma::pipeline::read_stamp(out / "stamps/evaluate.json");
  ASSERT_TRUE(eval_stamp);
  EXPECT_EQ(eval_stamp->inputs.at("model").get<std::string>(), pdma::pipeline::file_sha256(out / "model/model.json"));
  EXPECT_EQ(stamp->config.at("trainer").at("seed").get<int>(), 4);
}

// Bad configs: exit 2 and one message naming the file and the field.
TEST(Pipeline, ProvenTestSetIsMadeAndTheModelEvaluatedOnIt) {
  // An optional second test set with exact labels: the first 4 topologies of the test set (same seed), made by its
  // own step (the bytes of `pdma generate` on its config) and evaluated by another, against the true optimum.
  const fs::path dir = scratch("proven");
  const fs::path out = dir / "out";
  json cfg_json = tiny_config(false);
  cfg_json["proven_test_set"] = cfg_json["test_set"];
  cfg_json["proven_test_set"]["config"]["n_topologies"] = 4;
  const fs::path cfg = write_config(dir, cfg_json);
  std::string o;
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  auto st = statuses(o);
  ASSERT_EQ(st.size(), 7u) << o;
  for (const char* s : {"proven_test_set", "evaluate_proven"}) EXPECT_EQ(st[s], "running: no stamp") << s;
  write(dir / "gen.json", cfg_json["proven_test_set"]["config"].dump());
  std::string g;
  ASSERT_EQ(run("generate --quiet --config " + (dir / "gen.json").string() + " --out " + (dir / "gen.h5").string(), &g,
                dir), 0) << g;
  EXPECT_EQ(content_hash(out / "data/test-proven.h5"), content_hash(dir / "gen.h5"));
  const long proven = pdma::dataset::DatasetReader(out / "data/test-proven.h5").n_samples();
  EXPECT_LT(proven, pdma::dataset::DatasetReader(out / "data/test.h5").n_samples());
  const json eval = json::parse(slurp(out / "eval/evaluation-proven.json"));
  EXPECT_EQ(eval.at("raw").at("samples").get<long>(), proven);
  EXPECT_EQ(eval.at("labels_proven").get<long>(), proven);
  EXPECT_EQ(eval.at("reference").get<std::string>(), "optimum");
  EXPECT_EQ(eval.at("certified").at("feasible").get<double>(), 1.0);
  // The step's metrics are `pdma evaluate`'s on the same files.
  ASSERT_EQ(run("evaluate --json --latency-samples 0 --model " + (out / "model/model.json").string() + " --data " +
                    (out / "data/test-proven.h5").string(), &g, dir), 0) << g;
  const json cli = json::parse(g);
  for (const char* k : {"cardinality_optimal", "exact_set", "rate_ratio_mean", "feasible"})
    EXPECT_EQ(eval.at("certified").at(k), cli.at("certified").at(k)) << k;
  const std::string report = slurp(out / "report.md");
  EXPECT_NE(report.find("## Evaluation on the test set with exact labels"), std::string::npos) << report;
  EXPECT_NE(report.find("compared with the true optimum"), std::string::npos);
  EXPECT_NE(report.find("--data data/test-proven.h5"), std::string::npos);
  ASSERT_EQ(run(pipeline_args(cfg, out), &o, dir), 0) << o;
  for (const auto& [step, status] : statuses(o)) EXPECT_EQ(status, "up to date") << step;
}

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
       "field 'train.config': expected a file name (string) or an inline config (object), got an integer"},
      {"inline trainer field", [](json& c) { c["train"]["config"]["epochs"] = "many"; },
       "(train.config): field 'epochs': expected an integer, got a string"},
      {"same seed", [](json& c) { c["test_set"]["config"]["seed"] = 11; },
       "field 'test_set.config.seed': expected a seed different from the dataset's (11)"},
      {"other N", [](json& c) { c["test_set"]["config"]["n_agents"] = 8; },
       "field 'test_set.config.n_agents': expected the dataset's N = 10, got 8"},
      {"evaluate range", [](json& c) { c["evaluate"]["search_budget"] = -1; }, "field 'evaluate.search_budget'"},
      {"exchange range", [](json& c) { c["evaluate"]["exchange_pairs"] = -2; }, "field 'evaluate.exchange_pairs'"},
      {"swaps range", [](json& c) { c["evaluate"]["rate_swaps"] = 2000000; }, "field 'evaluate.rate_swaps'"},
      {"swap gain range", [](json& c) { c["evaluate"]["swap_min_gain"] = 1.5; },
       "field 'evaluate.swap_min_gain': expected a value in [0, 1)"},
      {"solver time", [](json& c) { c["evaluate"]["solver_time_limit"] = -1.0; },
       "field 'evaluate.solver_time_limit': expected seconds >= 0"},
      {"proven by the GA", [](json& c) {
         c["proven_test_set"] = c["test_set"];
         c["proven_test_set"]["config"]["labeler"] = "ga";
       }, "field 'proven_test_set.config.labeler': expected \"exact\""},
      {"proven other N", [](json& c) {
         c["proven_test_set"] = c["test_set"];
         c["proven_test_set"]["config"]["n_agents"] = 9;
       }, "field 'proven_test_set.config.n_agents': expected the dataset's N = 10, got 9"},
      {"proven on training seed", [](json& c) {
         c["proven_test_set"] = c["test_set"];
         c["proven_test_set"]["config"]["seed"] = 11;
       }, "field 'proven_test_set.config.seed': expected a seed different from the dataset's (11)"},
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
  ASSERT_EQ(c.runs.size(), 5u);
  EXPECT_EQ(c.runs[0].name, "case1");
  EXPECT_EQ(c.runs[1].policy, pdma::simulation::PolicyKind::dnn);
  EXPECT_EQ(c.runs[4].policy, pdma::simulation::PolicyKind::exact_stable);
  EXPECT_EQ(fs::path(c.case_file).filename(), "mg38.json");
  EXPECT_EQ(c.until, 0.0);
}
