// Exact solver regression: the same set and the same lambda_min bits as the solver of commit 765172e (recorded in
// tests/data/pinning/exact_golden.json, 500 seeded degraded WS graphs N = 8..14, three gain settings). Speed work on
// the search (storage, evaluation order of the Schur rows, compiler settings) must not move a single bit; the answers
// themselves are checked against the brute force in test_exact.cpp and test_ga_floor.cpp.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "pdma/core/json_reader.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"

using namespace pdma::pinning;

TEST(ExactGolden, SameSetsAndLambdaBitsAsRecorded) {
  const nlohmann::json ref =
      pdma::io::read_json_file(std::string(PDMA_SOURCE_DIR) + "/tests/data/pinning/exact_golden.json");
  int checked = 0;
  for (const auto& c : ref.at("cases")) {
    const int n = c.at("n").get<int>();
    const auto i = c.at("i").get<std::uint64_t>();
    // The benchmark's graphs (bench/pinning/bench_pinning.cpp).
    Rng rng(derive_seed(2026, {static_cast<std::uint64_t>(n), i}));
    const Graph base = connected_watts_strogatz(n, 4, 0.3, rng);
    const auto seq = disruption_sequence(base, rng, false);
    const Graph g = seq[rng.uniform_int(seq.size())];
    const RateParams p(30.0, c.at("pinning_gain").get<double>(), c.at("rho_star").get<double>());
    const PinningResult r = ExactSolver(p).solve(g);
    const std::string hex = c.at("lambda_min").get<std::string>();
    const double lambda = std::strtod(hex.c_str(), nullptr);  // C99 hex float: exact
    const std::string what = "N=" + std::to_string(n) + " i=" + std::to_string(i) + ": " + graph_to_json(g);
    EXPECT_EQ(r.pinning, c.at("pinning").get<PinSet>()) << what;
    EXPECT_EQ(r.lambda_min, lambda) << what;  // bit-identical, not merely close
    EXPECT_TRUE(r.feasible && r.optimal) << what;
    ++checked;
  }
  EXPECT_EQ(checked, 500);
}
