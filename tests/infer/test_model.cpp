// Model files: reading, verification, every malformed fixture refused with a clear message, round trips, and the
// forward pass against a plain double-precision reference.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <utility>
#include <string>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/core/sha256.hpp"
#include "pdma/infer/model.hpp"
#include "pdma/pinning/random.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace pdma::infer;

namespace {

const fs::path kData = fs::path(PDMA_SOURCE_DIR) / "tests/data/infer";
// The malformed models are part of the malformed-input corpus (tests/data/bad/manifest.json).
const fs::path kBad = fs::path(PDMA_SOURCE_DIR) / "tests/data/bad/model";

std::string load_error(const fs::path& p, const LoadOptions& o = {}) {
  try {
    (void)load_model(p, o);
  } catch (const pdma::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(ModelFile, ValidFixtureLoadsAndReproducesItsTestVectors) {
  // The fixture's test vectors were computed in double precision by tests/data/infer/make_fixtures.py.
  const Model m = load_model(kData / "valid.json");
  EXPECT_EQ(m.n_agents(), 3);
  EXPECT_EQ(m.input_size(), 6);
  ASSERT_EQ(m.layers().size(), 2u);
  EXPECT_EQ(m.test_vectors().size(), 3u);
  EXPECT_LT(m.test_vector_error(), 1e-6);
  EXPECT_DOUBLE_EQ(m.decision().rho_star, 10.0);
  EXPECT_EQ(m.parameter_count(), 6u * 4 + 4 + 4 * 3 + 3);
}

TEST(ModelFile, HashIsThePythonCanonicalDump) {
  // make_fixtures.py hashes json.dumps(sort_keys=True, separators=(",", ":")); model_hash must agree.
  const auto doc = pdma::io::read_json_file(kData / "valid.json");
  EXPECT_EQ(model_hash(doc), doc.at("sha256").get<std::string>());
}

TEST(ModelFile, ShippedModelIsHashedByTheCanonicalTextAndTheLegacyHashStillLoads) {
  // The shipped N = 10 model holds doubles that nlohmann-json's dump() writes with more digits than the shortest
  // (e.g. -0.12247918 as -0.12247918000000001), so the two texts, and their hashes, differ.
  auto doc = pdma::io::read_json_file(fs::path(PDMA_SOURCE_DIR) / "models/n10-ws-k4.json");
  EXPECT_EQ(model_hash(doc), doc.at("sha256").get<std::string>());
  nlohmann::json body = doc;
  body.erase("sha256");
  const std::string legacy = pdma::sha256_hex(body.dump());
  ASSERT_NE(legacy, model_hash(doc));
  doc["sha256"] = legacy;  // a file written before the canonical text: accepted
  EXPECT_EQ(parse_model(doc, "legacy").hash(), model_hash(doc));
  doc["sha256"] = pdma::sha256_hex(body.dump(1));  // the hash of any other text: refused
  EXPECT_THROW(parse_model(doc, "other"), pdma::InputError);
}

struct Malformed {
  const char* file;
  const char* expect;  // a piece of the message that names the problem
};

class MalformedModel : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedModel, IsRefusedWithAMessageNamingTheProblem) {
  const auto [file, expect] = GetParam();
  const std::string msg = load_error(file == std::string("no_such_file.json") ? kData / file : kBad / file);
  ASSERT_FALSE(msg.empty()) << file << " was accepted";
  EXPECT_NE(msg.find(file), std::string::npos) << "message does not name the file: " << msg;
  EXPECT_NE(msg.find(expect), std::string::npos) << "message for " << file << ": " << msg;
}

INSTANTIATE_TEST_SUITE_P(
    Fixtures, MalformedModel,
    ::testing::Values(Malformed{"missing_key.json", "field 'normalization': missing"},
                      Malformed{"wrong_shape.json", "field 'layers[0].weight[2]': expected 6 values (in), got 5"},
                      Malformed{"wrong_layer_in.json", "field 'layers[1].in': expected 4"},
                      Malformed{"nan_weight.json", "NaN or Infinity"},
                      Malformed{"huge_weight.json", "field 'layers[1].bias[1]'"},
                      Malformed{"bad_hash.json", "field 'sha256': hash mismatch"},
                      Malformed{"failing_test_vectors.json", "field 'test_vectors[1].output[2]'"},
                      Malformed{"wrong_n.json", "field 'input_size': expected N(N+1)/2 = 10 for N = 4"},
                      Malformed{"foreign_format.json", "field 'format': expected \"pinning-mlp\""},
                      Malformed{"unknown_top_level_key.json", "field 'extra'"},
                      Malformed{"no_such_file.json", "no such model file"}));

TEST(ModelFile, ExpectedAgentsRefusesAModelForAnotherN) {
  LoadOptions o;
  o.expected_agents = 10;
  const std::string msg = load_error(kData / "valid.json", o);
  EXPECT_NE(msg.find("the model is for N = 3 agents, expected N = 10"), std::string::npos) << msg;
}

TEST(ModelFile, VerificationCanBeSkippedExplicitly) {
  LoadOptions o;
  o.run_test_vectors = false;
  EXPECT_NO_THROW((void)load_model(kBad / "failing_test_vectors.json", o));
  EXPECT_THROW((void)load_model(kBad / "bad_hash.json", o), pdma::InputError);
  o.verify_hash = false;  // bad_hash.json changed a bias: its test vectors fail too, hence both off
  EXPECT_NO_THROW((void)load_model(kBad / "bad_hash.json", o));
}

TEST(ModelFile, SaveLoadRoundTripIsIdentical) {
  const Model m = pdma::test::random_model(10, {32, 16}, 7);
  fs::create_directories(PDMA_TEST_TMP);
  const fs::path p = fs::path(PDMA_TEST_TMP) / "roundtrip.json";
  save_model(m, p);
  const Model back = load_model(p);
  const auto a = model_to_json(m), b = model_to_json(back);
  EXPECT_EQ(a.dump(), b.dump());
  // hash() is the file's "sha256", and the hash of the document without it.
  EXPECT_EQ(m.hash(), a.at("sha256").get<std::string>());
  EXPECT_EQ(back.hash(), m.hash());
  EXPECT_EQ(m.hash(), model_hash(a));
  EXPECT_EQ(m.hash().size(), 64u);
  std::vector<float> in(m.input_size()), o1(10), o2(10), s1(m.scratch_size()), s2(back.scratch_size());
  pdma::pinning::Rng rng(3);
  for (int t = 0; t < 50; ++t) {
    for (auto& x : in) x = static_cast<float>(rng.uniform01() * 4 - 2);
    m.forward(in.data(), o1.data(), s1.data());
    back.forward(in.data(), o2.data(), s2.data());
    for (int i = 0; i < 10; ++i) EXPECT_EQ(o1[i], o2[i]);  // bit-identical
  }
}

TEST(ModelForward, EqualsAPlainDoubleReference) {
  const Model m = pdma::test::random_model(10, {64, 32}, 11);
  std::vector<float> in(m.input_size()), out(10), scratch(m.scratch_size());
  pdma::pinning::Rng rng(5);
  for (int t = 0; t < 100; ++t) {
    for (auto& x : in) x = static_cast<float>(std::floor(rng.uniform01() * 5) - 1);
    m.forward(in.data(), out.data(), scratch.data());
    const auto ref = pdma::test::reference_forward(m, in);
    for (int i = 0; i < 10; ++i) EXPECT_NEAR(out[i], ref[i], 2e-6);
  }
}

TEST(ModelForward, PackedLayersOfOddWidthsEqualThePlainReference) {
  // Widths below one output block (3, 5), between blocks (40) and above (70): every padding path of the packed
  // forward pass; inputs with many exact zeros (skipped) and the standardisation folded into layer 0.
  for (const auto& [n, hidden] : std::vector<std::pair<int, std::vector<int>>>{
           {3, {5, 40}}, {4, {70}}, {12, {9, 17, 33}}}) {
    const Model m = pdma::test::random_model(n, hidden, 17 + n);
    std::vector<float> in(m.input_size()), out(n), scratch(m.scratch_size());
    pdma::pinning::Rng rng(7);
    for (int t = 0; t < 100; ++t) {
      for (auto& x : in) x = rng.bernoulli(0.6) ? 0.0f : static_cast<float>(std::floor(rng.uniform01() * 7) - 2);
      m.forward(in.data(), out.data(), scratch.data());
      const auto ref = pdma::test::reference_forward(m, in);
      for (int i = 0; i < n; ++i) EXPECT_NEAR(out[i], ref[i], 2e-6) << "n " << n << " output " << i;
    }
  }
}

TEST(ModelForward, EveryKernelGivesTheGenericKernelsBitsAndTheReference) {
  // The dense kernels (generic, AVX2, AVX-512: as many as this CPU runs) do the same float operations in the same
  // order, so their scores must be bit-identical; the generic one also against the plain double reference. Input
  // lengths and widths off the 8- and 16-float gather steps and the output blocks (8, 16, 32/64/128), a 200-wide
  // layer (two wide blocks, padded), and inputs with many exact zeros (skipped by the gather).
  const std::vector<ForwardKernel> kernels{ForwardKernel::generic, ForwardKernel::avx2, ForwardKernel::avx512};
  for (const auto& [n, hidden] : std::vector<std::pair<int, std::vector<int>>>{
           {10, {128, 128}}, {3, {5, 40}}, {12, {9, 17, 33}}, {7, {200}}}) {
    const Model m = pdma::test::random_model(n, hidden, 29 + n);
    const Model generic = m.with_forward_kernel(ForwardKernel::generic);
    EXPECT_EQ(generic.forward_kernel(), ForwardKernel::generic);
    std::vector<float> in(m.input_size()), want(n), got(n), scratch(m.scratch_size());
    pdma::pinning::Rng rng(31);
    for (int t = 0; t < 200; ++t) {
      for (auto& x : in) x = rng.bernoulli(0.5) ? 0.0f : static_cast<float>(rng.uniform01() * 6 - 2);
      generic.forward(in.data(), want.data(), scratch.data());
      const auto ref = pdma::test::reference_forward(m, in);
      for (int i = 0; i < n; ++i) ASSERT_NEAR(want[i], ref[i], 2e-6) << "n " << n << " output " << i;
      for (const ForwardKernel k : kernels) {
        if (!forward_kernel_supported(k)) continue;
        const Model km = m.with_forward_kernel(k);
        km.forward(in.data(), got.data(), scratch.data());
        ASSERT_EQ(std::memcmp(got.data(), want.data(), n * sizeof(float)), 0)
            << "kernel " << to_string(k) << " n " << n << " sample " << t;
      }
    }
  }
  // A model starts with the widest kernel this CPU runs; an unsupported one is refused.
  const ForwardKernel widest = forward_kernel_supported(ForwardKernel::avx512) ? ForwardKernel::avx512
                               : forward_kernel_supported(ForwardKernel::avx2) ? ForwardKernel::avx2
                                                                               : ForwardKernel::generic;
  const Model m = pdma::test::random_model(4, {8}, 3);
  EXPECT_EQ(m.forward_kernel(), widest);
  for (const ForwardKernel k : kernels) {
    if (!forward_kernel_supported(k)) {
      EXPECT_THROW((void)m.with_forward_kernel(k), std::invalid_argument);
    }
  }
}

TEST(ModelForward, BatchEqualsSingle) {
  const Model m = pdma::test::random_model(10, {48, 48}, 13);
  const std::size_t count = 37;
  std::vector<float> in(count * m.input_size()), out(count * 10), scratch(m.batch_scratch_size(count));
  pdma::pinning::Rng rng(9);
  for (auto& x : in) x = static_cast<float>(rng.uniform01() * 3 - 1);
  m.forward_batch(in.data(), count, out.data(), scratch.data());
  std::vector<float> one(10), s(m.scratch_size());
  for (std::size_t k = 0; k < count; ++k) {
    m.forward(in.data() + k * m.input_size(), one.data(), s.data());
    for (int i = 0; i < 10; ++i) EXPECT_NEAR(out[k * 10 + i], one[i], 1e-6);
  }
}

TEST(ModelConstruction, InconsistentPartsThrowInvalidArgument) {
  std::vector<DenseLayer> layers{{6, 3, Activation::relu, std::vector<float>(18, 0.1f), std::vector<float>(3, 0.0f)}};
  EXPECT_THROW(Model(3, std::vector<float>(6, 0.f), std::vector<float>(6, 1.f), layers, {}), std::invalid_argument);
  layers[0].activation = Activation::sigmoid;
  EXPECT_NO_THROW(Model(3, std::vector<float>(6, 0.f), std::vector<float>(6, 1.f), layers, {}));
  EXPECT_THROW(Model(3, std::vector<float>(6, 0.f), std::vector<float>(6, 0.f), layers, {}), std::invalid_argument);
  EXPECT_THROW(Model(4, std::vector<float>(6, 0.f), std::vector<float>(6, 1.f), layers, {}), std::invalid_argument);
}
