// Crash safety: a child `pdma generate` is really SIGKILLed (at several moments) and resumed; the result equals an
// uninterrupted run. SIGTERM stops after a chunk with exit 143 and the run resumes.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "../common/process.hpp"
#include "pdma/generator/generate.hpp"
#include "test_support.hpp"

namespace {

using namespace pdma;
namespace fs = std::filesystem;

pid_t spawn_generate(const fs::path& cfg, const fs::path& out, const fs::path& log, bool resume) {
  std::vector<std::string> args = {PDMA_EXE, "generate", "--quiet", "--threads", "2", "--config", cfg.string(),
                                   "--out", out.string()};
  if (resume) args.push_back("--resume");
  return test_process::spawn(args, log, {}, test_process::Output::append);
}

std::size_t count_parts(const fs::path& out) { return generator::list_parts(out.string() + ".parts").size(); }

/// Waits until at least `parts` part files exist; false if the child exited first (it is not reaped).
bool wait_for_parts(pid_t pid, const fs::path& out, std::size_t parts) {
  return test_process::wait_until(pid, [&] { return count_parts(out) >= parts; });
}

int wait_exit(pid_t pid) { return test_process::wait_for(pid).status(); }

struct Reference {
  fs::path dir, cfg;
  std::string hash;
  dataset::Rows rows;
  Reference() {
    dir = test::scratch("kill");
    // About 30 chunks of 40 topologies, N = 8: a second or two of work per run.
    cfg = test::write_json(dir / "c.json", test::small_config(8, 1200, 40, 2026));
    generator::RunOptions o;
    o.out = dir / "reference.h5";
    o.threads = 2;
    const auto s = generator::run_generation(generator::read_config_file(cfg), o);
    hash = s.content_hash;
    const dataset::DatasetReader r(o.out);
    rows = r.read(0, r.n_samples());
  }
};
const Reference& reference() {
  static const Reference r;
  return r;
}

/// The interrupted file opens, is marked incomplete and holds a prefix of the reference data.
void expect_readable_prefix(const fs::path& out) {
  const dataset::DatasetReader r(out);
  EXPECT_FALSE(r.complete());
  const auto& ref = reference().rows;
  const dataset::Rows got = r.read(0, r.n_samples());
  ASSERT_LE(got.size(), ref.size());
  const std::size_t m = got.laplacian_size();
  EXPECT_TRUE(std::equal(got.laplacian.begin(), got.laplacian.end(), ref.laplacian.begin()));
  EXPECT_TRUE(std::equal(got.rate.begin(), got.rate.end(), ref.rate.begin()));
  EXPECT_TRUE(std::equal(got.pinning.begin(), got.pinning.end(), ref.pinning.begin()));
  EXPECT_TRUE(std::equal(got.topology_id.begin(), got.topology_id.end(), ref.topology_id.begin()));
  (void)m;
}

TEST(KillAndResume, SigkillMidRunThenResumeEqualsUninterruptedRun) {
  const auto& ref = reference();
  const fs::path out = ref.dir / "killed.h5";
  const fs::path log = ref.dir / "killed.log";
  fs::remove(out);
  fs::remove_all(out.string() + ".parts");
  const pid_t pid = spawn_generate(ref.cfg, out, log, false);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_parts(pid, out, 3)) << "the generator finished before it could be killed";
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);
  ASSERT_TRUE(fs::exists(out));
  expect_readable_prefix(out);
  EXPECT_GT(dataset::DatasetReader(out).n_samples(), 0);
  // Without --resume the interrupted run is not silently restarted.
  auto r = test::run_pdma("generate --quiet --config " + test::q(ref.cfg) + " --out " + test::q(out));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--resume"), std::string::npos) << r.output;
  r = test::run_pdma("generate --quiet --resume --config " + test::q(ref.cfg) + " --out " + test::q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::summary_hash(r.output), ref.hash);
  EXPECT_FALSE(fs::exists(out.string() + ".parts"));
}

TEST(KillAndResume, RepeatedSigkillsAtArbitraryMoments) {
  const auto& ref = reference();
  const fs::path out = ref.dir / "many-kills.h5";
  const fs::path log = ref.dir / "many-kills.log";
  fs::remove(out);
  fs::remove_all(out.string() + ".parts");
  // Kills very early (during start-up, the first index), and later at staggered moments.
  for (int delay_ms : {0, 3, 10, 25, 60, 110, 170}) {
    const pid_t pid = spawn_generate(ref.cfg, out, log, true);
    ASSERT_GT(pid, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    kill(pid, SIGKILL);
    wait_exit(pid);
    if (fs::exists(out)) {
      // Either a readable incomplete file, or (if the run was fast enough to finish) the complete one.
      const dataset::DatasetReader r(out);
      if (!r.complete()) expect_readable_prefix(out);
    }
  }
  const auto r = test::run_pdma("generate --quiet --resume --config " + test::q(ref.cfg) + " --out " + test::q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::summary_hash(r.output), ref.hash);
}

TEST(KillAndResume, SigtermStopsAfterAChunkAndResumes) {
  const auto& ref = reference();
  const fs::path out = ref.dir / "terminated.h5";
  const fs::path log = ref.dir / "terminated.log";
  fs::remove(out);
  fs::remove_all(out.string() + ".parts");
  fs::remove(log);
  const pid_t pid = spawn_generate(ref.cfg, out, log, false);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_parts(pid, out, 2)) << "the generator finished before it could be stopped";
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(wait_exit(pid), 128 + SIGTERM);
  const auto log_text = test::run_command("cat " + test::q(log)).output;
  EXPECT_NE(log_text.find("--resume"), std::string::npos) << log_text;
  EXPECT_NE(log_text.find("\"interrupted\":true"), std::string::npos) << log_text;
  expect_readable_prefix(out);
  const auto r = test::run_pdma("generate --quiet --resume --threads 1 --config " + test::q(ref.cfg) + " --out " +
                                test::q(out));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::summary_hash(r.output), ref.hash);
}

}  // namespace
