// canonical_json against the text Python writes: json.dumps(doc, sort_keys=True, separators=(",", ":"),
// ensure_ascii=False), each expected string printed by Python 3.11 for the same value.
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>

#include "pdma/core/json_canonical.hpp"

namespace {

using pdma::io::canonical_double;
using pdma::io::canonical_json;

TEST(CanonicalJson, DoublesAsPythonsRepr) {
  const std::pair<double, const char*> cases[] = {
      {-0.12247918, "-0.12247918"},  // nlohmann's dump() writes -0.12247918000000001
      {1e16, "1e+16"},
      {1e15, "1000000000000000.0"},
      {1e-5, "1e-05"},
      {0.0001, "0.0001"},
      {-0.0, "-0.0"},
      {0.0, "0.0"},
      {5e-324, "5e-324"},
      {1.7976931348623157e308, "1.7976931348623157e+308"},
      {0.1 + 0.2, "0.30000000000000004"},
      {100.0, "100.0"},
      {123456789012345680.0, "1.2345678901234568e+17"},
      {2.5e-7, "2.5e-07"},
      {1234.5, "1234.5"},
      {9999999999999998.0, "9999999999999998.0"},
      {0.001234, "0.001234"},
      {1e22, "1e+22"},
      {3e-310, "3e-310"},
  };
  for (const auto& [x, text] : cases) EXPECT_EQ(canonical_double(x), text) << text;
}

TEST(CanonicalJson, EveryDoubleReadsBackToItself) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 200000; ++i) {
    std::uint64_t bits = rng();
    double x;
    static_assert(sizeof bits == sizeof x);
    std::memcpy(&x, &bits, sizeof x);
    if (!std::isfinite(x)) continue;
    const std::string text = canonical_double(x);
    double back = 0.0;
    const auto res = std::from_chars(text.data(), text.data() + text.size(), back);
    EXPECT_TRUE(res.ec == std::errc() && res.ptr == text.data() + text.size()) << text;
    EXPECT_EQ(back, x) << text;
    if (HasFailure()) return;
  }
}

TEST(CanonicalJson, DocumentsAsPythonsDumps) {
  const auto doc = nlohmann::json::parse(
      "{\"b\": [1, 2.0, {\"z\": null, \"a\": true}], \"a\": \"x\\\"\\\\\\n\\u0001\\u00e9\\u007f\", \"\\u00e9\": 1, "
      "\"B\": -7}");
  EXPECT_EQ(canonical_json(doc),
            "{\"B\":-7,\"a\":\"x\\\"\\\\\\n\\u0001\xc3\xa9\x7f\",\"b\":[1,2.0,{\"a\":true,\"z\":null}],\"\xc3\xa9\":1}");
  EXPECT_EQ(canonical_json(nlohmann::json::parse("[30, 30.0, 3e1, -0, 18446744073709551615]")),
            "[30,30.0,30.0,0,18446744073709551615]");
}

TEST(CanonicalJson, RefusesWhatHasNoJsonText) {
  EXPECT_THROW(canonical_double(std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  EXPECT_THROW(canonical_json(nlohmann::json(std::numeric_limits<double>::infinity())), std::invalid_argument);
  EXPECT_THROW(canonical_json(nlohmann::json::binary({1, 2})), std::invalid_argument);
}

}  // namespace
