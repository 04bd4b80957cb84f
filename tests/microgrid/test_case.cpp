// Case files: the shipped cases load, units convert, and every kind of bad case is refused with the field named.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "helpers.hpp"
#include "pdma/core/error.hpp"
#include "pdma/microgrid/case.hpp"

using namespace pdma::microgrid;

TEST(MicrogridCase, ShippedCasesLoad) {
  const Case mg = load_case(mgtest::case_path("mg38"));
  EXPECT_EQ(mg.n_buses(), 38);
  EXPECT_EQ(mg.lines.size(), 37u);
  EXPECT_EQ(mg.n_dgs(), 10);
  EXPECT_EQ(mg.secondary.links.size(), 20u);
  EXPECT_EQ(mg.secondary.pinned, (std::vector<int>{0, 1, 5, 8}));  // DG1, DG2, DG6, DG9
  EXPECT_DOUBLE_EQ(mg.secondary.CP, 30.0);
  EXPECT_DOUBLE_EQ(mg.dgs[0].mp, 5.102e-3);  // Table I
  const Case m5 = load_case(mgtest::case_path("mg38-5dg"));
  EXPECT_EQ(m5.n_dgs(), 5);
  EXPECT_EQ(m5.n_buses(), 38);
  const Case d4 = load_case(mgtest::case_path("dg4"));
  EXPECT_EQ(d4.n_dgs(), 4);
  EXPECT_EQ(d4.control, ControlMode::Primary);
}

TEST(MicrogridCase, SiUnitsConvertToSystemPerUnit) {
  const Case d4 = load_case(mgtest::case_path("dg4"));
  const double Zb = 380.0 * 380.0 / 1e4, wb = 2 * std::numbers::pi * 50;
  EXPECT_NEAR(d4.lines[1].r, 0.35 / Zb, 1e-15);
  EXPECT_NEAR(d4.lines[1].x, 0.58 / Zb, 1e-15);
  EXPECT_NEAR(d4.dgs[0].mp, 9.4e-5 * 1e4 / wb, 1e-15);       // rad/s/W -> p.u.
  EXPECT_NEAR(d4.dgs[2].nq, 1.5e-3 * 1e4 / 380.0, 1e-15);    // V/var -> p.u.
  EXPECT_NEAR(d4.dgs[0].inverter.xf, wb * 1.35e-3 / Zb, 1e-15);
  EXPECT_NEAR(d4.dgs[0].inverter.bf, wb * 50e-6 * Zb, 1e-15);
  EXPECT_NEAR(d4.dgs[0].inverter.Kpc, 15.0 / Zb, 1e-12);
  EXPECT_NEAR(d4.dgs[0].inverter.Kiv, 420.0 * Zb, 1e-9);
  EXPECT_NEAR(d4.rN, 1e4 / Zb, 1e-9);
  EXPECT_NEAR(d4.secondary.V_ref, 1.0, 1e-15);
}

TEST(MicrogridCase, OwnRatingParametersScaleToSystemBase) {
  const InverterParams own = pogaku_per_unit();
  const InverterParams sys = inverter_to_system_base(own, 0.5);
  EXPECT_DOUBLE_EQ(sys.xf, own.xf / 0.5);     // impedances grow on a smaller DG
  EXPECT_DOUBLE_EQ(sys.Kpc, own.Kpc / 0.5);
  EXPECT_DOUBLE_EQ(sys.bf, own.bf * 0.5);     // admittances shrink
  EXPECT_DOUBLE_EQ(sys.Kiv, own.Kiv * 0.5);
  EXPECT_DOUBLE_EQ(sys.omega_c, own.omega_c);
  // Pogaku's 1.35 mH at 50 Hz on 381 V, 10 kVA: 0.02922 p.u.
  EXPECT_NEAR(own.xf, 2 * std::numbers::pi * 50 * 1.35e-3 / (381.0 * 381.0 / 1e4), 1e-12);
}

namespace {
/// Expects parse_case to throw InputError whose message contains every needle.
void expect_refused(const nlohmann::json& j, const std::vector<std::string>& needles) {
  try {
    (void)parse_case(j, "bad.json");
    ADD_FAILURE() << "accepted a bad case; expected an error mentioning " << needles.front();
  } catch (const pdma::InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("bad.json"), std::string::npos) << msg;
    for (const std::string& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "missing '" << n << "' in: " << msg;
  }
}
}  // namespace

