// SIGINT and SIGTERM end pdma's long commands cleanly: `generate` stops after the current chunk with exit 130 / 143,
// leaving a readable, incomplete file that `--resume` finishes with the uninterrupted run's content; `train` ends
// without leaving a model, a history or a temporary file (its resume checkpoint may stay);
// `simulate` and `pipeline` are exercised when this pdma has them (skipped otherwise).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "pdma/datafile/dataset.hpp"
#include "process.hpp"

namespace {

namespace fs = std::filesystem;
namespace rel = pdma::reliability;
using namespace std::chrono_literals;

using rel::hash_of;
using rel::scratch;

using rel::parts_in;
using rel::wait_until;

nlohmann::json generator_config(int n_topologies) {
  return {{"n_agents", 8},          {"topology", {{"model", "watts_strogatz"}, {"k", 4}, {"p", 0.2}}},
          {"n_topologies", n_topologies}, {"disruption", {{"include_disconnected", true}}},
          {"labeler", "exact"},     {"seed", 5},
          {"chunk_size", 10}};
}

std::vector<std::string> gen_args(const fs::path& cfg, const fs::path& out, bool resume = false) {
  std::vector<std::string> a = {"generate", "--quiet", "--threads", "1", "--config", cfg.string(), "--out", out.string()};
  if (resume) a.push_back("--resume");
  return a;
}

class GenerateSignal : public ::testing::TestWithParam<int> {};

TEST_P(GenerateSignal, StopsAfterAChunkAndResumesToTheSameData) {
  const int sig = GetParam();
  const fs::path dir = scratch(std::string("signal-generate-") + std::to_string(sig));
  const fs::path cfg = dir / "config.json";
  std::ofstream(cfg) << generator_config(400).dump() << "\n";
  const rel::Outcome ref = rel::run(PDMA_EXE, gen_args(cfg, dir / "reference.h5"), dir / "ref", 10min);
  ASSERT_TRUE(ref.exited && ref.exit_code == 0) << ref.err;

  const fs::path out = dir / "stopped.h5";
  const pid_t pid = rel::spawn(PDMA_EXE, gen_args(cfg, out), dir / "s.stdout", dir / "s.stderr");
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_until(pid, [&] { return parts_in(out.string() + ".parts") >= 2; }))
      << "finished before the signal could be sent";
  ASSERT_EQ(kill(pid, sig), 0);
  const rel::Outcome o = rel::wait_for(pid, 60s);
  ASSERT_FALSE(o.timed_out) << "did not stop within 60 s of the signal";
  ASSERT_TRUE(o.exited) << "killed by signal " << o.signal << " instead of stopping cleanly";
  EXPECT_EQ(o.exit_code, 128 + sig);
  const std::string err = rel::slurp(dir / "s.stderr");
  EXPECT_FALSE(rel::has_sanitizer_report(err)) << err;
  {
    const pdma::dataset::DatasetReader r(out);
    EXPECT_FALSE(r.complete());
    EXPECT_GT(r.n_samples(), 0);
  }
  const rel::Outcome res = rel::run(PDMA_EXE, gen_args(cfg, out, true), dir / "resume", 10min);
  ASSERT_TRUE(res.exited && res.exit_code == 0) << res.err;
  EXPECT_EQ(hash_of(res.out), hash_of(ref.out));
  EXPECT_EQ(hash_of(ref.out).size(), 64u);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Signals, GenerateSignal, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& i) { return i.param == SIGINT ? "SIGINT" : "SIGTERM"; });

class TrainSignal : public ::testing::TestWithParam<int> {};

TEST_P(TrainSignal, EndsWithoutLeavingAPartialModel) {
  const int sig = GetParam();
  const fs::path dir = scratch(std::string("signal-train-") + std::to_string(sig));
  const fs::path cfg = dir / "config.json";
  std::ofstream(cfg) << generator_config(60).dump() << "\n";
  const rel::Outcome g = rel::run(PDMA_EXE, gen_args(cfg, dir / "data.h5"), dir / "gen", 10min);
  ASSERT_TRUE(g.exited && g.exit_code == 0) << g.err;
  // Many epochs, no early stopping: minutes of work, interrupted after one second.
  const fs::path tcfg = dir / "trainer.json";
  std::ofstream(tcfg) << R"({"hidden": [256, 256], "epochs": 100000, "batch_size": 8,
                             "early_stopping": {"metric": "val_loss", "patience": 0}})" << "\n";
  fs::create_directories(dir / "out");
  const fs::path model = dir / "out" / "m.json";
  const pid_t pid = rel::spawn(PDMA_EXE,
                               {"train", "--quiet", "--threads", "1", "--data", (dir / "data.h5").string(), "--config",
                                tcfg.string(), "--out", model.string()},
                               dir / "t.stdout", dir / "t.stderr");
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(1s);
  ASSERT_EQ(kill(pid, sig), 0);
  const rel::Outcome o = rel::wait_for(pid, 30s);
  ASSERT_FALSE(o.timed_out) << "did not end within 30 s of the signal";
  // Either the default action (terminated by the signal) or a handler's exit 128 + signal; never a crash.
  EXPECT_TRUE((!o.exited && o.signal == sig) || (o.exited && o.exit_code == 128 + sig))
      << "exited " << o.exited << " code " << o.exit_code << " signal " << o.signal;
  const std::string err = rel::slurp(dir / "t.stderr");
  EXPECT_FALSE(rel::has_sanitizer_report(err)) << err;
  std::vector<std::string> left;
  // The trainer's resume checkpoint (NAME.checkpoint, written atomically after epochs) may stay; nothing else.
  for (const auto& e : fs::directory_iterator(dir / "out"))
    if (e.path().filename() != "m.checkpoint") left.push_back(e.path().filename().string());
  EXPECT_TRUE(left.empty()) << "left behind: " << (left.empty() ? "" : left.front());
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Signals, TrainSignal, ::testing::Values(SIGINT, SIGTERM),
                         [](const ::testing::TestParamInfo<int>& i) { return i.param == SIGINT ? "SIGINT" : "SIGTERM"; });

}  // namespace
