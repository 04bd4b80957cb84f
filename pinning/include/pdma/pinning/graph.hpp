// Undirected simple communication graphs among N agents (DGs), and their Laplacian (eqs. 26-27).
// Agents are 0-based here; every user-facing surface (files, CLI output) numbers them 1..N (DG1..DGN).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace pdma::pinning {

/// A link between agents u < v (0-based).
struct Edge {
  int u = 0;
  int v = 0;
  friend bool operator==(const Edge&, const Edge&) = default;
  friend auto operator<=>(const Edge&, const Edge&) = default;
};

/// Undirected simple graph (no self-loops, no multi-links) on n_agents() >= 1 agents.
/// Adjacency is stored as an N x N byte matrix; all queries are O(1) or O(N).
class Graph {
 public:
  static constexpr int kMaxAgents = 1024;

  Graph() = default;
  /// N agents, no links. Throws std::invalid_argument unless 1 <= n <= kMaxAgents.
  explicit Graph(int n_agents);
  /// Throws std::invalid_argument on a self-loop, an id out of range or a duplicate link (0-based ids).
  static Graph from_edges(int n_agents, const std::vector<Edge>& edges);

  int n_agents() const noexcept { return n_; }
  int n_edges() const noexcept { return m_; }
  /// Adds link {u, v}; throws std::invalid_argument on a self-loop, an id out of range or an existing link.
  void add_edge(int u, int v);
  /// Removes link {u, v}; throws std::invalid_argument if it is absent.
  void remove_edge(int u, int v);
  bool has_edge(int u, int v) const noexcept { return adj_[static_cast<std::size_t>(u) * n_ + v] != 0; }
  int degree(int u) const noexcept { return deg_[u]; }
  /// All links with u < v, sorted lexicographically.
  std::vector<Edge> edges() const;
  /// Neighbours of u, ascending.
  std::vector<int> neighbours(int u) const;

  bool is_connected() const;
  /// Component label per agent: labels 0..k-1 in order of each component's smallest agent.
  std::vector<int> component_labels() const;
  int n_components() const;

  /// L = D - A (eqs. 26-27), N x N.
  Eigen::MatrixXd laplacian() const;
  /// Writes L into a caller-owned N x N matrix (no allocation when already sized).
  void laplacian(Eigen::Ref<Eigen::MatrixXd> out) const;
  /// A (eq. 27), N x N, 0/1.
  Eigen::MatrixXd adjacency() const;

  friend bool operator==(const Graph& a, const Graph& b) { return a.n_ == b.n_ && a.adj_ == b.adj_; }

 private:
  int n_ = 0;
  int m_ = 0;
  std::vector<std::uint8_t> adj_;  // row-major N x N, symmetric
  std::vector<int> deg_;
};

/// N(N+1)/2: the length of the vectorised Laplacian (55 for N = 10).
constexpr int laplacian_vector_size(int n_agents) { return n_agents * (n_agents + 1) / 2; }
/// N from a vector length; throws std::invalid_argument when `size` is not N(N+1)/2 for an integer N >= 1.
int agents_from_vector_size(std::size_t size);

/// Upper triangle of L including the diagonal, row-major: (1,1),(1,2),...,(1,N),(2,2),...,(N,N).
Eigen::VectorXd vectorize_laplacian(const Graph& g);
/// Same, into a caller buffer of laplacian_vector_size(N) values (no allocation).
void vectorize_laplacian(const Graph& g, float* out);
void vectorize_laplacian(const Graph& g, double* out);

/// The inverse of vectorize_laplacian: checks that `v` is the Laplacian of a simple graph (off-diagonal entries
/// 0 or -1, diagonal = degree, finite) and returns that graph. Throws pdma::InputError naming the first bad entry
/// by its 1-based (row, column).
Graph graph_from_laplacian_vector(const double* v, std::size_t size);
Graph graph_from_laplacian_vector(const Eigen::Ref<const Eigen::VectorXd>& v);

/// Graph file (JSON): {"n_agents": N, "edges": [[1,3],[1,5],...]} with 1-based ids. Throws pdma::InputError
/// naming the file and field for self-loops, duplicate links, ids out of range, wrong types and unknown keys.
Graph read_graph_file(const std::filesystem::path& path);
Graph parse_graph_json(std::string_view text, std::string_view source);
/// Canonical JSON text of a graph (1-based, edges sorted), one line.
std::string graph_to_json(const Graph& g);
void write_graph_file(const Graph& g, const std::filesystem::path& path);

}  // namespace pdma::pinning
