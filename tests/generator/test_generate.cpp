// The generation loop: determinism (threads, chunking), content against an independent reference, dedupe.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "pdma/generator/generate.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_support.hpp"

namespace {

using namespace pdma;
using generator::GeneratorConfig;
using generator::parse_config;

bool same_rows(const dataset::Rows& a, const dataset::Rows& b) {
  return a.n_agents == b.n_agents && a.laplacian == b.laplacian && a.pinning == b.pinning && a.rate == b.rate &&
         a.cardinality == b.cardinality && a.optimal == b.optimal && a.topology_id == b.topology_id &&
         a.removed_links == b.removed_links;
}

dataset::Rows read_all(const std::filesystem::path& p) {
  const dataset::DatasetReader r(p);
  return r.read(0, r.n_samples());
}

TEST(ChunkGenerator, BitIdenticalForAnyThreadCountAndSplit) {
  const GeneratorConfig c = parse_config(test::small_config(10, 300, 300, 3), "c");
  generator::ChunkGenerator g(c);
  dataset::Rows one, two, a, b;
  g.generate(0, 300, one, 1);
  g.generate(0, 300, two, 2);
  ASSERT_GT(one.size(), 300u);
  EXPECT_TRUE(same_rows(one, two));
  // Two halves concatenated equal the whole.
  g.generate(0, 137, a, 2);
  g.generate(137, 163, b, 1);
  for (std::size_t i = 0; i < b.size(); ++i) a.push_back_from(b, i);
  EXPECT_TRUE(same_rows(one, a));
}

TEST(ChunkGenerator, ExactLabellerBeyondTwentyFourAgentsWithANodeBudget) {
  // N = 30 labelled exact; a node budget leaves some labels unproven (optimal = 0) but every label is feasible and
  // none is smaller than the proven optimum; the data is the same whatever the thread count.
  auto j = test::small_config(30, 2, 2, 4);
  j["labeler"] = "exact";
  j["exact_node_limit"] = 300;
  const GeneratorConfig c = parse_config(j, "c");
  EXPECT_EQ(c.exact_node_limit, 300);
  EXPECT_EQ(parse_config(c.to_json(), "canonical").canonical_json(), c.canonical_json());
  generator::ChunkGenerator g(c);
  dataset::Rows one, two;
  g.generate(0, 2, one, 1);
  g.generate(0, 2, two, 2);
  EXPECT_TRUE(same_rows(one, two));
  const pinning::ExactSolver exact(c.rate);
  int proven = 0, unproven = 0;
  const std::size_t m = pinning::laplacian_vector_size(30);
  std::vector<double> lap(m);
  for (std::size_t i = 0; i < one.size(); ++i) {
    for (std::size_t q = 0; q < m; ++q) lap[q] = one.laplacian[i * m + q];
    const pinning::Graph gi = pinning::graph_from_laplacian_vector(lap.data(), m);
    const auto opt = exact.solve(gi);
    EXPECT_GE(one.rate[i], c.rate.rho_star * (1.0 - 1e-9));
    EXPECT_GE(static_cast<int>(one.cardinality[i]), opt.cardinality);
    if (one.optimal[i]) {
      ++proven;
      EXPECT_EQ(static_cast<int>(one.cardinality[i]), opt.cardinality);
    } else {
      ++unproven;
    }
  }
  EXPECT_GT(unproven, 0);
  // Without a budget every label is proven, and the key is absent from the canonical form.
  j.erase("exact_node_limit");
  const GeneratorConfig full = parse_config(j, "c");
  EXPECT_EQ(full.to_json().count("exact_node_limit"), 0u);
  dataset::Rows all;
  generator::ChunkGenerator(full).generate(0, 2, all, 1);
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all.optimal[i], 1);
}

TEST(ChunkGenerator, MatchesIndependentReference) {
  // Reference: the pinning core's topology and disruption functions called directly with the documented stream
  // (derive_seed(seed, {t})), and labels from the brute-force reference solver (all 2^N subsets, eigenvalues).
  const GeneratorConfig c = parse_config(test::small_config(8, 25, 25, 99), "c");
  generator::ChunkGenerator g(c);
  dataset::Rows rows;
  g.generate(0, 25, rows, 2);
  std::size_t row = 0;
  const std::size_t m = 36;
  for (std::uint64_t t = 0; t < 25; ++t) {
    pinning::Rng rng(pinning::derive_seed(99, {t}));
    const pinning::Graph base = pinning::connected_watts_strogatz(8, 4, 0.2, rng, 1000);
    const auto path = pinning::disruption_sequence(base, rng, true);
    ASSERT_FALSE(path.empty());
    EXPECT_FALSE(path.back().is_connected());
    for (std::size_t s = 0; s < path.size(); ++s, ++row) {
      ASSERT_LT(row, rows.size());
      EXPECT_EQ(rows.topology_id[row], t);
      EXPECT_EQ(rows.removed_links[row], s);
      float lap[36];
      pinning::vectorize_laplacian(path[s], lap);
      for (std::size_t i = 0; i < m; ++i) ASSERT_EQ(rows.laplacian[row * m + i], lap[i]) << "row " << row;
      const pinning::PinningResult ref = pinning::brute_force_solve(path[s], c.rate);
      EXPECT_EQ(rows.cardinality[row], ref.cardinality) << "row " << row;
      EXPECT_NEAR(rows.rate[row], ref.rate, 1e-9 * ref.rate) << "row " << row;
      EXPECT_EQ(rows.optimal[row], 1);
      int pinned = 0;
      for (int a = 0; a < 8; ++a) pinned += rows.pinning[row * 8 + a];
      EXPECT_EQ(pinned, ref.cardinality);
      // The stored set really has the stored rate and meets rho*.
      pinning::PinSet set;
      for (int a = 0; a < 8; ++a)
        if (rows.pinning[row * 8 + a]) set.push_back(a);
      EXPECT_NEAR(pinning::convergence_rate(path[s], set, c.rate), rows.rate[row], 1e-9 * ref.rate);
      EXPECT_GE(rows.rate[row], c.rate.rho_star * (1 - 1e-12));
    }
  }
  EXPECT_EQ(row, rows.size());
}

