// Fuzz target: the model loader (pdma::infer::parse_model). The hash check is switched off (a fuzzer cannot
// forge SHA-256, and it would stop every input at that check); shapes, finiteness, layer chaining, unknown keys and
// the test vectors are all exercised. Property: an accepted model, written with model_to_json, loads again with
// full verification (hash included).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "pdma/core/json_reader.hpp"
#include "pdma/infer/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  pdma::fuzz::refusals_ok([&] {
    const nlohmann::json doc = pdma::io::parse_json_text(text, "<fuzz>");
    pdma::infer::LoadOptions opts;
    opts.verify_hash = false;
    const pdma::infer::Model m = pdma::infer::parse_model(doc, "<fuzz>", opts);
    try {
      (void)pdma::infer::parse_model(pdma::infer::model_to_json(m), "<round-trip>");
    } catch (const pdma::InputError&) {
      pdma::fuzz::violated("an accepted model does not reload from model_to_json");
    }
  });
  return 0;
}
