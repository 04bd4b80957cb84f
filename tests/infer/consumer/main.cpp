// Loads a model file and decides for a 3-agent path graph: exits 0 only when the certified decision meets rho*.
#include <cstdio>
#include <exception>

#include <pdma/infer/infer.hpp>
#include <pdma/pinning/graph.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer MODEL.json\n");
    return 2;
  }
  try {
    const pdma::infer::Model model = pdma::infer::load_model(argv[1]);
    pdma::infer::Decider decider(model);
    const auto g = pdma::pinning::Graph::from_edges(model.n_agents(), {{0, 1}, {1, 2}});
    const pdma::infer::Decision& d = decider.decide(g);
    std::printf("pins:");
    for (int a : d.pinning) std::printf(" DG%d", a + 1);
    std::printf("  rate %.6g (rho* %.6g)  certified %d  %.3g us\n", d.rate, model.decision().rho_star, d.certified,
                d.elapsed_s * 1e6);
    return d.certified && d.rate >= model.decision().rho_star * (1 - 1e-12) ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
