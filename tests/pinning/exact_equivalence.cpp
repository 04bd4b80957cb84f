// Equivalence harness: the library's ExactSolver against the reference copy of the solver before the N = 20-40
// speed work (tests/pinning/reference), graph by graph, one thread. Same set, cardinality, feasible / optimal flags
// and cardinality lower bound; lambda_min within 1e-12 relative (and counted when bit-identical). Prints per-graph
// median and mean thread CPU times of both.
//
//   exact_equivalence FAMILY N COUNT [SEED] [--cache FILE] [--new-only] [--slow]
//
// FAMILY: ws   - the generator's distribution: connected WS(N, 4, 0.2) base graphs from derive_seed(SEED, {N, t}),
//                t = 0, 1, ..., and every graph of each disruption path incl. the first disconnected one;
//         er   - ER(N, p) graphs, p = 5 / (N - 1) (often disconnected), from derive_seed(SEED, {N, i});
//         ties - symmetric graphs (ring lattices along their disruption paths, cycles, disjoint cycles, complete
//                graphs, stars, grids) under four gain settings.
// --cache FILE: reference results are read from FILE when it holds this run's family / N / count / seed, else
// computed and written there (the reference at N = 40 takes minutes). --new-only: time the new solver only
// (with the cache's answers to compare). --slow: list the graphs where the new solver takes over twice the
// reference's time and over 1 ms.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pdma/pinning/solver.hpp"
#include "pdma/pinning/topology.hpp"
#include "reference/exact_reference.hpp"

using namespace pdma::pinning;

namespace {

struct Case {
  Graph g;
  RateParams p;
};

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

Graph ring_lattice(int n, int k) {
  Graph g(n);
  for (int u = 0; u < n; ++u)
    for (int j = 1; j <= k / 2; ++j) {
      const int v = (u + j) % n;
      if (u != v && !g.has_edge(u, v)) g.add_edge(u, v);
    }
  return g;
}

std::vector<Case> make_cases(const std::string& family, int n, int count, std::uint64_t seed) {
  std::vector<Case> v;
  const RateParams base_p(30.0, 1.0, 10.0);
  if (family == "ws") {
    for (std::uint64_t t = 0; static_cast<int>(v.size()) < count; ++t) {
      Rng rng(derive_seed(seed, {static_cast<std::uint64_t>(n), t}));
      const Graph base = connected_watts_strogatz(n, 4, 0.2, rng);
      for (auto& g : disruption_sequence(base, rng, true)) v.push_back({std::move(g), base_p});
    }
  } else if (family == "er") {
    for (int i = 0; i < count; ++i) {
      Rng rng(derive_seed(seed, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(i)}));
      v.push_back({erdos_renyi(n, std::min(1.0, 5.0 / (n - 1)), rng), base_p});
    }
  } else if (family == "ties") {
    const RateParams ps[] = {base_p, RateParams(30.0, 0.5, 5.0), RateParams(30.0, 2.0, 15.0), RateParams(30.0, 1.0, 4.0)};
    std::vector<Graph> gs;
    for (std::uint64_t t = 0; static_cast<int>(gs.size()) < count; ++t) {
      Rng rng(derive_seed(seed, {static_cast<std::uint64_t>(n), t}));
      switch (t % 6) {
        case 0: {  // a ring lattice and its disruption path (the first graphs keep most symmetries)
          const auto seq = disruption_sequence(ring_lattice(n, 4), rng, true);
          for (std::size_t q = 0; q < seq.size() && q < 6; ++q) gs.push_back(seq[q]);
          break;
        }
        case 1: gs.push_back(ring_lattice(n, 2 + 2 * static_cast<int>(t / 6 % 3))); break;
        case 2: {  // disjoint equal cycles
          const int parts = 2 + static_cast<int>(t / 6 % 2);
          Graph g(n);
          const int len = n / parts;
          for (int c = 0; c < parts; ++c)
            for (int q = 0; q < len; ++q) {
              const int u = c * len + q, w = c * len + (q + 1) % len;
              if (u != w && !g.has_edge(u, w)) g.add_edge(u, w);
            }
          for (int u = parts * len; u + 1 < n; ++u) g.add_edge(u, u + 1);
          gs.push_back(g);
          break;
        }
        case 3: {  // complete graph or star
          Graph g(n);
          if (t / 6 % 2 == 0) {
            for (int a = 0; a < n; ++a)
              for (int b = a + 1; b < n; ++b) g.add_edge(a, b);
          } else {
            for (int b = 1; b < n; ++b) g.add_edge(0, b);
          }
          gs.push_back(g);
          break;
        }
        case 4: {  // a grid, rows of 5
          Graph g(n);
          for (int u = 0; u < n; ++u) {
            if ((u + 1) % 5 != 0 && u + 1 < n) g.add_edge(u, u + 1);
            if (u + 5 < n) g.add_edge(u, u + 5);
          }
          gs.push_back(g);
          break;
        }
        default: {  // a ring lattice with a few random chords
          Graph g = ring_lattice(n, 4);
          for (int q = 0; q < 2; ++q) {
            const int a = static_cast<int>(rng.uniform_int(n)), b = static_cast<int>(rng.uniform_int(n));
            if (a != b && !g.has_edge(a, b)) g.add_edge(a, b);
          }
          gs.push_back(g);
        }
      }
    }
    gs.resize(static_cast<std::size_t>(count));
    for (std::size_t i = 0; i < gs.size(); ++i) v.push_back({gs[i], ps[i % 4]});
  } else {
    std::fprintf(stderr, "unknown family %s\n", family.c_str());
    std::exit(2);
  }
  v.resize(static_cast<std::size_t>(count), v.back());
  return v;
}