TEST(RunGeneration, SameDataForAnyChunkSizeAndThreads) {
  const auto dir = test::scratch("chunking");
  auto j = test::small_config(8, 60, 7, 21);
  generator::RunOptions o;
  o.out = dir / "a.h5";
  o.threads = 1;
  const auto sa = generator::run_generation(parse_config(j, "a"), o);
  j["chunk_size"] = 1000;
  o.out = dir / "b.h5";
  o.threads = 2;
  const auto sb = generator::run_generation(parse_config(j, "b"), o);
  EXPECT_TRUE(sa.complete);
  EXPECT_EQ(sa.samples, sb.samples);
  EXPECT_EQ(sa.content_hash, sb.content_hash);
  EXPECT_TRUE(same_rows(read_all(dir / "a.h5"), read_all(dir / "b.h5")));
  EXPECT_FALSE(std::filesystem::exists(dir / "a.h5.parts"));
  EXPECT_EQ(sa.content_hash, dataset::DatasetReader(dir / "a.h5").content_hash());
}

TEST(RunGeneration, DedupeKeepsFirstOccurrenceInTopologyOrder) {
  const auto dir = test::scratch("dedupe");
  // A tiny graph space (N = 5, k = 2 rings, many rewirings) makes repeats common.
  nlohmann::json j = test::small_config(5, 200, 13, 4);
  j["topology"]["k"] = 2;
  j["topology"]["p"] = 0.5;
  generator::RunOptions o;
  o.out = dir / "all.h5";
  generator::run_generation(parse_config(j, "all"), o);
  j["dedupe"] = true;
  o.out = dir / "unique1.h5";
  o.threads = 1;
  const auto s1 = generator::run_generation(parse_config(j, "u1"), o);
  o.out = dir / "unique2.h5";
  o.threads = 2;
  const auto s2 = generator::run_generation(parse_config(j, "u2"), o);
  EXPECT_EQ(s1.content_hash, s2.content_hash);
  EXPECT_GT(s1.duplicates_dropped, 0);

  // Independent expectation: filter the full data in row order, keeping first occurrences of each adjacency.
  const dataset::Rows all = read_all(dir / "all.h5");
  std::set<std::vector<float>> seen;
  dataset::Rows expect(5);
  for (std::size_t i = 0; i < all.size(); ++i) {
    std::vector<float> key(all.laplacian.begin() + static_cast<std::ptrdiff_t>(i * 15),
                           all.laplacian.begin() + static_cast<std::ptrdiff_t>((i + 1) * 15));
    if (seen.insert(key).second) expect.push_back_from(all, i);
  }
  const dataset::Rows got = read_all(dir / "unique1.h5");
  EXPECT_TRUE(same_rows(expect, got));
  EXPECT_EQ(static_cast<std::int64_t>(all.size() - got.size()), s1.duplicates_dropped);
  EXPECT_TRUE(dataset::DatasetReader(dir / "unique1.h5").attributes().dedupe);
}

TEST(CliGenerate, ThreadsOneAndTwoGiveIdenticalFiles) {
  const auto dir = test::scratch("cli-threads");
  const auto cfg = test::write_json(dir / "c.json", test::small_config(10, 120, 16, 8));
  const auto r1 = test::run_pdma("generate --quiet --threads 1 --config " + test::q(cfg) + " --out " +
                                 test::q(dir / "t1.h5"));
  const auto r2 = test::run_pdma("generate --quiet --threads 2 --config " + test::q(cfg) + " --out " +
                                 test::q(dir / "t2.h5"));
  ASSERT_EQ(r1.exit_code, 0) << r1.output;
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_EQ(test::summary_hash(r1.output).size(), 64u);
  EXPECT_EQ(test::summary_hash(r1.output), test::summary_hash(r2.output));
  EXPECT_TRUE(same_rows(read_all(dir / "t1.h5"), read_all(dir / "t2.h5")));
}

}  // namespace
