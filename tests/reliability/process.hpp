// Running the pdma command as a child process for the reliability tests: argv (no shell), stdout and stderr
// captured separately, a wall-clock limit (a hang is a failure), and the raw wait status (a signal is a crash).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

extern char** environ;

namespace pdma::reliability {

/// How a child ended.
struct Outcome {
  bool exited = false;     ///< normal exit (else killed by a signal)
  int exit_code = -1;      ///< when exited
  int signal = 0;          ///< when killed
  bool timed_out = false;  ///< killed by us after the time limit
  std::string out, err;    ///< captured stdout / stderr
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Starts `exe args...` with stdout/stderr redirected to files; returns the pid (-1 on failure).
inline pid_t spawn(const std::string& exe, const std::vector<std::string>& args, const std::filesystem::path& out,
                   const std::filesystem::path& err) {
  std::vector<std::string> all{exe};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

/// Waits for `pid` at most `limit`; kills it (SIGKILL) and marks timed_out when the limit passes.
inline Outcome wait_for(pid_t pid, std::chrono::milliseconds limit) {
  Outcome o;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (true) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      o.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  o.exited = WIFEXITED(status);
  if (o.exited) o.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) o.signal = WTERMSIG(status);
  return o;
}

/// Polls (every 1 ms) until `pred` holds or the child exits; false when the child exited first. The child is not
/// reaped, so `wait_for` still reports how it ended.
template <class P> bool wait_until(pid_t pid, P pred, std::chrono::milliseconds limit = std::chrono::seconds(120)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (pred()) return true;
    siginfo_t info{};
    if (waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid)
      return pred();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return pred();
}

/// Number of finished part files (`*.h5`) in a generator's `OUT.parts` folder (0 when it does not exist).
inline std::size_t parts_in(const std::filesystem::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (auto it = std::filesystem::directory_iterator(dir, ec); !ec && it != std::filesystem::directory_iterator();
       it.increment(ec))
    if (it->path().extension() == ".h5") ++n;
  return n;
}

/// Runs pdma to completion (or the limit) in `scratch`-named capture files.
inline Outcome run(const std::string& exe, const std::vector<std::string>& args, const std::filesystem::path& capture,
                   std::chrono::milliseconds limit = std::chrono::seconds(120)) {
  const auto out = capture.string() + ".stdout", err = capture.string() + ".stderr";
  const pid_t pid = spawn(exe, args, out, err);
  Outcome o;
  if (pid < 0) return o;
  o = wait_for(pid, limit);
  o.out = slurp(out);
  o.err = slurp(err);
  return o;
}

/// Text that a sanitizer prints when it finds something (ASan, UBSan, LSan).
inline bool has_sanitizer_report(const std::string& err) {
  return err.find("AddressSanitizer") != std::string::npos || err.find("runtime error:") != std::string::npos ||
         err.find("LeakSanitizer") != std::string::npos || err.find("UndefinedBehaviorSanitizer") != std::string::npos;
}

/// A fresh scratch folder PDMA_TEST_TMP/<name>-<pid> (one per test process: ctest runs tests in parallel).
inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(PDMA_TEST_TMP) / (name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

/// The content hash in the final JSON line `pdma generate` prints ("" when there is none).
inline std::string hash_of(const std::string& stdout_text) {
  const auto at = stdout_text.rfind('{');
  if (at == std::string::npos) return "";
  const nlohmann::json j = nlohmann::json::parse(stdout_text.substr(at), nullptr, false);
  return j.is_object() && j.contains("content_hash") ? j["content_hash"].get<std::string>() : "";
}

}  // namespace pdma::reliability