struct Answer {
  PinSet set;
  double lambda = 0.0;
  int card = 0, lb = 0;
  bool feasible = false, optimal = false, stopped = false;
  double us = 0.0;
};

Answer answer_of(const PinningResult& r, double us) {
  return {r.pinning, r.lambda_min, r.cardinality, r.cardinality_lower_bound, r.feasible, r.optimal, r.stopped, us};
}

std::string header(const std::string& family, int n, int count, std::uint64_t seed) {
  return "exact_reference " + family + " " + std::to_string(n) + " " + std::to_string(count) + " " +
         std::to_string(seed);
}

bool load(const std::string& file, const std::string& head, std::vector<Answer>& out) {
  std::ifstream in(file);
  std::string line;
  if (!in || !std::getline(in, line) || line != head) return false;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    Answer a;
    std::string lam;
    int f, o, st, m;
    s >> lam >> a.card >> a.lb >> f >> o >> st >> a.us >> m;
    a.lambda = std::strtod(lam.c_str(), nullptr);
    a.feasible = f, a.optimal = o, a.stopped = st;
    a.set.resize(static_cast<std::size_t>(m));
    for (int& x : a.set) s >> x;
    out.push_back(a);
  }
  return true;
}

void save(const std::string& file, const std::string& head, const std::vector<Answer>& v) {
  std::ofstream o(file);
  o << head << "\n";
  for (const Answer& a : v) {
    char lam[64];
    std::snprintf(lam, sizeof lam, "%a", a.lambda);
    o << lam << " " << a.card << " " << a.lb << " " << a.feasible << " " << a.optimal << " " << a.stopped << " "
      << a.us << " " << a.set.size();
    for (int x : a.set) o << " " << x;
    o << "\n";
  }
}

