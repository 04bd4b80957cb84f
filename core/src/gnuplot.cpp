// gnuplot as a child process (gnuplot.hpp).
#include "pdma/core/gnuplot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

extern char** environ;

namespace pdma {

namespace fs = std::filesystem;

fs::path find_gnuplot() {
  const char* path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path p = fs::path(dir) / "gnuplot";
    if (::access(p.c_str(), X_OK) == 0) return p;
  }
  throw std::runtime_error("gnuplot is not on PATH: install it (Debian: apt-get install gnuplot-nox) to draw figures");
}

std::string gnuplot_quoted(const fs::path& p) {
  std::string out = "'";
  for (char c : p.string()) {
    out += c;
    if (c == '\'') out += '\'';
  }
  return out + "'";
}

void run_gnuplot(const fs::path& script) {
  const fs::path gnuplot = find_gnuplot();
  const fs::path errfile = fs::path(script).replace_extension(".err");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, errfile.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  const std::string g = gnuplot.string(), s = script.string();
  char* argv[] = {const_cast<char*>(g.c_str()), const_cast<char*>(s.c_str()), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, g.c_str(), &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start " + g + ": " + std::strerror(rc));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error("waiting for gnuplot failed");
  std::stringstream err;
  {
    std::ifstream in(errfile);
    err << in.rdbuf();
  }
  std::error_code ec;
  fs::remove(errfile, ec);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("gnuplot failed on " + s + ": " + err.str());
}

}  // namespace pdma