TEST(MicrogridCase, RefusesUnknownKeys) {
  auto j = mgtest::case_json("dg4");
  j["colour"] = "blue";
  expect_refused(j, {"'colour'", "unknown key"});
  j = mgtest::case_json("dg4");
  j["dgs"][1]["inverter"]["Kxx"] = 1.0;
  expect_refused(j, {"dgs[1].inverter.Kxx", "unknown key"});
  j = mgtest::case_json("dg4");
  j["lines"][0]["B"] = 1.0;
  expect_refused(j, {"lines[0].B", "unknown key"});
}

TEST(MicrogridCase, RefusesDanglingBus) {
  auto j = mgtest::case_json("dg4");
  j["lines"][2]["to"] = 99;
  expect_refused(j, {"lines[2].to", "bus 99"});
  j = mgtest::case_json("dg4");
  j["loads"][0]["bus"] = 7;
  expect_refused(j, {"loads[0].bus", "bus 7"});
  j = mgtest::case_json("dg4");
  j["dgs"][3]["bus"] = 0;
  expect_refused(j, {"dgs[3].bus", "bus 0"});
}

TEST(MicrogridCase, RefusesNonPositiveImpedance) {
  auto j = mgtest::case_json("dg4");
  j["lines"][1]["X"] = 0.0;
  expect_refused(j, {"lines[1].X", "positive"});
  j = mgtest::case_json("dg4");
  j["lines"][1]["R"] = -0.1;
  expect_refused(j, {"lines[1].R", "non-negative"});
  j = mgtest::case_json("dg4");
  j["loads"][1]["X"] = -1.0;
  expect_refused(j, {"loads[1].X", "positive"});
  j = mgtest::case_json("dg4");
  j["dgs"][0]["inverter"]["Lf"] = 0.0;
  expect_refused(j, {"dgs[0].inverter.Lf", "positive"});
}

TEST(MicrogridCase, RefusesDgWithoutParameters) {
  auto j = mgtest::case_json("dg4");
  j["dgs"][2].erase("inverter");
  expect_refused(j, {"dgs[2].inverter", "missing"});
  j = mgtest::case_json("dg4");
  j["dgs"][2]["inverter"].erase("Kic");
  expect_refused(j, {"dgs[2].inverter.Kic", "missing"});
  j = mgtest::case_json("dg4");
  j["dgs"][0].erase("mp");
  expect_refused(j, {"dgs[0].mp", "missing"});
}

TEST(MicrogridCase, RefusesIslandWithoutDg) {
  auto j = mgtest::case_json("dg4");
  j["buses"].push_back({{"id", 5}});
  j["buses"].push_back({{"id", 6}});
  j["lines"].push_back({{"from", 5}, {"to", 6}, {"R", 0.1}, {"X", 0.1}});
  j["loads"].push_back({{"bus", 6}, {"model", "impedance"}, {"R", 3.0}, {"X", 1.0}});
  expect_refused(j, {"island of buses 5, 6", "no DG"});
  j = mgtest::case_json("dg4");
  j["lines"].erase(1);  // split {1,2} from {3,4}: both islands have DGs, but a case is one island
  expect_refused(j, {"2 islands"});
}

TEST(MicrogridCase, RefusesDuplicateIds) {
  auto j = mgtest::case_json("dg4");
  j["buses"][3]["id"] = 2;
  expect_refused(j, {"buses[3].id", "duplicate bus id 2"});
  j = mgtest::case_json("dg4");
  j["dgs"][3]["id"] = 1;
  expect_refused(j, {"dgs[3].id", "duplicate DG id 1"});
  j = mgtest::case_json("dg4");
  j["secondary"]["communication"].push_back({2, 1});
  expect_refused(j, {"secondary.communication[3]", "duplicate link"});
  j = mgtest::case_json("dg4");
  j["secondary"]["pinned"] = {1, 1};
  expect_refused(j, {"secondary.pinned[1]", "twice"});
}

TEST(MicrogridCase, RefusesBadValuesAndTypes) {
  auto j = mgtest::case_json("dg4");
  j["units"] = "kV";
  expect_refused(j, {"'units'", "\"pu\" or \"si\""});
  j = mgtest::case_json("dg4");
  j["dgs"][0]["mp"] = "big";
  expect_refused(j, {"dgs[0].mp", "expected a number"});
  j = mgtest::case_json("dg4");
  j["secondary"]["pinned"] = {7};
  expect_refused(j, {"secondary.pinned[0]", "DG 7"});
  j = mgtest::case_json("mg38");
  j["lines"][0]["L"] = 1e-3;
  expect_refused(j, {"lines[0].L"});
}
