// The parallel per-chunk sample computation and the order-deterministic dedupe.
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>
#include <unordered_set>

#include "pdma/generator/generate.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/topology.hpp"

namespace pdma::generator {

namespace {
constexpr int kMaxDraws = 1000;  // redraws of a disconnected Erdos-Renyi base topology
}

ChunkGenerator::ChunkGenerator(const GeneratorConfig& config) : config_(config) {
  config_.validate();
  if (config_.label_solver() == pinning::SolverKind::exact) {
    pinning::ExactBudget budget;
    budget.node_limit = config_.exact_node_limit;
    solver_ = std::make_unique<pinning::ExactSolver>(config_.rate, pinning::ExactSolver::kMaxAgents, budget);
  } else {
    solver_ = pinning::make_solver(config_.label_solver(), config_.rate, config_.ga_settings());
  }
}

ChunkGenerator::~ChunkGenerator() = default;

std::vector<pinning::Graph> ChunkGenerator::topology_path(std::int64_t t) const {
  const int n = config_.n_agents;
  pinning::Rng rng(pinning::derive_seed(config_.seed, {static_cast<std::uint64_t>(t)}));
  pinning::Graph base;
  switch (config_.topology.model) {
    case TopologyModel::watts_strogatz:
      base = pinning::connected_watts_strogatz(n, config_.topology.k, config_.topology.p, rng, kMaxDraws);
      break;
    case TopologyModel::erdos_renyi: {
      int draws = 0;
      do {
        if (++draws > kMaxDraws)
          throw std::runtime_error("topology " + std::to_string(t) + ": no connected Erdos-Renyi graph in " +
                                   std::to_string(kMaxDraws) + " draws (topology.p too small for N = " +
                                   std::to_string(n) + ")");
        base = pinning::erdos_renyi(n, config_.topology.p, rng);
      } while (!base.is_connected());
      break;
    }
    case TopologyModel::barabasi_albert: base = pinning::barabasi_albert(n, config_.topology.m, rng); break;
  }
  return pinning::disruption_sequence(base, rng, config_.include_disconnected);
}

void ChunkGenerator::generate(std::int64_t first, std::int64_t count, dataset::Rows& out, int threads,
                              const std::function<void(std::int64_t)>& tick) {
  if (first < 0 || count < 0 || first + count > config_.n_topologies)
    throw std::out_of_range("ChunkGenerator::generate: topologies [" + std::to_string(first) + ", " +
                            std::to_string(first + count) + ") outside [0, " + std::to_string(config_.n_topologies) +
                            ")");
  const int n = config_.n_agents;
  const std::size_t m = static_cast<std::size_t>(pinning::laplacian_vector_size(n));
  const auto cnt = static_cast<std::size_t>(count);
  if (slots_.size() < cnt) slots_.resize(cnt, dataset::Rows(n));
  const int nt = threads > 0 ? threads : omp_get_max_threads();
  const bool stochastic = solver_->kind() == pinning::SolverKind::ga;

  // The first failure by topology order is the one reported (deterministic whatever the schedule).
  std::exception_ptr error;
  std::int64_t error_at = count;
  std::atomic<std::int64_t> finished{0};

#pragma omp parallel for schedule(dynamic, 1) num_threads(nt)
  for (std::int64_t i = 0; i < count; ++i) {
    dataset::Rows& slot = slots_[static_cast<std::size_t>(i)];
    try {
      const std::int64_t t = first + i;
      const std::vector<pinning::Graph> path = topology_path(t);
      slot.n_agents = n;
      slot.resize(path.size());
      std::fill(slot.pinning.begin(), slot.pinning.end(), std::uint8_t{0});
      for (std::size_t s = 0; s < path.size(); ++s) {
        const pinning::Graph& g = path[s];
        pinning::vectorize_laplacian(g, slot.laplacian.data() + s * m);
        const std::uint64_t stream =
            stochastic ? pinning::derive_seed(config_.seed, {static_cast<std::uint64_t>(t), s}) : 0;
        const pinning::PinningResult res = solver_->solve(g, stream);
        std::uint8_t* pins = slot.pinning.data() + s * static_cast<std::size_t>(n);
        for (int id : res.pinning) pins[id] = 1;
        slot.rate[s] = res.rate;
        slot.cardinality[s] = static_cast<std::uint8_t>(res.pinning.size());
        slot.optimal[s] = res.optimal ? 1 : 0;
        slot.topology_id[s] = static_cast<std::uint32_t>(t);
        slot.removed_links[s] = static_cast<std::uint16_t>(s);
      }
      const std::int64_t f = finished.fetch_add(1, std::memory_order_relaxed) + 1;
      if (tick && omp_get_thread_num() == 0) tick(f);
    } catch (...) {
      slot.resize(0);
#pragma omp critical(pdma_generator_error)
      if (i < error_at) {
        error_at = i;
        error = std::current_exception();
      }
    }
  }
  if (error) std::rethrow_exception(error);

  std::size_t total = 0;
  for (std::size_t i = 0; i < cnt; ++i) total += slots_[i].size();
  out.n_agents = n;
  out.resize(total);
  std::size_t row = 0;
  for (std::size_t i = 0; i < cnt; ++i) {
    const dataset::Rows& s = slots_[i];
    const std::size_t k = s.size();
    if (k == 0) continue;
    std::memcpy(out.laplacian.data() + row * m, s.laplacian.data(), k * m * sizeof(float));
    std::memcpy(out.pinning.data() + row * static_cast<std::size_t>(n), s.pinning.data(),
                k * static_cast<std::size_t>(n));
    std::memcpy(out.rate.data() + row, s.rate.data(), k * sizeof(double));
    std::memcpy(out.cardinality.data() + row, s.cardinality.data(), k);
    std::memcpy(out.optimal.data() + row, s.optimal.data(), k);
    std::memcpy(out.topology_id.data() + row, s.topology_id.data(), k * sizeof(std::uint32_t));
    std::memcpy(out.removed_links.data() + row, s.removed_links.data(), k * sizeof(std::uint16_t));
    row += k;
  }
}

struct Deduper::Set {
  std::unordered_set<std::string> keys;
};

bool Deduper::insert(const dataset::Rows& rows, std::size_t i) {
  if (!seen_) seen_ = std::make_shared<Set>();
  const float* lap = rows.laplacian.data() + i * rows.laplacian_size();
  const bool fresh = seen_->keys.insert(dataset::adjacency_key(lap, n_)).second;
  if (!fresh) ++dropped_;
  return fresh;
}

}  // namespace pdma::generator
