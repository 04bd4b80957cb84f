// Scenario files: the shipped paper cases, the canonical round trip, and every kind of bad scenario.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pdma/core/error.hpp"
#include "pdma/simulation/scenario.hpp"

namespace ps = pdma::simulation;
using pdma::pinning::Edge;

namespace {

const std::string kDir = std::string(PDMA_SOURCE_DIR) + "/cases/scenarios/";

// The paper's 38-node microgrid as plain data: nodes 1..38, loads at 2..28, DG1..DG10, and the communication
// graph G^a of cases/comm/paper-ga.json (the reconstruction of ../shared/data/paper_comm_graph.json), 0-based.
ps::CaseInfo mg38() {
  ps::CaseInfo c;
  c.name = "mg38";
  for (int i = 1; i <= 38; ++i) c.node_ids.push_back(i);
  for (int i = 2; i <= 28; ++i) c.load_node_ids.push_back(i);
  c.n_dg = 10;
  const int links[20][2] = {{1, 3}, {1, 5}, {1, 6}, {1, 7}, {1, 10}, {2, 3}, {2, 4}, {2, 10}, {3, 4}, {3, 5},
                            {3, 7}, {3, 9}, {3, 10}, {4, 5}, {4, 6}, {4, 9}, {5, 6}, {6, 8}, {7, 9}, {8, 9}};
  for (const auto& l : links) c.comm_links.push_back({l[0] - 1, l[1] - 1});
  return c;
}

const char* kMinimal = R"({"duration": 2.0, "output_step": 0.01, "policy": {"kind": "exact"}, "events": [)";

// Parses `events` (a JSON array body) inside a minimal scenario and expects an InputError whose text contains
// every fragment.
void expect_error(const std::string& text, const std::vector<std::string>& fragments) {
  try {
    ps::parse_scenario_text(text, "bad.json");
    ADD_FAILURE() << "no error for: " << text;
  } catch (const pdma::InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("bad.json: field '", 0), 0u) << msg;
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

void expect_case_error(const std::string& events, const std::vector<std::string>& fragments,
                       const std::string& extra = "") {
  const ps::Scenario s = ps::parse_scenario_text(std::string(kMinimal) + events + "]" + extra + "}", "s.json");
  try {
    ps::validate_against_case(s, mg38(), "s.json");
    ADD_FAILURE() << "no error for: " << events << extra;
  } catch (const pdma::InputError& e) {
    const std::string msg = e.what();
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "'" << f << "' not in: " << msg;
  }
}

}  // namespace

TEST(Scenario, Case1IsThePapersFixedNetworkCase) {
  const ps::Scenario s = ps::read_scenario_file(kDir + "case1.json");
  EXPECT_EQ(s.case_name, "mg38");
  EXPECT_DOUBLE_EQ(s.duration, 6.5);
  ASSERT_EQ(s.events.size(), 3u);
  const std::vector<int> nodes{2, 3, 4, 5, 6, 7, 8, 9, 10};
  const double times[] = {0.5, 2.5, 4.5};
  const double mult[] = {0.5, 2.0, 1.0};  // relative to the case's original loads
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(s.events[k].kind, ps::EventKind::load_change);
    EXPECT_DOUBLE_EQ(s.events[k].time, times[k]);
    EXPECT_EQ(s.events[k].nodes, nodes);
    ASSERT_TRUE(s.events[k].multiplier.has_value());
    EXPECT_DOUBLE_EQ(*s.events[k].multiplier, mult[k]);
  }
  EXPECT_NO_THROW(ps::validate_against_case(s, mg38(), "case1.json"));
}

