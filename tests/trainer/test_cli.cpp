// `pdma train` and `pdma evaluate` end to end on a small dataset file written through pdma::dataset.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "pdma/datafile/dataset.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"

namespace fs = std::filesystem;
using namespace pdma;

namespace {

void write_dataset(const fs::path& path, int topologies, std::uint64_t seed) {
  const int n = 7;
  dataset::Attributes a;
  a.n_agents = n;
  a.topology_model = "watts_strogatz";
  a.ws_k = 4;
  a.ws_p = 0.3;
  a.n_topologies = topologies;
  a.include_disconnected = true;
  a.seed = seed;
  a.labeler = "exact";
  a.created_utc = dataset::utc_now_iso8601();
  a.pdma_version = "test";
  a.config = "{}";
  dataset::Rows rows(n);
  pinning::Rng rng(seed);
  const pinning::ExactSolver solver(a.rate_params());
  std::vector<float> v(rows.laplacian_size());
  for (int t = 0; t < topologies; ++t) {
    const auto base = pinning::connected_watts_strogatz(n, 4, 0.3, rng);
    int removed = 0;
    for (const auto& g : pinning::disruption_sequence(base, rng, true)) {
      const auto r = solver.solve(g);
      pinning::vectorize_laplacian(g, v.data());
      rows.laplacian.insert(rows.laplacian.end(), v.begin(), v.end());
      for (int i = 0; i < n; ++i)
        rows.pinning.push_back(std::find(r.pinning.begin(), r.pinning.end(), i) != r.pinning.end());
      rows.rate.push_back(r.rate);
      rows.cardinality.push_back(static_cast<std::uint8_t>(r.cardinality));
      rows.optimal.push_back(r.optimal);
      rows.topology_id.push_back(static_cast<std::uint32_t>(t));
      rows.removed_links.push_back(static_cast<std::uint16_t>(removed++));
    }
  }
  dataset::DatasetWriter w(path, a);
  w.append(rows);
  w.set_complete();
  w.close();
}

int run(const std::string& args, std::string* out = nullptr) {
  // One file per test process: ctest runs tests in parallel processes.
  const std::string log = std::string(PDMA_TEST_TMP) + "/cli_out_" + std::to_string(::getpid()) + ".txt";
  const int rc = std::system((std::string(PDMA_EXE) + " " + args + " > " + log + " 2>&1").c_str());
  if (out) {
    std::ifstream in(log);
    std::stringstream ss;
    ss << in.rdbuf();
    *out = ss.str();
  }
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST(Cli, TrainThenEvaluate) {
  const fs::path dir = fs::path(PDMA_TEST_TMP) / "cli";
  fs::create_directories(dir);
  write_dataset(dir / "train.h5", 150, 1);
  write_dataset(dir / "test.h5", 30, 2);
  std::ofstream(dir / "trainer.json") << R"({"hidden": [32], "epochs": 3, "batch_size": 64})";
  std::string out;
  ASSERT_EQ(run("train --data " + (dir / "train.h5").string() + " --config " + (dir / "trainer.json").string() +
                    " --out " + (dir / "m.json").string() + " --threads 1 --seed 3 --quiet",
                &out),
            0)
      << out;
  const auto summary = nlohmann::json::parse(out);
  EXPECT_EQ(summary["epochs_run"], 3);
  const infer::Model m = infer::load_model(dir / "m.json");
  EXPECT_EQ(m.n_agents(), 7);
  EXPECT_EQ(m.training()["seed"], 3);
  EXPECT_EQ(m.training()["dataset"]["name"], "train");
  EXPECT_EQ(m.training()["dataset"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_TRUE(fs::exists(dir / "m.history.csv"));

  ASSERT_EQ(run("evaluate --model " + (dir / "m.json").string() + " --data " + (dir / "test.h5").string() +
                    " --json --latency-samples 50 --solver-samples 10",
                &out),
            0)
      << out;
  const auto rep = nlohmann::json::parse(out);
  EXPECT_EQ(rep["certified"]["feasible"], 1.0);
  EXPECT_GT(rep["certified"]["samples"].get<int>(), 30);
  EXPECT_GT(rep["latency"]["exact_solver"]["p50_us"].get<double>(), 0.0);
}

TEST(Cli, BadInputExitsTwoWithTheFileNamed) {
  const fs::path dir = fs::path(PDMA_TEST_TMP) / "cli_bad";
  fs::create_directories(dir);
  std::ofstream(dir / "not_h5.h5") << "hello";
  std::string out;
  EXPECT_EQ(run("train --data " + (dir / "not_h5.h5").string() + " --out " + (dir / "m.json").string(), &out), 2);
  EXPECT_NE(out.find("not_h5.h5"), std::string::npos) << out;
  EXPECT_EQ(run("evaluate --model " + std::string(PDMA_SOURCE_DIR) + "/tests/data/bad/model/wrong_shape.json --data " +
                    (dir / "not_h5.h5").string(),
                &out),
            2);
  EXPECT_NE(out.find("wrong_shape.json"), std::string::npos) << out;
}
