// The paper's genetic algorithm for (33)-(34) (Section IV-C, Fig. 4), with a repair step for infeasible children.
//
// Chromosome: N bits, bit i = agent i pinned. Fitness, compared lexicographically: feasible before infeasible; then
// fewer pins (33); then larger lambda_min (34), ties within 1e-12 (relative) to the lexicographically smallest agent
// list (the exact solver's tie rule). Every generation: `elites` best copied; the rest bred by tournament selection,
// uniform crossover (probability crossover_rate), per-bit mutation; each child repaired (random unpinned agents
// pinned until feasible) and then trimmed (pins dropped in random order while it stays feasible); a child equal to
// one already bred is replaced by a random immigrant; the best individual is improved by a swap local search
// whenever it changes. Random numbers come only from Rng(derive_seed(seed, {stream})).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "pdma/pinning/random.hpp"
#include "pdma/pinning/solver.hpp"
#include "workspace.hpp"

namespace pdma::pinning {

void GaSettings::validate() const {
  auto bad = [](const std::string& field, const std::string& value, const char* expected) {
    throw std::invalid_argument("GaSettings: " + field + " = " + value + ": expected " + expected);
  };
  if (population < 2 || population > 100000) bad("population", std::to_string(population), "2..100000");
  if (generations < 0 || generations > 1000000) bad("generations", std::to_string(generations), "0..1000000");
  if (tournament < 1 || tournament > population) bad("tournament", std::to_string(tournament), "1..population");
  if (!(crossover_rate >= 0.0 && crossover_rate <= 1.0)) bad("crossover_rate", std::to_string(crossover_rate), "0..1");
  if (!(std::isfinite(mutation_rate) && mutation_rate <= 1.0))
    bad("mutation_rate", std::to_string(mutation_rate), "a per-bit probability <= 1 (< 0 for 1/N)");
  if (elites < 0 || elites >= population) bad("elites", std::to_string(elites), "0..population-1");
  if (stall_generations < 0) bad("stall_generations", std::to_string(stall_generations), ">= 0 (0 = never stop early)");
}

GaSolver::GaSolver(const RateParams& params, const GaSettings& settings) : Solver(params), settings_(settings) {
  params_ = RateParams(params.control_gain, params.pinning_gain, params.rho_star);
  settings_.validate();
}

namespace {

struct Individual {
  std::vector<std::uint8_t> bits;
  int cardinality = 0;
  double lambda = 0.0;
  bool feasible = false;
};

// a better than b under the fitness order described above.
bool better(const Individual& a, const Individual& b) {
  if (a.feasible != b.feasible) return a.feasible;
  if (a.feasible && a.cardinality != b.cardinality) return a.cardinality < b.cardinality;
  const double scale = std::max(std::abs(a.lambda), std::abs(b.lambda));
  if (std::abs(a.lambda - b.lambda) > detail::kRelTol * scale) return a.lambda > b.lambda;
  if (!a.feasible && a.cardinality != b.cardinality) return a.cardinality < b.cardinality;
  // Lexicographically smaller sorted agent list: at the first differing bit, the set holding it is smaller.
  for (std::size_t i = 0; i < a.bits.size(); ++i)
    if (a.bits[i] != b.bits[i]) return a.bits[i] > b.bits[i];
  return false;
}

class GaRun {
 public:
  GaRun(const Graph& g, const RateParams& p, const GaSettings& s, std::uint64_t stream)
      : n_(g.n_agents()), s_(s), ws_(g, p), rng_(derive_seed(s.seed, {stream})),
        mutation_(s.mutation_rate < 0.0 ? 1.0 / n_ : s.mutation_rate) {}

  detail::Workspace& ws() { return ws_; }

