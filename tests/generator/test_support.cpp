#include "test_support.hpp"

#include <sys/wait.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace pdma::test {

std::filesystem::path scratch(const std::string& name) {
  // ctest runs every TEST in its own process, in parallel: one directory per test and fixture.
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string test_name = info ? std::string(info->test_suite_name()) + "." + info->name() : "none";
  const std::filesystem::path dir = std::filesystem::path(PDMA_TEST_TMP) / ("generator-" + name + "-" + test_name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

nlohmann::json small_config(int n_agents, std::int64_t n_topologies, int chunk_size, std::uint64_t seed) {
  return {{"n_agents", n_agents},
          {"topology", {{"model", "watts_strogatz"}, {"k", 4}, {"p", 0.2}}},
          {"n_topologies", n_topologies},
          {"disruption", {{"include_disconnected", true}}},
          {"labeler", "exact"},
          {"seed", seed},
          {"chunk_size", chunk_size}};
}

std::filesystem::path write_json(const std::filesystem::path& path, const nlohmann::json& j) {
  std::ofstream(path) << j.dump(2) << "\n";
  return path;
}

CommandResult run_command(const std::string& command_line) {
  CommandResult r;
  FILE* p = popen((command_line + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = pclose(p);
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  else if (WIFSIGNALED(status)) r.exit_code = 128 + WTERMSIG(status);
  return r;
}

std::string q(const std::filesystem::path& p) {
  std::string s(1, '\'');
  s.append(p.string());
  s.push_back('\'');
  return s;
}

CommandResult run_pdma(const std::string& args) { return run_command(q(PDMA_EXE) + " " + args); }

std::string summary_hash(const std::string& output) {
  std::istringstream in(output);
  std::string line, hash;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != '{') continue;
    const auto j = nlohmann::json::parse(line, nullptr, false);
    if (!j.is_discarded() && j.contains("content_hash")) hash = j["content_hash"].get<std::string>();
  }
  return hash;
}

}  // namespace pdma::test
