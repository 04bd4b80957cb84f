// Fuzz target: the microgrid case parser and validator (pdma::microgrid::parse_case).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/microgrid/case.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  pdma::fuzz::refusals_ok([&] {
    const nlohmann::json doc = pdma::io::parse_json_text(text, "<fuzz>");
    (void)pdma::microgrid::parse_case(doc, "<fuzz>");
  });
  return 0;
}
