// Augmentation by relabelling the agents: the drawn maps are permutations (rotations and reflections for
// "dihedral"), deterministic under the seed; a relabelled sample is the relabelled graph (compared with a graph
// built edge by edge) and its relabelled label is an optimal set of it (compared with the exact solver); training
// with augmentation gives the same bytes for any thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/pinning/rate.hpp"
#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "pdma/trainer/trainer.hpp"
#include "exact_data.hpp"

using namespace pdma;
using namespace pdma::trainer;

namespace {

TrainerConfig augmenting(Augment a, double probability = 1.0, std::uint64_t seed = 3) {
  TrainerConfig c;
  c.augment = a;
  c.augment_probability = probability;
  c.seed = seed;
  return c;
}

bool is_permutation_of_agents(const std::vector<int>& pi, int n) {
  std::vector<int> sorted = pi;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> id(n);
  std::iota(id.begin(), id.end(), 0);
  return sorted == id;
}

}  // namespace

TEST(Augment, DrawsPermutationsDeterministically) {
  const int n = 12;
  for (Augment a : {Augment::random, Augment::dihedral}) {
    const TrainerConfig c = augmenting(a);
    int differ_epoch = 0;
    for (std::uint32_t s = 0; s < 200; ++s) {
      const auto pi = augmentation_permutation(c, n, 1, s);
      ASSERT_TRUE(is_permutation_of_agents(pi, n));
      EXPECT_EQ(pi, augmentation_permutation(c, n, 1, s));  // a function of (seed, epoch, sample) only
      differ_epoch += pi != augmentation_permutation(c, n, 2, s);
    }
    EXPECT_GT(differ_epoch, 150);
  }
  EXPECT_TRUE(augmentation_permutation(augmenting(Augment::none), n, 1, 0).empty());
  EXPECT_TRUE(augmentation_permutation(augmenting(Augment::random, 0.0), n, 1, 0).empty());
  int applied = 0;
  for (std::uint32_t s = 0; s < 2000; ++s)
    applied += !augmentation_permutation(augmenting(Augment::random, 0.25), n, 1, s).empty();
  EXPECT_NEAR(applied / 2000.0, 0.25, 0.04);  // binomial sd 0.0097: 4 sd
}

TEST(Augment, DihedralMapsAreSymmetriesOfTheRingLattice) {
  const int n = 11;
  pinning::Graph ring(n);  // k = 4 ring lattice: i ~ i +- 1, i +- 2
  for (int i = 0; i < n; ++i) ring.add_edge(i, (i + 1) % n), ring.add_edge(i, (i + 2) % n);
  const TrainerConfig c = augmenting(Augment::dihedral);
  for (std::uint32_t s = 0; s < 100; ++s) {
    const auto pi = augmentation_permutation(c, n, 1, s);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) EXPECT_EQ(ring.has_edge(i, j), ring.has_edge(pi[i], pi[j]));
  }
}

TEST(Augment, RelabelledSamplesKeepTheirLabelsOptimal) {
  // Independent expectations: the relabelled vector is the Laplacian of the graph built edge by edge from pi, and
  // the relabelled label has the original's cardinality and lambda_min on it and matches the exact solver's optimum
  // of the relabelled graph (cardinality and lambda_min; the set itself may differ only by a tie).
  const pinning::RateParams params;
  const pinning::ExactSolver exact(params);
  pinning::Rng rng(7);
  const int n = 10, d = n * (n + 1) / 2;
  int checked = 0;
  for (Augment a : {Augment::random, Augment::dihedral}) {
    const TrainerConfig c = augmenting(a);
    for (std::uint32_t s = 0; s < 150; ++s) {
      const auto g = pinning::erdos_renyi(n, 0.2 + 0.3 * rng.uniform01(), rng);
      const auto r = exact.solve(g);
      std::vector<float> v(d), v2(d), label(n, 0.0f), label2(n);
      pinning::vectorize_laplacian(g, v.data());
      for (int i : r.pinning) label[i] = 1.0f;
      const auto pi = augmentation_permutation(c, n, 4, s);
      permute_sample(pi, v.data(), label.data(), v2.data(), label2.data());

      pinning::Graph h(n);
      for (int i = 0; i < n; ++i)
        for (int j = i + 1; j < n; ++j)
          if (g.has_edge(i, j)) h.add_edge(pi[i], pi[j]);
      std::vector<float> vh(d);
      pinning::vectorize_laplacian(h, vh.data());
      ASSERT_EQ(v2, vh);

      pinning::PinSet pins2;
      for (int i = 0; i < n; ++i)
        if (label2[i] == 1.0f) pins2.push_back(i);
      ASSERT_EQ(static_cast<int>(pins2.size()), r.cardinality);
      const double lam = pinning::lambda_min(g, r.pinning, params.pinning_gain);
      const double lam2 = pinning::lambda_min(h, pins2, params.pinning_gain);
      EXPECT_NEAR(lam2, lam, 1e-12 * std::max(1.0, lam));
      const auto r2 = exact.solve(h);
      EXPECT_EQ(r2.cardinality, r.cardinality);
      EXPECT_NEAR(r2.rate, r.rate, 1e-10 * r.rate);
      ++checked;
    }
  }
  EXPECT_EQ(checked, 300);
}

TEST(Augment, TrainingIsDeterministicForAnyThreadCount) {
  const TrainingData data = test::exact_labelled(8, 40, 9);
  TrainerConfig c;
  c.hidden = {16};
  c.epochs = 3;
  c.batch_size = 64;
  c.patience = 0;
  c.threads = 2;
  c.augment = Augment::random;
  c.augment_probability = 0.5;
  const std::string a = infer::model_to_json(train(data, c).model.value()).dump();
  c.threads = 1;
  EXPECT_EQ(a, infer::model_to_json(train(data, c).model.value()).dump());
  c.augment = Augment::none;
  EXPECT_NE(a, infer::model_to_json(train(data, c).model.value()).dump());
}

TEST(Augment, ConfigJson) {
  auto parse = [](const std::string& text) {
    return TrainerConfig::from_json(io::parse_json_text(text, "cfg.json"), "cfg.json");
  };
  const auto c = parse(R"({"augment": {"permutation": "dihedral", "probability": 0.5}})");
  EXPECT_EQ(c.augment, Augment::dihedral);
  EXPECT_EQ(c.augment_probability, 0.5);
  EXPECT_EQ(TrainerConfig::from_json(c.to_json(), "x").to_json(), c.to_json());
  auto err = [&](const std::string& text) {
    try {
      (void)parse(text);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err(R"({"augment": {"permutation": "shuffle"}})").find("field 'augment.permutation'"), std::string::npos);
  EXPECT_NE(err(R"({"augment": {"permutation": "random", "probability": 1.5}})").find("augment.probability"),
            std::string::npos);
  EXPECT_NE(err(R"({"augment": {"permutation": "random", "p": 1}})").find("field 'augment.p'"), std::string::npos);
}
