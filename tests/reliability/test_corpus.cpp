// The malformed-input corpus (tests/data/bad/, manifest.json): every file is run through the pdma command that reads
// it, which must refuse it cleanly: exit code 2 (not a signal, not a hang, not "failed" = 1), one line on stderr
// naming the file and holding the manifest's expected text (the field and what was expected), no sanitizer report
// (this test also runs in the ASan/UBSan build), and no output file left behind (each case runs with an empty
// scratch folder as its output location, which must still be empty afterwards).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "process.hpp"

namespace {

namespace fs = std::filesystem;
namespace rel = pdma::reliability;

const fs::path kBad = fs::path(PDMA_SOURCE_DIR) / "tests" / "data" / "bad";

struct Case {
  std::string file;               ///< relative to tests/data/bad
  std::vector<std::string> args;  ///< with {file}, {tmp} (the empty output folder), {bad}, {src} placeholders
  std::string expect;             ///< substring of the one-line message
  std::string requires_command;   ///< subcommand that must exist (else the case is skipped)
};

std::vector<Case> load_manifest() {
  std::vector<Case> cases;
  std::ifstream in(kBad / "manifest.json");
  if (!in) return cases;
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const auto& e : j.at("cases")) {
    Case c;
    c.file = e.at("file").get<std::string>();
    c.args = e.at("args").get<std::vector<std::string>>();
    c.expect = e.at("expect").get<std::string>();
    c.requires_command = c.args.empty() ? "" : c.args.front();
    cases.push_back(std::move(c));
  }
  return cases;
}

std::string substitute(std::string s, const std::map<std::string, std::string>& vars) {
  for (const auto& [k, v] : vars)
    for (std::size_t at = s.find(k); at != std::string::npos; at = s.find(k, at + v.size())) s.replace(at, k.size(), v);
  return s;
}

bool has_subcommand(const std::string& name) {
  static std::map<std::string, bool> known;
  if (auto it = known.find(name); it != known.end()) return it->second;
  const fs::path cap = fs::path(PDMA_TEST_TMP) / ("help-" + name + "-" + std::to_string(getpid()));
  const rel::Outcome o = rel::run(PDMA_EXE, {name, "--help"}, cap);
  return known[name] = o.exited && o.exit_code == 0;
}

std::string test_name(const Case& c) {
  std::string n = c.file;
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
}

class Corpus : public ::testing::TestWithParam<Case> {};

TEST_P(Corpus, RefusedCleanly) {
  const Case& c = GetParam();
  const fs::path file = kBad / c.file;
  ASSERT_TRUE(fs::exists(file)) << file;
  if (!c.requires_command.empty() && !has_subcommand(c.requires_command))
    GTEST_SKIP() << "pdma has no '" << c.requires_command << "' subcommand yet";
  const fs::path tmp = fs::path(PDMA_TEST_TMP) / ("corpus-" + test_name(c) + "-" + std::to_string(getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp / "out");
  const std::map<std::string, std::string> vars = {
      {"{file}", file.string()}, {"{tmp}", (tmp / "out").string()}, {"{bad}", kBad.string()},
      {"{src}", PDMA_SOURCE_DIR}};
  std::vector<std::string> args;
  for (const auto& a : c.args) args.push_back(substitute(a, vars));
  const rel::Outcome o = rel::run(PDMA_EXE, args, tmp / "capture", std::chrono::seconds(120));
  EXPECT_FALSE(o.timed_out) << "hung: " << c.file;
  ASSERT_TRUE(o.exited) << c.file << ": killed by signal " << o.signal << "\n" << o.err;
  EXPECT_EQ(o.exit_code, 2) << c.file << "\n" << o.err;
  EXPECT_FALSE(rel::has_sanitizer_report(o.err)) << o.err;
  // One line: the message. It names the file (as given on the command line) and holds the expected text.
  std::string msg = o.err;
  while (!msg.empty() && msg.back() == '\n') msg.pop_back();
  EXPECT_EQ(std::count(msg.begin(), msg.end(), '\n'), 0) << "more than one line on stderr:\n" << o.err;
  EXPECT_NE(msg.find(file.string()), std::string::npos) << "the message does not name the file:\n" << msg;
  EXPECT_NE(msg.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in:\n" << msg;
  // Nothing left behind: no output file, no temporary file, no .parts folder.
  std::vector<std::string> left;
  for (const auto& e : fs::recursive_directory_iterator(tmp / "out")) left.push_back(e.path().string());
  EXPECT_TRUE(left.empty()) << "left behind: " << (left.empty() ? "" : left.front());
  fs::remove_all(tmp);
}

INSTANTIATE_TEST_SUITE_P(Bad, Corpus, ::testing::ValuesIn(load_manifest()),
                         [](const ::testing::TestParamInfo<Case>& info) { return test_name(info.param); });

TEST(CorpusManifest, CoversEveryFileAndEveryFormat) {
  const auto cases = load_manifest();
  std::set<std::string> listed;
  for (const auto& c : cases) listed.insert(c.file);
  EXPECT_EQ(listed.size(), cases.size()) << "a file is listed twice";
  std::map<std::string, int> per_format;
  for (const auto& e : fs::recursive_directory_iterator(kBad)) {
    if (!e.is_regular_file()) continue;
    const std::string rel_path = fs::relative(e.path(), kBad).generic_string();
    const std::string top = rel_path.substr(0, rel_path.find('/'));
    if (rel_path.find('/') == std::string::npos || top == "good") continue;  // scripts, manifest, valid inputs
    EXPECT_TRUE(listed.count(rel_path)) << rel_path << " is in the corpus but not in manifest.json";
    ++per_format[top];
  }
  for (const char* f : {"graph", "dataset-config", "trainer-config", "model", "case", "scenario", "dataset-h5", "run-h5"})
    EXPECT_GE(per_format[f], 3) << "format " << f;
  EXPECT_GE(cases.size(), 40u);
}

}  // namespace
