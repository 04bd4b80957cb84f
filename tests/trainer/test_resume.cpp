// Resumable training: a run stopped after any mini-batch (test hook) or by a real SIGINT to `pdma train`, then
// resumed from its checkpoint, writes the same model bytes as an uninterrupted run; foreign or damaged checkpoints
// are refused with the file named.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "pdma/core/error.hpp"
#include "pdma/datafile/dataset.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "pdma/trainer/trainer.hpp"
#include "exact_data.hpp"

namespace fs = std::filesystem;
using namespace pdma;
using namespace pdma::trainer;

namespace {

/// Exactly labelled Watts-Strogatz disruption paths on 7 agents, in memory.
TrainingData small_data(int topologies, std::uint64_t seed) {
  TrainingData d = test::exact_labelled(7, topologies, seed);
  d.name = "resume";
  d.hash = "test";
  return d;
}

TrainerConfig small_config() {
  TrainerConfig c;
  c.hidden = {24};
  c.epochs = 6;
  c.batch_size = 32;
  c.patience = 0;
  c.seed = 11;
  c.threads = 1;
  return c;
}

std::string model_bytes(const TrainResult& r) { return infer::model_to_json(r.model.value()).dump(); }

}  // namespace

TEST(Resume, StoppedAfterAnyBatchThenResumedGivesTheSameBytes) {
  const TrainingData data = small_data(40, 5);
  const TrainerConfig config = small_config();
  const std::string reference = model_bytes(train(data, config));
  const fs::path dir = fs::path(PDMA_TEST_TMP) / "resume";
  fs::create_directories(dir);
  // Stops mid-epoch (batch 3), at an epoch boundary (a whole epoch's batch count), and twice in one run.
  const std::size_t per_epoch = (data.size() * 8 / 10 + 31) / 32;  // about the training split's batch count
  for (long long stop_at : {3LL, static_cast<long long>(per_epoch), 2LL * static_cast<long long>(per_epoch) + 1}) {
    TrainControl c;
    c.checkpoint = dir / ("ckpt" + std::to_string(stop_at));
    c.stop_after = [stop_at](long long batches) { return batches >= stop_at; };
    const TrainResult first = train(data, config, {}, c);
    ASSERT_TRUE(first.interrupted) << stop_at;
    EXPECT_FALSE(first.model.has_value()) << "an interrupted run has no model";
    ASSERT_TRUE(fs::exists(c.checkpoint));
    // A second interruption after 2 more batches, then to the end (with another thread count).
    TrainControl c2 = c;
    c2.resume = true;
    c2.stop_after = [](long long batches) { return batches >= 2; };
    const TrainResult second = train(data, config, {}, c2);
    TrainControl c3 = c;
    c3.resume = true;
    c3.stop_after = {};
    TrainerConfig two = config;
    two.threads = 2;
    const TrainResult last = train(data, second.interrupted ? two : config, {}, c3);
    ASSERT_FALSE(last.interrupted);
    ASSERT_TRUE(last.model.has_value());
    EXPECT_TRUE(last.resumed);
    EXPECT_EQ(model_bytes(last), reference) << "stopped after batch " << stop_at;
  }
}

TEST(Resume, RefusesAForeignOrDamagedCheckpoint) {
  const TrainingData data = small_data(20, 6);
  const TrainerConfig config = small_config();
  const fs::path dir = fs::path(PDMA_TEST_TMP) / "resume_bad";
  fs::create_directories(dir);
  TrainControl c;
  c.checkpoint = dir / "ckpt";
  c.stop_after = [](long long b) { return b >= 2; };
  ASSERT_TRUE(train(data, config, {}, c).interrupted);
  c.resume = true;
  c.stop_after = {};
  TrainerConfig other = config;
  other.learning_rate *= 2;
  try {
    (void)train(data, other, {}, c);
    FAIL() << "a checkpoint of another config was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another config"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.checkpoint.string()), std::string::npos) << e.what();
  }
  fs::resize_file(c.checkpoint, fs::file_size(c.checkpoint) / 2);
  EXPECT_THROW((void)train(data, config, {}, c), InputError);
  std::ofstream(c.checkpoint, std::ios::trunc) << "not a checkpoint";
  EXPECT_THROW((void)train(data, config, {}, c), InputError);
  c.checkpoint = dir / "missing";
  EXPECT_THROW((void)train(data, config, {}, c), InputError);
}

