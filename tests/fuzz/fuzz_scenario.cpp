// Fuzz target: the scenario parser (pdma::simulation::parse_scenario_text). Property from scenario.hpp: an accepted
// scenario survives parse_scenario_json(to_json(s)) == s.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "pdma/simulation/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  pdma::fuzz::refusals_ok([&] {
    const pdma::simulation::Scenario s = pdma::simulation::parse_scenario_text(text, "<fuzz>");
    pdma::simulation::Scenario back;
    try {
      back = pdma::simulation::parse_scenario_json(pdma::simulation::to_json(s), "<round-trip>");
    } catch (const pdma::InputError&) {
      pdma::fuzz::violated("an accepted scenario does not reparse from to_json");
    }
    if (!(back == s)) pdma::fuzz::violated("parse(to_json(s)) != s");
  });
  return 0;
}
