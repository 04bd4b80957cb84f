// The powerflow and modes commands: results through the CLI, bad cases exit 2 with the field named.
#include <gtest/gtest.h>

#include <fstream>

#include "helpers.hpp"

namespace {
std::string exe() { return std::string("'") + PDMA_EXE + "'"; }

std::string write_case(const nlohmann::json& j, const std::string& name) {
  const auto p = mgtest::tmp_file(name);
  std::ofstream(p) << j.dump(1);
  return p.string();
}
}  // namespace

TEST(MicrogridCli, PowerflowJsonMatchesTableTwo) {
  std::string out;
  ASSERT_EQ(mgtest::run(exe() + " powerflow --case " + mgtest::case_path("mg38").string() + " --json", out), 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_TRUE(j.at("converged").get<bool>());
  EXPECT_EQ(j.at("mode"), "secondary");
  EXPECT_NEAR(j.at("dgs")[0].at("omega_nl").get<double>(), 1.000763, 2e-6);
  EXPECT_NEAR(j.at("buses")[3].at("theta_deg").get<double>(), 1.22, 0.01);  // node 4, Table II
  EXPECT_NEAR(j.at("dgs")[3].at("V_nl").get<double>(), 1.0387, 1e-4);       // DG4 = node 32
}

TEST(MicrogridCli, PowerflowCsvAndPrimaryMode) {
  std::string out;
  ASSERT_EQ(mgtest::run(exe() + " powerflow --case " + mgtest::case_path("dg4").string() + " --mode primary --csv", out), 0);
  EXPECT_NE(out.find("bus,V,theta_deg,P,Q,dg,omega_nl,V_nl,P_G,Q_G"), std::string::npos) << out;
  EXPECT_NE(out.find("mode primary"), std::string::npos);
}

TEST(MicrogridCli, ModesAndSweep) {
  std::string out;
  ASSERT_EQ(mgtest::run(exe() + " modes --case " + mgtest::case_path("dg4").string() + " --json --top 2", out), 0) << out;
  const auto j = nlohmann::json::parse(out);
  EXPECT_TRUE(j.at("analysis").at("stable").get<bool>());
  EXPECT_EQ(j.at("analysis").at("removed_states")[0], "DG1.delta");
  EXPECT_EQ(j.at("analysis").at("modes")[0].at("states").size(), 2u);
  ASSERT_EQ(mgtest::run(exe() + " modes --case " + mgtest::case_path("dg4").string() +
                            " --sweep mp --from 0.5 --to 2 --steps 3 --csv", out), 0) << out;
  EXPECT_NE(out.find("factor,mode,real,imag"), std::string::npos);
  EXPECT_NE(out.find("\n2,"), std::string::npos);  // the factor-2 point is there
}

TEST(MicrogridCli, BadCasesExitTwoWithTheFieldNamed) {
  struct Bad {
    std::string what, needle;
    nlohmann::json j;
  };
  std::vector<Bad> bad;
  auto base = mgtest::case_json("dg4");
  auto j = base;
  j["extra"] = 1;
  bad.push_back({"unknown key", "'extra': unknown key", j});
  j = base;
  j["lines"][0]["from"] = 42;
  bad.push_back({"dangling bus", "lines[0].from", j});
  j = base;
  j["lines"][0]["X"] = -0.1;
  bad.push_back({"non-positive impedance", "lines[0].X", j});
  j = base;
  j["dgs"][1].erase("inverter");
  bad.push_back({"DG without parameters", "dgs[1].inverter", j});
  j = base;
  j["buses"].push_back({{"id", 9}});
  bad.push_back({"island with no DG", "no DG", j});
  j = base;
  j["dgs"][1]["id"] = 1;
  bad.push_back({"duplicate id", "duplicate DG id", j});
  for (const Bad& b : bad) {
    const std::string file = write_case(b.j, "bad_case.json");
    for (const char* cmd : {" powerflow --case ", " modes --case "}) {
      std::string out;
      EXPECT_EQ(mgtest::run(exe() + cmd + file, out), 2) << b.what << ": " << out;
      EXPECT_NE(out.find(b.needle), std::string::npos) << b.what << ": " << out;
      EXPECT_NE(out.find("bad_case.json"), std::string::npos) << out;
    }
  }
  std::string out;
  EXPECT_EQ(mgtest::run(exe() + " powerflow --case /nonexistent/case.json", out), 2) << out;
  EXPECT_EQ(mgtest::run(exe() + " modes --case " + mgtest::case_path("dg4").string() + " --sweep Kxx", out), 2) << out;
  EXPECT_EQ(mgtest::run(exe() + " powerflow --case " + mgtest::case_path("dg4").string() + " --mode tertiary", out), 2);
}