namespace {

void write_file(const fs::path& path, const TrainingData& d) {
  dataset::Attributes a;
  a.n_agents = d.n_agents;
  a.topology_model = "watts_strogatz";
  a.ws_k = 4;
  a.ws_p = 0.3;
  a.n_topologies = 1;
  a.include_disconnected = true;
  a.seed = 5;
  a.labeler = "exact";
  a.created_utc = dataset::utc_now_iso8601();
  a.pdma_version = "test";
  a.config = "{}";
  dataset::Rows rows(d.n_agents);
  rows.laplacian = d.laplacian;
  rows.pinning = d.pinning;
  rows.rate = d.rate;
  rows.cardinality = d.cardinality;
  rows.optimal = d.optimal;
  for (std::size_t s = 0; s < d.size(); ++s) {
    rows.topology_id.push_back(0);
    rows.removed_links.push_back(static_cast<std::uint16_t>(s));
  }
  dataset::DatasetWriter w(path, a);
  w.append(rows);
  w.set_complete();
  w.close();
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs `pdma args` in a child process; returns its pid (stdout/stderr to `log`).
pid_t spawn(const std::string& args, const fs::path& log) {
  const std::string cmd = "exec " + std::string(PDMA_EXE) + " " + args + " > " + log.string() + " 2>&1";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST(Resume, CliSigintThenResumeGivesTheSameFile) {
  const fs::path dir = fs::path(PDMA_TEST_TMP) / "resume_cli";
  fs::remove_all(dir);
  fs::create_directories(dir);
  write_file(dir / "d.h5", small_data(150, 7));
  std::ofstream(dir / "t.json") << R"({"hidden": [48, 48], "epochs": 150, "batch_size": 16, "early_stopping": {"metric": "val_loss", "patience": 0}})";
  const std::string common = "train --data " + (dir / "d.h5").string() + " --config " + (dir / "t.json").string() +
                             " --threads 1 --quiet --out ";
  ASSERT_EQ(wait_exit(spawn(common + (dir / "ref.json").string(), dir / "ref.log")), 0) << slurp(dir / "ref.log");

  const fs::path out = dir / "m.json", ckpt = dir / "m.checkpoint";
  const pid_t pid = spawn(common + out.string(), dir / "m.log");
  // Wait for the first checkpoint (after epoch 1), then interrupt.
  for (int i = 0; i < 6000 && !fs::exists(ckpt); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(fs::exists(ckpt));
  ::kill(pid, SIGINT);
  const int rc = wait_exit(pid);
  ASSERT_EQ(rc, 128 + SIGINT) << "the run finished before the signal arrived: " << slurp(dir / "m.log");
  EXPECT_TRUE(fs::exists(ckpt));
  EXPECT_FALSE(fs::exists(out));
  EXPECT_NE(slurp(dir / "m.log").find("--resume"), std::string::npos);
  // Without --resume or --force an existing checkpoint is refused (exit 2, the file named).
  ASSERT_EQ(wait_exit(spawn(common + out.string(), dir / "m2.log")), 2);
  EXPECT_NE(slurp(dir / "m2.log").find(ckpt.string()), std::string::npos);
  ASSERT_EQ(wait_exit(spawn(common + out.string() + " --resume", dir / "m3.log")), 0) << slurp(dir / "m3.log");
  EXPECT_FALSE(fs::exists(ckpt));
  EXPECT_EQ(slurp(out), slurp(dir / "ref.json"));
}