double median(std::vector<double> t) {
  std::nth_element(t.begin(), t.begin() + t.size() / 2, t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: exact_equivalence ws|er|ties N COUNT [SEED] [--cache FILE] [--new-only]\n");
    return 2;
  }
  const std::string family = argv[1];
  const int n = std::atoi(argv[2]), count = std::atoi(argv[3]);
  std::uint64_t seed = 7001;
  std::string cache;
  bool new_only = false, slow = false;  // --slow: list the graphs where the new solver takes > 2x and > 1 ms
  for (int a = 4; a < argc; ++a) {
    const std::string s = argv[a];
    if (s == "--cache" && a + 1 < argc) cache = argv[++a];
    else if (s == "--new-only") new_only = true;
    else if (s == "--slow") slow = true;
    else seed = std::strtoull(s.c_str(), nullptr, 10);
  }
  const auto cases = make_cases(family, n, count, seed);
  const std::string head = header(family, n, count, seed);
  std::vector<Answer> ref;
  const bool cached = !cache.empty() && load(cache, head, ref);
  if (!cached) {
    ref.clear();
    if (new_only) {
      std::fprintf(stderr, "--new-only needs a cache of this run\n");
      return 2;
    }
    double ref_evals = 0.0;
    for (const Case& c : cases) {
      const double t0 = thread_cpu_us();
      const PinningResult r = reference::ReferenceExact(c.p).solve(c.g);
      ref_evals += static_cast<double>(r.evaluations);
      ref.push_back(answer_of(r, thread_cpu_us() - t0));
    }
    if (!cache.empty()) save(cache, head, ref);
    std::printf("  reference: mean evaluations per graph %.0f\n", ref_evals / cases.size());
  }
  int same_set = 0, same_card = 0, same_lb = 0, same_flags = 0, lambda_ok = 0, lambda_bits = 0, all_ok = 0;
  double worst_rel = 0.0;
  std::vector<double> t_ref, t_new;
  double evals = 0.0;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const double t0 = thread_cpu_us();
    const PinningResult r = ExactSolver(c.p).solve(c.g);
    const Answer b = answer_of(r, thread_cpu_us() - t0);
    evals += static_cast<double>(r.evaluations);
    const Answer& a = ref[i];
    t_ref.push_back(a.us);
    t_new.push_back(b.us);
    const double rel = std::abs(a.lambda - b.lambda) / std::max(std::abs(a.lambda), 1e-300);
    worst_rel = std::max(worst_rel, rel);
    const bool s = a.set == b.set, k = a.card == b.card, l = a.lb == b.lb,
               f = a.feasible == b.feasible && a.optimal == b.optimal && a.stopped == b.stopped,
               lam = rel <= 1e-12;
    same_set += s, same_card += k, same_lb += l, same_flags += f, lambda_ok += lam;
    lambda_bits += a.lambda == b.lambda;
    all_ok += s && k && l && f && lam;
    if (slow && b.us > 2.0 * a.us && b.us > 1000.0)
      std::printf("SLOW i=%zu reference %.3f ms new %.3f ms k=%d C=%g rho*=%g %s\n", i, a.us * 1e-3, b.us * 1e-3, b.card,
                  c.p.pinning_gain, c.p.rho_star, graph_to_json(c.g).c_str());
    if (!(s && k && l && f && lam)) {
      std::printf("MISMATCH %s N=%d i=%zu: ref k=%d lb=%d lambda=%.17g opt=%d, new k=%d lb=%d lambda=%.17g opt=%d "
                  "set %s\n  %s\n",
                  family.c_str(), n, i, a.card, a.lb, a.lambda, a.optimal, b.card, b.lb, b.lambda, b.optimal,
                  s ? "same" : "differs", graph_to_json(c.g).c_str());
    }
  }
  double mean_ref = 0, mean_new = 0;
  for (std::size_t i = 0; i < t_ref.size(); ++i) mean_ref += t_ref[i], mean_new += t_new[i];
  mean_ref /= t_ref.size(), mean_new /= t_new.size();
  std::printf("%s N=%d graphs=%zu seed=%llu: all fields equal %d/%zu (set %d, k %d, k_lb %d, flags %d, lambda 1e-12 %d, "
              "lambda bits %d, worst rel %.3g)\n",
              family.c_str(), n, cases.size(), static_cast<unsigned long long>(seed), all_ok, cases.size(), same_set,
              same_card, same_lb, same_flags, lambda_ok, lambda_bits, worst_rel);
  std::printf("  new solver: mean evaluations (search nodes + eigen-solves) per graph %.0f\n", evals / cases.size());
  std::printf("  cpu per graph: reference median %.4f ms mean %.4f ms%s; new median %.4f ms mean %.4f ms\n",
              median(t_ref) * 1e-3, mean_ref * 1e-3, cached ? " (from the cache's run)" : "",
              median(t_new) * 1e-3, mean_new * 1e-3);
  return all_ok == static_cast<int>(cases.size()) ? 0 : 1;
}