  // Repairs (adds pins) and trims (drops pins) `bits` into a feasible, non-redundant set, then scores it.
  Individual make(std::vector<std::uint8_t> bits) {
    // Repair: pin unpinned agents in a uniformly random order until the set is feasible (pinning every agent is,
    // here). Feasibility is monotone in the set, so the shortest feasible prefix of that order is found by
    // bisection: the same set as adding one agent at a time, with log2(N) tests instead of up to N.
    if (!ws_.feasible(bits.data())) {
      free_.clear();
      for (int i = 0; i < n_; ++i)
        if (!bits[i]) free_.push_back(i);
      for (std::size_t i = free_.size(); i > 1; --i) std::swap(free_[i - 1], free_[rng_.uniform_int(i)]);
      std::size_t lo = 0, hi = free_.size();  // prefix lo infeasible, prefix hi feasible
      std::vector<std::uint8_t> trial;
      while (hi - lo > 1) {
        const std::size_t mid = (lo + hi) / 2;
        trial = bits;
        for (std::size_t q = 0; q < mid; ++q) trial[free_[q]] = 1;
        if (ws_.feasible(trial.data())) hi = mid; else lo = mid;
      }
      for (std::size_t q = 0; q < hi; ++q) bits[free_[q]] = 1;
    }
    // Trim in a random order (a random permutation by Fisher-Yates on the pinned agents).
    order_.clear();
    for (int i = 0; i < n_; ++i)
      if (bits[i]) order_.push_back(i);
    for (std::size_t i = order_.size(); i > 1; --i) std::swap(order_[i - 1], order_[rng_.uniform_int(i)]);
    for (int i : order_) {
      bits[i] = 0;
      if (!score_feasible(bits)) bits[i] = 1;
    }
    return score(std::move(bits));
  }

  Individual score(std::vector<std::uint8_t> bits) {
    Individual ind;
    const std::string key = pack(bits);
    auto it = cache_.find(key);
    if (it == cache_.end()) {
      const double lam = ws_.lambda_min(bits.data(), score_feasible(bits));
      it = cache_.emplace(key, lam).first;
    }
    ind.lambda = it->second;
    ind.feasible = ind.lambda >= ws_.shift();
    ind.cardinality = static_cast<int>(std::count(bits.begin(), bits.end(), std::uint8_t{1}));
    ind.bits = std::move(bits);
    return ind;
  }

  // Memetic step on an individual: first-improvement search over single swaps (drop pin i, add agent j), each
  // followed by a trim; a move is taken when it lowers the cardinality or raises lambda_min beyond the tie
  // tolerance (one Cholesky test at the incumbent's lambda_min decides that without an eigen-solve). The
  // neighbourhood is scanned in a random order and capped at `max_moves` tests per call.
  void local_search(Individual& ind, int max_moves) {
    int tested = 0;
    bool improved = true;
    while (improved && tested < max_moves) {
      improved = false;
      pinned_.clear();
      free_.clear();
      for (int i = 0; i < n_; ++i) (ind.bits[i] ? pinned_ : free_).push_back(i);
      moves_.clear();
      for (int i : pinned_)
        for (int j : free_) moves_.emplace_back(i, j);
      for (std::size_t m = moves_.size(); m > 1; --m) std::swap(moves_[m - 1], moves_[rng_.uniform_int(m)]);
      for (auto [i, j] : moves_) {
        if (tested++ >= max_moves) break;
        std::vector<std::uint8_t> cand = ind.bits;
        cand[i] = 0;
        cand[j] = 1;
        if (!score_feasible(cand)) continue;
        // Trim (small N only; it costs one test per pin): drop any pin that is not needed.
        bool smaller = false;
        for (int q = 0; q < n_ && n_ <= 20; ++q) {
          if (!cand[q] || q == j) continue;
          cand[q] = 0;
          if (score_feasible(cand)) {
            smaller = true;
          } else {
            cand[q] = 1;
          }
        }
        if (!smaller && !ws_.better_than(cand.data(), ind.lambda * (1.0 + detail::kRelTol))) continue;
        Individual next = score(std::move(cand));
        if (better(next, ind)) {
          ind = std::move(next);
          improved = true;
          break;
        }
      }
    }
  }

  std::vector<std::uint8_t> random_bits() {
    // Density drawn per individual so that the initial population spans sparse and dense sets.
    const double density = rng_.uniform01();
    std::vector<std::uint8_t> b(n_);
    for (auto& x : b) x = rng_.bernoulli(density) ? 1 : 0;
    return b;
  }

  const Individual& tournament(const std::vector<Individual>& pop) {
    const Individual* best = &pop[rng_.uniform_int(pop.size())];
    for (int t = 1; t < s_.tournament; ++t) {
      const Individual* c = &pop[rng_.uniform_int(pop.size())];
      if (better(*c, *best)) best = c;
    }
    return *best;
  }

