// Shared helpers of the microgrid tests.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "pdma/core/json_reader.hpp"
#include "pdma/microgrid/case.hpp"

namespace mgtest {

inline std::filesystem::path case_path(const std::string& name) {
  return std::filesystem::path(PDMA_SOURCE_DIR) / "cases" / (name + ".json");
}

inline nlohmann::json case_json(const std::string& name) { return pdma::io::read_json_file(case_path(name)); }

inline std::filesystem::path tmp_file(const std::string& name) {
  // One folder per test process: ctest runs the tests of one binary in parallel processes.
  std::string folder = "p";  // appended, not "p" + ...: GCC 12 warns falsely (-Wrestrict) on the latter
  folder += std::to_string(getpid());
  const std::filesystem::path dir = std::filesystem::path(PDMA_TEST_TMP) / folder;
  std::filesystem::create_directories(dir);
  return dir / name;
}

/// Runs a shell command; returns its exit code and captures stdout (and stderr) into `out`.
inline int run(const std::string& cmd, std::string& out) {
  // One file per test process: ctest runs tests in parallel processes.
  const std::filesystem::path f = tmp_file("cmd_output_" + std::to_string(::getpid()) + ".txt");
  const int rc = std::system((cmd + " > '" + f.string() + "' 2>&1").c_str());
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  out = ss.str();
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/// A one-DG microgrid (JSON, p.u.): DG at bus 1, line 1-2, RL load at bus 2; Pogaku inverter.
inline nlohmann::json one_dg_case(double R1, double X1, double R2, double X2, double rN) {
  nlohmann::json inv = {{"omega_c", 31.41}, {"rf", 0.00689}, {"Lf", 0.02922}, {"Cf", 0.228}, {"rc", 0.002067},
                        {"Lc", 0.007576}, {"Kpv", 0.7258}, {"Kiv", 5661.0}, {"Kpc", 0.7233}, {"Kic", 1102.0},
                        {"F", 0.75}};
  return {{"name", "one-dg"},
          {"units", "pu"},
          {"base", {{"S_VA", 1e4}, {"V_V", 380.0}, {"f_Hz", 50.0}}},
          {"virtual_resistance", rN},
          {"buses", {{{"id", 1}}, {{"id", 2}}}},
          {"lines", {{{"from", 1}, {"to", 2}, {"R", R1}, {"X", X1}}}},
          {"loads", {{{"bus", 2}, {"model", "impedance"}, {"R", R2}, {"X", X2}}}},
          {"dgs", {{{"id", 1}, {"bus", 1}, {"mp", 0.003}, {"nq", 0.03}, {"rating", 1.0}, {"omega_nl", 1.0},
                    {"V_nl", 1.02}, {"inverter", inv}}}},
          {"secondary", {{"omega_ref", 1.0}, {"V_ref", 1.0}, {"Cv", 30.0}, {"C_omega", 30.0}, {"CP", 30.0},
                         {"Cgv", 1.0}, {"Cg_omega", 1.0}, {"communication", nlohmann::json::array()},
                         {"pinned", {1}}}}};
}

}  // namespace mgtest
