// Crash safety of `pdma generate`: the command is SIGKILLed at 12 random points of its progress, drawn from a fixed
// seed: after j of its 24 chunk parts exist (j uniform in 0..23), plus a random fraction of one chunk's time. The
// points are tied to the run's own progress, not to the wall clock, so they spread over the whole run (start-up,
// chunk computation, part writes, index rewrites, the final merge) on a slow machine and on a fast one alike. After
// each kill the file, if any, must open and hold a prefix of the reference rows (complete = 0, or all of them when
// the kill came after the final merge); `--resume` must then finish it with exactly the reference content (same
// content hash, same rows). A point whose run finished before the kill is retried without the sub-chunk delay (at
// most twice); at least 10 of the 12 must be real kills.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "pdma/datafile/dataset.hpp"
#include "pdma/pinning/random.hpp"
#include "process.hpp"

namespace {

namespace fs = std::filesystem;
namespace rel = pdma::reliability;
namespace ds = pdma::dataset;
using Clock = std::chrono::steady_clock;

using rel::hash_of;
using rel::scratch;

std::vector<std::string> generate_args(const fs::path& cfg, const fs::path& out, bool resume) {
  std::vector<std::string> a = {"generate", "--quiet", "--threads", "1", "--config", cfg.string(), "--out", out.string()};
  if (resume) a.push_back("--resume");
  return a;
}

// N = 8 Watts-Strogatz graphs, exact labels, 24 chunks of 15 topologies: about a second of work in Release.
nlohmann::json small_config() {
  return {{"n_agents", 8},          {"topology", {{"model", "watts_strogatz"}, {"k", 4}, {"p", 0.2}}},
          {"n_topologies", 360},    {"disruption", {{"include_disconnected", true}}},
          {"labeler", "exact"},     {"seed", 77},
          {"chunk_size", 15}};
}

TEST(KillPoints, SigkillAtTwelveRandomPointsThenResumeEqualsUninterruptedRun) {
  const fs::path dir = scratch("kill-points");
  const fs::path cfg = dir / "config.json";
  std::ofstream(cfg) << small_config().dump(1) << "\n";

  // Reference: one uninterrupted run, timed.
  const fs::path ref = dir / "reference.h5";
  const auto t0 = Clock::now();
  const rel::Outcome r0 = rel::run(PDMA_EXE, generate_args(cfg, ref, false), dir / "reference", std::chrono::minutes(10));
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_TRUE(r0.exited && r0.exit_code == 0) << r0.err;
  const std::string ref_hash = hash_of(r0.out);
  ASSERT_EQ(ref_hash.size(), 64u) << r0.out;
  const ds::DatasetReader ref_reader(ref);
  const ds::Rows ref_rows = ref_reader.read(0, ref_reader.n_samples());
  ASSERT_GT(ref_rows.size(), 0u);

  constexpr int kChunks = 24;  // n_topologies / chunk_size
  const double chunk_wall = wall / kChunks;
  pdma::pinning::Rng rng(pdma::pinning::derive_seed(20261213, {7}));
  int killed = 0;
  for (int point = 0; point < 12; ++point) {
    SCOPED_TRACE("kill point " + std::to_string(point));
    const auto after_parts = static_cast<std::size_t>(rng.uniform01() * kChunks);  // 0..23
    const double within = rng.uniform01();                                          // of one chunk's time
    const fs::path out = dir / ("killed-" + std::to_string(point) + ".h5");
    const fs::path parts = out.string() + ".parts";
    rel::Outcome k;
    for (int attempt = 0; attempt < 3; ++attempt) {
      fs::remove(out);
      fs::remove_all(parts);
      const pid_t pid = rel::spawn(PDMA_EXE, generate_args(cfg, out, false), dir / "k.stdout", dir / "k.stderr");
      ASSERT_GT(pid, 0);
      if (rel::wait_until(pid, [&] { return rel::parts_in(parts) >= after_parts; }, std::chrono::minutes(2)) &&
          attempt == 0)
        std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long long>(within * chunk_wall * 1e6)));
      kill(pid, SIGKILL);
      k = rel::wait_for(pid, std::chrono::minutes(2));
      if (k.signal == SIGKILL) break;
      ASSERT_TRUE(k.exited && k.exit_code == 0) << "the unkilled run failed: " << rel::slurp(dir / "k.stderr");
    }
    if (k.signal == SIGKILL) {
      ++killed;
      // Readable up to the last finished chunk and a prefix of the reference; complete = 1 only when the kill came
      // after the final merge's rename (then it is the whole reference).
      if (fs::exists(out)) {
        const ds::DatasetReader r(out);
        const ds::Rows got = r.read(0, r.n_samples());
        ASSERT_LE(got.size(), ref_rows.size());
        if (r.complete()) {
          EXPECT_EQ(got.size(), ref_rows.size());
        }
        EXPECT_TRUE(std::equal(got.laplacian.begin(), got.laplacian.end(), ref_rows.laplacian.begin()));
        EXPECT_TRUE(std::equal(got.pinning.begin(), got.pinning.end(), ref_rows.pinning.begin()));
        EXPECT_TRUE(std::equal(got.rate.begin(), got.rate.end(), ref_rows.rate.begin()));
      }
    }
    // Resume (also when the kill came before the file existed, or after it was complete).
    const rel::Outcome res =
        rel::run(PDMA_EXE, generate_args(cfg, out, true), dir / ("resume-" + std::to_string(point)), std::chrono::minutes(10));
    ASSERT_TRUE(res.exited && res.exit_code == 0) << res.err;
    EXPECT_EQ(hash_of(res.out), ref_hash) << res.out;
    const ds::DatasetReader r(out);
    EXPECT_TRUE(r.complete());
    const ds::Rows got = r.read(0, r.n_samples());
    ASSERT_EQ(got.size(), ref_rows.size());
    EXPECT_EQ(got.laplacian, ref_rows.laplacian);
    EXPECT_EQ(got.pinning, ref_rows.pinning);
    EXPECT_EQ(got.rate, ref_rows.rate);
    EXPECT_EQ(got.topology_id, ref_rows.topology_id);
    EXPECT_EQ(got.removed_links, ref_rows.removed_links);
    EXPECT_FALSE(fs::exists(out.string() + ".parts")) << "parts left after the resumed run";
    fs::remove(out);
  }
  EXPECT_GE(killed, 10) << "too few kills landed inside the run (" << killed << " of 12)";
  RecordProperty("kills", killed);
  std::printf("kill points survived: %d of 12 (reference run %.2f s)\n", killed, wall);
  fs::remove_all(dir);
}

