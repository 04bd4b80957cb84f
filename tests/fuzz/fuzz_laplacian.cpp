// Fuzz target: the Laplacian-vector inverse (pdma::pinning::graph_from_laplacian_vector). Each input byte becomes one
// vector entry through a small table (0, -1, small degrees, and the awkward values NaN, +-inf, -0, 0.5, 1e308), so
// that valid Laplacians and near misses are both reachable. Property: an accepted vector is exactly
// vectorize_laplacian of the returned graph.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "fuzz_util.hpp"
#include "pdma/pinning/graph.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  static const double table[16] = {0.0, -1.0, 0.0, -1.0, 1.0, 2.0, 3.0, 4.0,
                                   5.0, std::numeric_limits<double>::quiet_NaN(), inf, -inf, 0.5, -0.0, 1e308, -2.0};
  std::vector<double> v(size);
  for (std::size_t i = 0; i < size; ++i) v[i] = (data[i] & 0x80) ? static_cast<double>(data[i] & 0x7f) : table[data[i] & 15];
  pdma::fuzz::refusals_ok([&] {
    const pdma::pinning::Graph g = pdma::pinning::graph_from_laplacian_vector(v.data(), v.size());
    const Eigen::VectorXd back = pdma::pinning::vectorize_laplacian(g);
    if (static_cast<std::size_t>(back.size()) != v.size()) pdma::fuzz::violated("vector size after the inverse");
    for (std::size_t i = 0; i < v.size(); ++i)
      if (back[static_cast<Eigen::Index>(i)] != v[i]) pdma::fuzz::violated("vectorize(inverse(v)) != v");
  });
  return 0;
}
