// Entry point of `pdma`. Exit codes: 0 success; 1 a command ran and reported failure (or an internal error);
// 2 bad input or usage (one line on stderr: which file, which field, what was expected).
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>
#include <stdexcept>
#include <utility>
#include <vector>

#include "command.hpp"
#include "pdma/core/error.hpp"
#include "pdma/core/version.hpp"

namespace pdma::cli {
namespace {
std::vector<std::pair<std::string, Setup>>& registry() {
  static std::vector<std::pair<std::string, Setup>> r;
  return r;
}
int g_exit_code = 0;
}  // namespace

Registration::Registration(std::string name, Setup setup) { registry().emplace_back(std::move(name), std::move(setup)); }
void set_exit_code(int code) { g_exit_code = code; }

}  // namespace pdma::cli

int main(int argc, char** argv) {
  using namespace pdma::cli;
  CLI::App app{"pdma: pinning-based distributed multi-agent secondary control for islanded microgrids"};
  app.set_version_flag("--version", std::string("pdma ") + pdma::kVersion);
  app.require_subcommand(1);
  auto& reg = registry();
  std::sort(reg.begin(), reg.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [name, setup] : reg) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "pdma: error: " << e.what() << " (see pdma --help)\n";
    return 2;
  } catch (const pdma::InputError& e) {
    std::cerr << "pdma: error: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "pdma: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "pdma: failed: " << e.what() << "\n";
    return 1;
  }
  std::fflush(stdout);
  return g_exit_code;
}