TEST(Scenario, Case2AddsTheTwoDisruptionsAndDnnPolicy) {
  const ps::Scenario s = ps::read_scenario_file(kDir + "case2.json");
  EXPECT_EQ(s.policy.kind, ps::PolicyKind::dnn);
  EXPECT_EQ(s.policy.model, "models/n10-ws-k4.json");
  EXPECT_DOUBLE_EQ(s.policy.rho_star, 10.0);
  ASSERT_EQ(s.events.size(), 5u);
  EXPECT_DOUBLE_EQ(s.events[1].time, 1.5);
  EXPECT_EQ(s.events[1].kind, ps::EventKind::link_failure);
  const std::vector<Edge> first{{0, 2}, {0, 4}, {0, 9}, {1, 2}, {1, 9}, {3, 4}, {5, 7}};
  EXPECT_EQ(s.events[1].links, first);
  EXPECT_DOUBLE_EQ(s.events[3].time, 3.5);
  EXPECT_EQ(s.events[3].links, (std::vector<Edge>{{0, 6}}));
  const ps::Scenario c1 = ps::read_scenario_file(kDir + "case1.json");
  for (int k : {0, 2, 4}) EXPECT_EQ(s.events[k], c1.events[k / 2]);  // the same load events as Case 1
  EXPECT_NO_THROW(ps::validate_against_case(s, mg38(), "case2.json"));
  // The model is found from the scenario's folder upwards (the repository's models/ folder).
  const auto p = ps::resolve_model_path(s.policy.model, kDir + "case2.json");
  EXPECT_TRUE(p == "models/n10-ws-k4.json" || p.string().find("models/n10-ws-k4.json") != std::string::npos);
}

