// Fuzz target: the graph file parser (pdma::pinning::parse_graph_json). Property: an accepted graph written with
// graph_to_json reads back equal.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "pdma/pinning/graph.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  pdma::fuzz::refusals_ok([&] {
    const pdma::pinning::Graph g = pdma::pinning::parse_graph_json(text, "<fuzz>");
    const pdma::pinning::Graph back = pdma::pinning::parse_graph_json(pdma::pinning::graph_to_json(g), "<round-trip>");
    if (!(back == g)) pdma::fuzz::violated("graph_to_json round trip");
  });
  return 0;
}