  std::vector<std::uint8_t> breed(const Individual& a, const Individual& b) {
    std::vector<std::uint8_t> child = a.bits;
    if (rng_.bernoulli(s_.crossover_rate))
      for (int i = 0; i < n_; ++i)
        if (rng_() >> 63) child[i] = b.bits[i];  // uniform crossover
    for (int i = 0; i < n_; ++i)
      if (rng_.bernoulli(mutation_)) child[i] ^= 1u;
    return child;
  }

 public:
  /// The bits packed 8 per byte: the key of the evaluation caches and of the duplicate check.
  static std::string pack(const std::vector<std::uint8_t>& bits) {
    std::string key((bits.size() + 7) / 8, '\0');
    for (std::size_t i = 0; i < bits.size(); ++i)
      if (bits[i]) key[i / 8] = static_cast<char>(key[i / 8] | (1 << (i % 8)));
    return key;
  }

 private:
  bool score_feasible(const std::vector<std::uint8_t>& bits) {
    const std::string key = pack(bits);
    auto it = feas_cache_.find(key);
    if (it != feas_cache_.end()) return it->second;
    const bool f = ws_.feasible(bits.data());
    feas_cache_.emplace(key, f);
    return f;
  }

  int n_;
  GaSettings s_;
  detail::Workspace ws_;
  Rng rng_;
  double mutation_;
  std::vector<int> order_, pinned_, free_;
  std::vector<std::pair<int, int>> moves_;
  std::unordered_map<std::string, double> cache_;
  std::unordered_map<std::string, bool> feas_cache_;
};

}  // namespace

PinningResult GaSolver::solve(const Graph& g, std::uint64_t stream) const {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = g.n_agents();
  GaRun run(g, params_, settings_, stream);
  PinningResult r;
  auto finish = [&](const Individual& best) {
    for (int i = 0; i < n; ++i)
      if (best.bits[i]) r.pinning.push_back(i);
    r.cardinality = best.cardinality;
    r.lambda_min = best.lambda;
    r.rate = params_.control_gain * best.lambda;
    r.feasible = best.feasible;
    r.optimal = false;
    r.evaluations = run.ws().evaluations();
    r.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  };
  std::vector<std::uint8_t> all(n, 1);
  if (!run.ws().feasible(all.data())) return finish(run.score(all));  // rho* unreachable: every agent pinned

  std::vector<Individual> pop;
  pop.reserve(settings_.population);
  for (int i = 0; i < settings_.population; ++i) pop.push_back(run.make(run.random_bits()));
  auto by_fitness = [](const Individual& a, const Individual& b) { return better(a, b); };
  std::sort(pop.begin(), pop.end(), by_fitness);
  const int max_moves = n <= 20 ? n * n : 4 * n;
  run.local_search(pop[0], max_moves);
  auto log_generation = [&](int gen) {
    r.log.push_back({gen, run.ws().evaluations(), pop[0].cardinality, pop[0].lambda, pop[0].feasible});
  };
  log_generation(0);
  int stall = 0;
  std::vector<Individual> next;
  next.reserve(settings_.population);
  std::unordered_set<std::string> seen;
  for (int gen = 1; gen <= settings_.generations; ++gen) {
    next.clear();
    for (int e = 0; e < settings_.elites; ++e) next.push_back(pop[e]);
    seen.clear();
    for (const Individual& e : next) seen.insert(GaRun::pack(e.bits));
    while (static_cast<int>(next.size()) < settings_.population) {
      const Individual& a = run.tournament(pop);
      const Individual& b = run.tournament(pop);
      Individual child = run.make(run.breed(a, b));
      // Diversity: a child equal to one already in the next generation is replaced by a random immigrant.
      if (!seen.insert(GaRun::pack(child.bits)).second) {
        child = run.make(run.random_bits());
        seen.insert(GaRun::pack(child.bits));
      }
      next.push_back(std::move(child));
    }
    std::sort(next.begin(), next.end(), by_fitness);
    const bool improved = better(next[0], pop[0]);
    if (improved) run.local_search(next[0], max_moves);
    pop.swap(next);
    log_generation(gen);
    stall = improved ? 0 : stall + 1;
    if (settings_.stall_generations > 0 && stall >= settings_.stall_generations) break;
  }
  return finish(pop[0]);
}

}  // namespace pdma::pinning
