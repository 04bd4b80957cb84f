// `pdma pipeline` end to end with signals and time-domain runs (heavier: Release only, label no_sanitize): SIGTERM
// and SIGKILL followed by a resume, short Case 1 / Case 2 runs with figures and the report.
#include "test_support.hpp"

using namespace pipeline_test;

// SIGTERM inside the dataset step stops cleanly (exit 143, no stamp, no half-written output); the rerun resumes the
// generator's parts and gives the same data as an uninterrupted run. SIGKILL in the training step leaves the
// earlier steps' stamps valid; the rerun redoes only the training and what follows.
TEST(PipelineRuns, SignalsStopCleanlyAndARerunResumes) {
  const fs::path dir = scratch("signals");
  const fs::path out = dir / "out";
  json c = tiny_config(false);
  c["threads"] = 1;
  c["dataset"]["config"]["n_topologies"] = 2000;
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
  EXPECT_EQ(statuses(log2)["dataset"], "running: no stamp; resuming") << log2;
  EXPECT_TRUE(fs::exists(out / "stamps/dataset.json"));
  EXPECT_FALSE(fs::exists(out / "stamps/train.json"));
  EXPECT_FALSE(fs::exists(out / "model/model.json"));
  EXPECT_TRUE(fs::exists(out / "stamps/train.checkpoint"));  // written after every epoch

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
  EXPECT_FALSE(fs::exists(out / "stamps/train.checkpoint"));  // another trainer config: not resumed, then removed
  (void)pdma::infer::load_model(out / "model/model.json");

  // The resumed dataset equals an uninterrupted generation of the same config.
  write(dir / "gen.json", c["dataset"]["config"].dump());
  ASSERT_EQ(run("generate --quiet --threads 2 --config " + (dir / "gen.json").string() + " --out " +
                    (dir / "gen.h5").string(), &o, dir), 0) << o;
  EXPECT_EQ(content_hash(out / "data/train.h5"), content_hash(dir / "gen.h5"));
}

// End to end with short Case 1 / Case 2 runs: run files, summaries, figures and the report's sections.
TEST(PipelineRuns, EndToEndWithRunsFiguresAndReport) {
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
