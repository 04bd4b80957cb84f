// Helpers for the generator tests: scratch files, configs, running the pdma binary.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pdma::test {

/// A fresh, empty scratch directory for the running test (under PDMA_TEST_TMP; the test name is appended).
std::filesystem::path scratch(const std::string& name);

/// A small Watts-Strogatz config (N agents, k = 4, p = 0.2, exact labels).
nlohmann::json small_config(int n_agents = 8, std::int64_t n_topologies = 40, int chunk_size = 7,
                            std::uint64_t seed = 11);

/// Writes JSON to a file and returns its path.
std::filesystem::path write_json(const std::filesystem::path& path, const nlohmann::json& j);

struct CommandResult {
  int exit_code = -1;  ///< exit status, or 128 + signal when killed by a signal
  std::string output;  ///< stdout and stderr together
};

/// Runs a shell command line (the output of stdout and stderr is captured).
CommandResult run_command(const std::string& command_line);

/// Runs `pdma <args>`.
CommandResult run_pdma(const std::string& args);

/// Quotes a path for the shell.
std::string q(const std::filesystem::path& p);

/// The content_hash field of the JSON summary line printed by `pdma generate` (empty if none).
std::string summary_hash(const std::string& output);

}  // namespace pdma::test
