// Config parsing: every bad setting is refused with the file, the field and what was expected.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/generator/config.hpp"
#include "test_support.hpp"

namespace {

using pdma::generator::parse_config;
using pdma::test::small_config;

/// Parsing `j` must throw an InputError whose message names the source and contains `field` and `expect`.
void expect_refused(const nlohmann::json& j, const std::string& field, const std::string& expect) {
  try {
    (void)parse_config(j, "cfg.json");
    ADD_FAILURE() << "accepted: " << j.dump();
  } catch (const pdma::InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cfg.json"), std::string::npos) << m;
    EXPECT_NE(m.find("'" + field + "'"), std::string::npos) << m;
    EXPECT_NE(m.find(expect), std::string::npos) << m;
  }
}

TEST(GeneratorConfig, ParsesAndFillsDefaults) {
  const auto c = parse_config(small_config(10, 100, 9, 5), "cfg.json");
  EXPECT_EQ(c.n_agents, 10);
  EXPECT_EQ(c.topology.k, 4);
  EXPECT_DOUBLE_EQ(c.topology.p, 0.2);
  EXPECT_EQ(c.n_topologies, 100);
  EXPECT_EQ(c.chunk_size, 9);
  EXPECT_EQ(c.n_chunks(), 12);
  EXPECT_EQ(c.seed, 5u);
  EXPECT_DOUBLE_EQ(c.rate.control_gain, 30.0);
  EXPECT_DOUBLE_EQ(c.rate.pinning_gain, 1.0);
  EXPECT_DOUBLE_EQ(c.rate.rho_star, 10.0);
  EXPECT_FALSE(c.dedupe);
  // The canonical form parses back to the same canonical form.
  const auto again = parse_config(c.to_json(), "canonical");
  EXPECT_EQ(again.canonical_json(), c.canonical_json());
}

TEST(GeneratorConfig, AutoLabelerIsExactUpTo20Agents) {
  auto j = small_config(20);
  j["labeler"] = "auto";
  EXPECT_EQ(parse_config(j, "c").label_solver(), pdma::pinning::SolverKind::exact);
  j["n_agents"] = 21;
  EXPECT_EQ(parse_config(j, "c").label_solver(), pdma::pinning::SolverKind::ga);
}

TEST(GeneratorConfig, RefusesBadSettings) {
  auto j = small_config();
  j["colour"] = "red";
  expect_refused(j, "colour", "unknown key");

  j = small_config();
  j["topology"]["beta"] = 1;
  expect_refused(j, "topology.beta", "unknown key");

  j = small_config();
  j["n_agents"] = 0;
  expect_refused(j, "n_agents", "2..255");

  j = small_config();
  j["topology"]["k"] = 3;
  expect_refused(j, "topology.k", "even");

  j = small_config(8);
  j["topology"]["k"] = 8;
  expect_refused(j, "topology.k", "k < n_agents");

  j = small_config();
  j["topology"]["p"] = 1.5;
  expect_refused(j, "topology.p", "[0, 1]");

  j = small_config();
  j["topology"]["p"] = -0.1;
  expect_refused(j, "topology.p", "[0, 1]");

  for (const char* gain : {"control_gain", "pinning_gain", "rho_star"}) {
    j = small_config();
    j[gain] = 0.0;
    expect_refused(j, gain, "> 0");
    j[gain] = -3.0;
    expect_refused(j, gain, "> 0");
  }

  j = small_config();
  j["chunk_size"] = 0;
  expect_refused(j, "chunk_size", ">= 1");

  j = small_config();
  j["n_topologies"] = 0;
  expect_refused(j, "n_topologies", "1..");

  j = small_config();
  j["exact_node_limit"] = -5;
  expect_refused(j, "exact_node_limit", ">= 0");
  j.erase("exact_node_limit");

  j = small_config(129);
  j["labeler"] = "exact";
  expect_refused(j, "labeler", "N <= 128");

  j = small_config();
  j["labeler"] = "oracle";
  expect_refused(j, "labeler", "\"exact\", \"ga\" or \"auto\"");

  j = small_config();
  j["topology"]["model"] = "lattice";
  expect_refused(j, "topology.model", "watts_strogatz");

  j = small_config();
  j["seed"] = "seven";
  expect_refused(j, "seed", "integer");

  j = small_config();
  j.erase("seed");
  expect_refused(j, "seed", "missing");

  j = small_config();
  j["ga"] = {{"population", 0}};
  expect_refused(j, "ga", "population");
}

TEST(GeneratorConfig, CliReportsBadConfigWithExit2) {
  const auto dir = pdma::test::scratch("badcfg");
  auto j = small_config();
  j["topology"]["k"] = 5;
  const auto cfg = pdma::test::write_json(dir / "odd-k.json", j);
  const auto r = pdma::test::run_pdma("generate --quiet --config " + pdma::test::q(cfg) + " --out " +
                                      pdma::test::q(dir / "x.h5"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("odd-k.json"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("topology.k"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.h5"));
}

TEST(GeneratorConfig, FirstDifferenceNamesTheField) {
  auto a = parse_config(small_config(), "a");
  auto b = a;
  b.topology.k = 2;
  EXPECT_EQ(pdma::generator::first_difference(a.canonical_json(), b.canonical_json()), "topology.k");
  EXPECT_EQ(pdma::generator::first_difference(a.canonical_json(), a.canonical_json()), "");
}

// Every dataset config the repository ships reads and validates (the scale chains' configs are run by
// scale_chain_tests; the others only by hand).
TEST(GeneratorConfig, EveryShippedDatasetConfigReads) {
  namespace fs = std::filesystem;
  int count = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(PDMA_SOURCE_DIR) / "datasets")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW((void)pdma::generator::read_config_file(entry.path()));
    ++count;
  }
  EXPECT_GE(count, 8);
}

// The proven N = 50 test set holds the graphs of the first topologies of the GA-labelled one: the same generator
// settings and seed (topology t draws from derive_seed(seed, {t}), whatever the labeller and the topology count),
// fewer topologies, labels run to proof.
TEST(GeneratorConfig, ProvenN50TestSetIsAPrefixOfTheGaTestSet) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(PDMA_SOURCE_DIR) / "datasets";
  const auto ga = pdma::generator::read_config_file(dir / "n50-ws-k4.test.json");
  const auto exact = pdma::generator::read_config_file(dir / "n50-ws-k4.test-exact.json");
  EXPECT_EQ(ga.label_solver(), pdma::pinning::SolverKind::ga);
  EXPECT_EQ(exact.label_solver(), pdma::pinning::SolverKind::exact);
  EXPECT_EQ(exact.exact_node_limit, 0);
  EXPECT_LE(exact.n_topologies, ga.n_topologies);
  nlohmann::json a = ga.to_json(), b = exact.to_json();
  for (const char* key : {"description", "labeler", "n_topologies", "ga", "exact_node_limit", "chunk_size"}) {
    a.erase(key);
    b.erase(key);
  }
  EXPECT_EQ(a, b);
}

}  // namespace