TEST(Scenario, CanonicalJsonRoundTrips) {
  for (const char* f : {"case1.json", "case2.json"}) {
    const ps::Scenario s = ps::read_scenario_file(kDir + f);
    EXPECT_EQ(ps::parse_scenario_json(ps::to_json(s), "round-trip"), s) << f;
  }
  const ps::Scenario g = ps::parse_scenario_text(
      R"({"duration": 1, "policy": {"kind": "ga", "settings": {"population": 20, "seed": 7}},
          "events": [{"time": 0.2, "kind": "load", "nodes": [3, 4], "P": [0.1, 0.2], "Q": 0.05},
                     {"time": 0.3, "kind": "link_failure", "links": [[2, 1]]},
                     {"time": 0.4, "kind": "link_restoration", "links": [[1, 2]]},
                     {"time": 0.5, "kind": "dg_disconnection", "dg": 3}]})",
      "ga.json");
  EXPECT_EQ(g.policy.ga.population, 20);
  EXPECT_EQ(g.policy.ga.seed, 7u);
  EXPECT_EQ(g.events[0].p, (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(g.events[0].q, (std::vector<double>{0.05, 0.05}));
  EXPECT_EQ(g.events[1].links, (std::vector<Edge>{{0, 1}}));
  EXPECT_EQ(g.events[3].dg, 2);
  EXPECT_EQ(ps::parse_scenario_json(ps::to_json(g), "round-trip"), g);
  const ps::Scenario d = ps::default_scenario(3.0);
  EXPECT_TRUE(d.events.empty());
  EXPECT_EQ(ps::parse_scenario_json(ps::to_json(d), "round-trip"), d);
}

TEST(Scenario, RefusesMalformedScenarios) {
  const std::string m = kMinimal;
  expect_error(R"({"duration": 1, "colour": "red"})", {"colour", "unknown key"});
  expect_error(R"({"output_step": 0.1})", {"duration"});
  expect_error(R"({"duration": -1})", {"duration", "> 0"});
  expect_error(R"({"duration": 1, "output_step": 2})", {"output_step"});
  expect_error(R"({"duration": 1, "decision_delay": -0.1})", {"decision_delay"});
  expect_error(R"({"duration": 1, "solver": {"rtol": 2}})", {"solver.rtol"});
  expect_error(R"({"duration": 1, "solver": {"rtol": 1e-6, "tolerance": 1}})", {"solver.tolerance", "unknown key"});
  expect_error(R"({"duration": 1, "policy": {"kind": "magic"}})", {"policy.kind", "magic"});
  expect_error(R"({"duration": 1, "policy": {"kind": "fixed"}})", {"policy.set"});
  expect_error(R"({"duration": 1, "policy": {"kind": "fixed", "set": [1, 1]}})", {"policy.set[1]", "twice"});
  expect_error(R"({"duration": 1, "policy": {"kind": "fixed", "set": [0]}})", {"policy.set[0]"});
  expect_error(R"({"duration": 1, "policy": {"kind": "dnn"}})", {"policy.model"});
  expect_error(R"({"duration": 1, "policy": {"kind": "ga", "settings": {"population": 0}}})", {"policy.settings"});
  expect_error(R"({"duration": 1, "policy": {"kind": "exact", "rho_star": 0}})", {"policy.rho_star"});
  // Events: order, range, kinds, shapes.
  expect_error(m + R"({"time": 1.0, "kind": "load", "nodes": [2], "multiplier": 0.5},
                      {"time": 0.5, "kind": "load", "nodes": [2], "multiplier": 1}]})",
               {"events[1].time", "time order"});
  expect_error(m + R"({"time": 2.5, "kind": "load", "nodes": [2], "multiplier": 0.5}]})", {"events[0].time", "[0, 2"});
  expect_error(m + R"({"time": -0.1, "kind": "load", "nodes": [2], "multiplier": 0.5}]})", {"events[0].time"});
  expect_error(m + R"({"time": 0.1, "kind": "earthquake"}]})", {"events[0].kind", "earthquake"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [2], "multiplier": 0.5, "extra": 1}]})",
               {"events[0].extra", "unknown key"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [2]}]})", {"events[0]", "multiplier"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [2], "multiplier": 0.5, "P": 1}]})",
               {"events[0].multiplier", "not both"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [2, 3], "P": [1, 2, 3]}]})", {"events[0].P", "2 values"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [2, 2], "multiplier": 1}]})", {"events[0].nodes[1]", "twice"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [], "multiplier": 1}]})", {"events[0].nodes"});
  expect_error(m + R"({"time": 0.1, "kind": "load", "nodes": [2], "multiplier": -1}]})", {"events[0].multiplier"});
  expect_error(m + R"({"time": 0.1, "kind": "link_failure", "links": [[1]]}]})", {"events[0].links[0]", "two DG ids"});
  expect_error(m + R"({"time": 0.1, "kind": "link_failure", "links": [[1, 1]]}]})", {"events[0].links[0]", "different"});
  expect_error(m + R"({"time": 0.1, "kind": "link_failure", "links": [[0, 2]]}]})", {"events[0].links[0]", "1-based"});
  expect_error(m + R"({"time": 0.1, "kind": "link_failure", "links": [[1, "b"]]}]})", {"events[0].links[0][1]", "integer"});
  expect_error(m + R"({"time": 0.1, "kind": "link_failure", "links": [[1, 2], [2, 1]]}]})", {"events[0].links[1]", "twice"});
  expect_error(m + R"({"time": 0.1, "kind": "link_failure", "links": []}]})", {"events[0].links"});
  expect_error(m + R"({"time": 0.1, "kind": "dg_disconnection", "dg": 0}]})", {"events[0].dg"});
  EXPECT_THROW(ps::parse_scenario_text("{\"duration\": ", "cut.json"), pdma::InputError);
  EXPECT_THROW(ps::read_scenario_file(kDir + "no-such-scenario.json"), pdma::InputError);
}

