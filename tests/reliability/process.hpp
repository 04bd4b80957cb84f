// Running the pdma command as a child process for the reliability tests (on tests/common/process.hpp): capture
// files, part counting, sanitizer reports, scratch folders.
#pragma once

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../common/process.hpp"

namespace pdma::reliability {

using test_process::Outcome;
using test_process::slurp;
using test_process::wait_for;
using test_process::wait_until;

/// Starts `exe args...` with stdout and stderr to separate files; returns the pid (-1 on failure).
inline pid_t spawn(const std::string& exe, const std::vector<std::string>& args, const std::filesystem::path& out,
                   const std::filesystem::path& err) {
  std::vector<std::string> argv{exe};
  argv.insert(argv.end(), args.begin(), args.end());
  return test_process::spawn(argv, out, err);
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
