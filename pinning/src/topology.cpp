#include "pdma/pinning/topology.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace pdma::pinning {

namespace {
void check_probability(double p, const char* who) {
  if (!(p >= 0.0 && p <= 1.0))
    throw std::invalid_argument(std::string(who) + ": p = " + std::to_string(p) + ": expected 0 <= p <= 1");
}
void check_n(int n, const char* who) {
  if (n < 1 || n > Graph::kMaxAgents)
    throw std::invalid_argument(std::string(who) + ": n = " + std::to_string(n) + ": expected 1.." +
                                std::to_string(Graph::kMaxAgents));
}
}  // namespace

Graph watts_strogatz(int n, int k, double p, Rng& rng) {
  check_n(n, "watts_strogatz");
  if (k < 0 || k >= n || k % 2 != 0)
    throw std::invalid_argument("watts_strogatz: k = " + std::to_string(k) + ": expected an even k with 0 <= k < n = " +
                                std::to_string(n));
  check_probability(p, "watts_strogatz");
  Graph g(n);
  const int half = k / 2;
  // Ring lattice: u -- u+j (mod n) for j = 1..k/2.
  for (int j = 1; j <= half; ++j)
    for (int u = 0; u < n; ++u) g.add_edge(u, (u + j) % n);
  // Rewiring, in networkx's order (j outer, u inner): with probability p the lattice link (u, u+j) becomes (u, w),
  // w drawn uniformly from all agents until it is neither u nor a neighbour of u; when u is already linked to
  // every other agent the link is kept.
  for (int j = 1; j <= half; ++j) {
    for (int u = 0; u < n; ++u) {
      const int v = (u + j) % n;
      if (!(rng.uniform01() < p)) continue;
      int w = static_cast<int>(rng.uniform_int(static_cast<std::uint64_t>(n)));
      bool rewire = true;
      while (w == u || g.has_edge(u, w)) {
        w = static_cast<int>(rng.uniform_int(static_cast<std::uint64_t>(n)));
        if (g.degree(u) >= n - 1) {
          rewire = false;
          break;
        }
      }
      if (rewire) {
        g.remove_edge(u, v);
        g.add_edge(u, w);
      }
    }
  }
  return g;
}

Graph connected_watts_strogatz(int n, int k, double p, Rng& rng, int max_tries) {
  if (max_tries < 1)
    throw std::invalid_argument("connected_watts_strogatz: max_tries = " + std::to_string(max_tries) + ": expected >= 1");
  for (int t = 0; t < max_tries; ++t) {
    Graph g = watts_strogatz(n, k, p, rng);
    if (g.is_connected()) return g;
  }
  throw std::runtime_error("connected_watts_strogatz: no connected graph in " + std::to_string(max_tries) +
                           " tries (n = " + std::to_string(n) + ", k = " + std::to_string(k) + ", p = " + std::to_string(p) + ")");
}

Graph erdos_renyi(int n, double p, Rng& rng) {
  check_n(n, "erdos_renyi");
  check_probability(p, "erdos_renyi");
  Graph g(n);
  for (int u = 0; u < n; ++u)
    for (int v = u + 1; v < n; ++v)
      if (rng.uniform01() < p) g.add_edge(u, v);
  return g;
}

Graph barabasi_albert(int n, int m, Rng& rng) {
  check_n(n, "barabasi_albert");
  if (m < 1 || m >= n)
    throw std::invalid_argument("barabasi_albert: m = " + std::to_string(m) + ": expected 1 <= m < n = " + std::to_string(n));
  Graph g(n);
  // Initial star: agent 0 linked to agents 1..m.
  for (int v = 1; v <= m; ++v) g.add_edge(0, v);
  // Every endpoint of every link, once per link end: sampling uniformly from it is sampling proportional to degree.
  std::vector<int> ends;
  ends.reserve(static_cast<std::size_t>(2) * m * n);
  for (int v = 1; v <= m; ++v) {
    ends.push_back(0);
    ends.push_back(v);
  }
  std::vector<int> targets;
  std::vector<std::uint8_t> chosen(n, 0);
  for (int source = m + 1; source < n; ++source) {
    targets.clear();
    while (static_cast<int>(targets.size()) < m) {
      const int t = ends[rng.uniform_int(ends.size())];
      if (!chosen[t]) {
        chosen[t] = 1;
        targets.push_back(t);
      }
    }
    for (int t : targets) {
      g.add_edge(source, t);
      chosen[t] = 0;
      ends.push_back(t);
      ends.push_back(source);
    }
  }
  return g;
}

std::vector<Graph> disruption_sequence(const Graph& base, Rng& rng, bool include_disconnected,
                                       std::vector<Edge>& failed) {
  failed.clear();
  std::vector<Graph> seq;
  if (!base.is_connected()) {
    if (include_disconnected) seq.push_back(base);
    return seq;
  }
  seq.push_back(base);
  Graph g = base;
  std::vector<Edge> links = g.edges();  // kept sorted: the draw depends only on the graph and the stream
  while (!links.empty()) {
    const auto i = static_cast<std::size_t>(rng.uniform_int(links.size()));
    const Edge e = links[i];
    links.erase(links.begin() + static_cast<std::ptrdiff_t>(i));
    g.remove_edge(e.u, e.v);
    const bool connected = g.is_connected();
    if (connected || include_disconnected) {
      failed.push_back(e);
      seq.push_back(g);
    }
    if (!connected) break;
  }
  return seq;
}

std::vector<Graph> disruption_sequence(const Graph& base, Rng& rng, bool include_disconnected) {
  std::vector<Edge> failed;
  return disruption_sequence(base, rng, include_disconnected, failed);
}

}  // namespace pdma::pinning