// The narrowest kill window, made deterministic: killed after the merge had replaced the output but before the
// parts folder was removed (found by the random kill points under ASan). The resume must leave no parts behind.
TEST(KillPoints, ResumeAfterAKillBetweenMergeAndCleanupRemovesTheParts) {
  const fs::path dir = scratch("kill-after-merge");
  const fs::path cfg = dir / "config.json";
  std::ofstream(cfg) << small_config().dump(1) << "\n";
  const fs::path out = dir / "out.h5";
  const rel::Outcome r0 = rel::run(PDMA_EXE, generate_args(cfg, out, false), dir / "first", std::chrono::minutes(10));
  ASSERT_TRUE(r0.exited && r0.exit_code == 0) << r0.err;
  const fs::path parts = out.string() + ".parts";
  ASSERT_FALSE(fs::exists(parts));
  fs::create_directories(parts);  // what the kill leaves: the finished parts next to the merged file
  std::ofstream(parts / "part-000000.h5") << "left over";
  const rel::Outcome res = rel::run(PDMA_EXE, generate_args(cfg, out, true), dir / "resume", std::chrono::minutes(10));
  ASSERT_TRUE(res.exited && res.exit_code == 0) << res.err;
  EXPECT_EQ(hash_of(res.out), hash_of(r0.out));
  EXPECT_FALSE(fs::exists(parts)) << "parts left after resuming a complete file";
  fs::remove_all(dir);
}

}  // namespace