TEST(Scenario, RefusesScenariosThatDoNotFitTheCase) {
  expect_case_error(R"({"time": 0.1, "kind": "load", "nodes": [2, 45], "multiplier": 0.5})",
                    {"s.json: field 'events[0].nodes[1]'", "node 45", "mg38"});
  expect_case_error(R"({"time": 0.1, "kind": "load", "nodes": [30], "multiplier": 0.5})",
                    {"events[0].nodes[0]", "no load"});
  expect_case_error(R"({"time": 0.1, "kind": "link_failure", "links": [[1, 2]]})",
                    {"events[0].links", "[1, 2]", "not a link"});
  expect_case_error(R"({"time": 0.1, "kind": "link_failure", "links": [[1, 11]]})", {"events[0].links", "DG11"});
  expect_case_error(R"({"time": 0.1, "kind": "link_failure", "links": [[1, 3]]},
                       {"time": 0.2, "kind": "link_failure", "links": [[3, 1]]})",
                    {"events[1].links", "already failed"});
  expect_case_error(R"({"time": 0.1, "kind": "link_restoration", "links": [[1, 3]]})",
                    {"events[0].links", "has not failed"});
  expect_case_error(R"({"time": 0.1, "kind": "link_restoration", "links": [[1, 2]]})",
                    {"events[0].links", "not a link"});
  expect_case_error(R"({"time": 0.1, "kind": "dg_disconnection", "dg": 11})", {"events[0].dg", "DG1..DG10"});
  expect_case_error(R"({"time": 0.1, "kind": "dg_disconnection", "dg": 4},
                       {"time": 0.2, "kind": "dg_disconnection", "dg": 4})",
                    {"events[1].dg", "already"});
  expect_case_error("", {"s.json: field 'case'", "dg4", "mg38"}, R"(, "case": "dg4")");
  // A failed link restored, then failed again, is fine.
  const ps::Scenario ok = ps::parse_scenario_text(
      std::string(kMinimal) + R"({"time": 0.1, "kind": "link_failure", "links": [[1, 3]]},
                                 {"time": 0.2, "kind": "link_restoration", "links": [[1, 3]]},
                                 {"time": 0.3, "kind": "link_failure", "links": [[1, 3]]}]})",
      "ok.json");
  EXPECT_NO_THROW(ps::validate_against_case(ok, mg38(), "ok.json"));
  // A fixed set naming a DG the case does not have.
  const ps::Scenario fx = ps::parse_scenario_text(R"({"duration": 1, "policy": {"kind": "fixed", "set": [1, 11]}})", "f.json");
  try {
    ps::validate_against_case(fx, mg38(), "f.json");
    ADD_FAILURE();
  } catch (const pdma::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("policy.set"), std::string::npos) << e.what();
  }
}

TEST(Scenario, StabilityConstrainedPoliciesParseAndRoundTrip) {
  const std::string head = R"({"format": "pdma-scenario", "version": 1, "duration": 1.0, "policy": )";
  const ps::Scenario e = ps::parse_scenario_text(head + R"({"kind": "exact-stable", "min_damping": 2.5}})", "e.json");
  EXPECT_EQ(e.policy.kind, ps::PolicyKind::exact_stable);
  EXPECT_EQ(ps::to_string(e.policy.kind), "exact-stable");
  EXPECT_DOUBLE_EQ(e.policy.min_damping, 2.5);
  EXPECT_EQ(ps::parse_scenario_json(ps::to_json(e), "round-trip"), e);
  const ps::Scenario d = ps::parse_scenario_text(
      head + R"({"kind": "dnn", "model": "m.json", "stability_screen": true, "min_damping": 1}})", "d.json");
  EXPECT_TRUE(d.policy.stability_screen);
  EXPECT_DOUBLE_EQ(d.policy.min_damping, 1.0);
  EXPECT_EQ(ps::parse_scenario_json(ps::to_json(d), "round-trip"), d);
  // Defaults: no screen, margin 0.
  const ps::Scenario x = ps::parse_scenario_text(head + R"({"kind": "exact-stable"}})", "x.json");
  EXPECT_DOUBLE_EQ(x.policy.min_damping, 0.0);
  // Bad margins and misplaced fields name the field.
  for (const std::string& bad : {std::string(R"({"kind": "exact-stable", "min_damping": -1})"),
                                 std::string(R"({"kind": "exact", "min_damping": 1})"),
                                 std::string(R"({"kind": "exact-stable", "stability_screen": true})")}) {
    try {
      ps::parse_scenario_text(head + bad + "}", "b.json");
      ADD_FAILURE() << bad;
    } catch (const pdma::InputError& ex) {
      EXPECT_NE(std::string(ex.what()).find("b.json: field 'policy."), std::string::npos) << ex.what();
    }
  }
}
