// Fuzz target: the ONNX importer (pdma::interop::import_onnx_bytes), protobuf parsing included. Property: an
// accepted model exports to ONNX and imports again to the same layers, standardisation and gains.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_util.hpp"
#include "pdma/interop/onnx.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  pdma::fuzz::refusals_ok([&] {
    pdma::interop::OnnxImportOptions opt;
    opt.test_vectors = 1;
    const pdma::infer::Model m = pdma::interop::import_onnx_bytes(bytes, "<fuzz>", opt);
    try {
      const pdma::infer::Model back =
          pdma::interop::import_onnx_bytes(pdma::interop::export_onnx_bytes(m), "<round-trip>", opt);
      if (back.mean() != m.mean() || back.std() != m.std() || back.layers().size() != m.layers().size())
        pdma::fuzz::violated("an accepted ONNX model does not round-trip through export");
      for (std::size_t i = 0; i < m.layers().size(); ++i)
        if (back.layers()[i].weight != m.layers()[i].weight || back.layers()[i].bias != m.layers()[i].bias ||
            back.layers()[i].activation != m.layers()[i].activation)
          pdma::fuzz::violated("an accepted ONNX model's layers change through export and import");
    } catch (const pdma::InputError&) {
      pdma::fuzz::violated("an accepted ONNX model is refused after export");
    }
  });
  return 0;
}
