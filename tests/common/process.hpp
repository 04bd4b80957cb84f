// Child processes for the tests that kill, signal or time the pdma command (generator, pipeline, reliability):
// argv without a shell, stdin from /dev/null, stdout and stderr to files, a wall-clock limit (a hang is a failure)
// and the raw wait status (a signal is not an exit code). Header-only; POSIX.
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

extern char** environ;

namespace pdma::test_process {

/// How a child ended.
struct Outcome {
  bool exited = false;     ///< normal exit (else killed by a signal)
  int exit_code = -1;      ///< when exited
  int signal = 0;          ///< when killed
  bool timed_out = false;  ///< killed by us after the time limit
  std::string out, err;    ///< captured stdout / stderr (filled by callers that read the files)

  /// The shell's convention: the exit code, or 128 + the signal number.
  int status() const noexcept { return exited ? exit_code : 128 + signal; }
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

enum class Output { truncate, append };

/// Starts `argv[0]` (a path, no PATH search) with the given arguments; stdout to `out`, stderr to `err`, or to `out`
/// as well when `err` is empty. Returns the pid, -1 on failure.
inline pid_t spawn(const std::vector<std::string>& argv, const std::filesystem::path& out,
                   const std::filesystem::path& err = {}, Output mode = Output::truncate) {
  if (argv.empty()) return -1;
  std::vector<std::string> copy = argv;
  std::vector<char*> ptrs;
  for (auto& a : copy) ptrs.push_back(a.data());
  ptrs.push_back(nullptr);
  const int flags = O_WRONLY | O_CREAT | (mode == Output::append ? O_APPEND : O_TRUNC);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), flags, 0644);
  if (err.empty()) posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  else posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), flags, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, copy[0].c_str(), &fa, nullptr, ptrs.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

/// Reaps `pid`, waiting at most `limit`; past it the child is SIGKILLed and the outcome marked timed_out.
inline Outcome wait_for(pid_t pid, std::chrono::milliseconds limit = std::chrono::minutes(5)) {
  Outcome o;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (true) {
    const pid_t r = waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0) return o;  // not our child, or already reaped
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

/// Polls (every 1 ms) until `pred` holds or the child exits; false when the child exited first (or `limit`
/// passed). The child is not reaped, so `wait_for` still reports how it ended.
template <class P>
bool wait_until(pid_t pid, P pred, std::chrono::milliseconds limit = std::chrono::seconds(120)) {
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

}  // namespace pdma::test_process
