#include "pdma/pinning/graph.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include "pdma/core/error.hpp"
#include "pdma/core/json_reader.hpp"

namespace pdma::pinning {

namespace {
void check_pair(int n, int u, int v) {
  if (u < 0 || u >= n || v < 0 || v >= n)
    throw std::invalid_argument("link {" + std::to_string(u + 1) + ", " + std::to_string(v + 1) +
                                "}: agent id out of range 1.." + std::to_string(n));
  if (u == v) throw std::invalid_argument("link {" + std::to_string(u + 1) + ", " + std::to_string(u + 1) + "}: self-loop");
}
}  // namespace

Graph::Graph(int n_agents) : n_(n_agents) {
  if (n_agents < 1 || n_agents > kMaxAgents)
    throw std::invalid_argument("n_agents = " + std::to_string(n_agents) + ": expected 1.." + std::to_string(kMaxAgents));
  adj_.assign(static_cast<std::size_t>(n_) * n_, 0);
  deg_.assign(n_, 0);
}

Graph Graph::from_edges(int n_agents, const std::vector<Edge>& edges) {
  Graph g(n_agents);
  for (const Edge& e : edges) g.add_edge(e.u, e.v);
  return g;
}

void Graph::add_edge(int u, int v) {
  check_pair(n_, u, v);
  if (has_edge(u, v))
    throw std::invalid_argument("link {" + std::to_string(std::min(u, v) + 1) + ", " + std::to_string(std::max(u, v) + 1) +
                                "}: duplicate link");
  adj_[static_cast<std::size_t>(u) * n_ + v] = 1;
  adj_[static_cast<std::size_t>(v) * n_ + u] = 1;
  ++deg_[u];
  ++deg_[v];
  ++m_;
}

void Graph::remove_edge(int u, int v) {
  check_pair(n_, u, v);
  if (!has_edge(u, v))
    throw std::invalid_argument("link {" + std::to_string(std::min(u, v) + 1) + ", " + std::to_string(std::max(u, v) + 1) +
                                "}: no such link");
  adj_[static_cast<std::size_t>(u) * n_ + v] = 0;
  adj_[static_cast<std::size_t>(v) * n_ + u] = 0;
  --deg_[u];
  --deg_[v];
  --m_;
}

std::vector<Edge> Graph::edges() const {
  std::vector<Edge> out;
  out.reserve(m_);
  for (int u = 0; u < n_; ++u)
    for (int v = u + 1; v < n_; ++v)
      if (has_edge(u, v)) out.push_back({u, v});
  return out;
}

std::vector<int> Graph::neighbours(int u) const {
  std::vector<int> out;
  out.reserve(deg_[u]);
  for (int v = 0; v < n_; ++v)
    if (has_edge(u, v)) out.push_back(v);
  return out;
}

std::vector<int> Graph::component_labels() const {
  std::vector<int> label(n_, -1);
  std::vector<int> stack;
  int next = 0;
  for (int s = 0; s < n_; ++s) {
    if (label[s] >= 0) continue;
    label[s] = next;
    stack.push_back(s);
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (int v = 0; v < n_; ++v)
        if (label[v] < 0 && has_edge(u, v)) {
          label[v] = next;
          stack.push_back(v);
        }
    }
    ++next;
  }
  return label;
}

int Graph::n_components() const {
  if (n_ == 0) return 0;
  const auto l = component_labels();
  int k = 0;
  for (int x : l) k = std::max(k, x + 1);
  return k;
}

bool Graph::is_connected() const { return n_components() <= 1; }

Eigen::MatrixXd Graph::laplacian() const {
  Eigen::MatrixXd l(n_, n_);
  laplacian(l);
  return l;
}

void Graph::laplacian(Eigen::Ref<Eigen::MatrixXd> out) const {
  if (out.rows() != n_ || out.cols() != n_)
    throw std::invalid_argument("laplacian: output must be " + std::to_string(n_) + " x " + std::to_string(n_));
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j < n_; ++j) out(i, j) = i == j ? static_cast<double>(deg_[i]) : -static_cast<double>(has_edge(i, j));
}

Eigen::MatrixXd Graph::adjacency() const {
  Eigen::MatrixXd a(n_, n_);
  for (int i = 0; i < n_; ++i)
    for (int j = 0; j < n_; ++j) a(i, j) = static_cast<double>(has_edge(i, j));
  return a;
}

int agents_from_vector_size(std::size_t size) {
  // N(N+1)/2 = size  <=>  N = (sqrt(8 size + 1) - 1) / 2.
  const auto n = static_cast<long long>(std::llround((std::sqrt(8.0 * static_cast<double>(size) + 1.0) - 1.0) / 2.0));
  if (n < 1 || static_cast<std::size_t>(n * (n + 1) / 2) != size)
    throw std::invalid_argument("a vectorised Laplacian has N(N+1)/2 values (1, 3, 6, ..., 55 for N = 10); got " +
                                std::to_string(size));
  return static_cast<int>(n);
}

namespace {
template <class T>
void vectorize_into(const Graph& g, T* out) {
  const int n = g.n_agents();
  std::size_t k = 0;
  for (int i = 0; i < n; ++i) {
    out[k++] = static_cast<T>(g.degree(i));
    for (int j = i + 1; j < n; ++j) out[k++] = g.has_edge(i, j) ? T(-1) : T(0);
  }
}
}  // namespace

Eigen::VectorXd vectorize_laplacian(const Graph& g) {
  Eigen::VectorXd v(laplacian_vector_size(g.n_agents()));
  vectorize_into(g, v.data());
  return v;
}
void vectorize_laplacian(const Graph& g, float* out) { vectorize_into(g, out); }
void vectorize_laplacian(const Graph& g, double* out) { vectorize_into(g, out); }

Graph graph_from_laplacian_vector(const double* v, std::size_t size) {
  int n = 0;
  try {
    n = agents_from_vector_size(size);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("Laplacian vector: ") + e.what());
  }
  if (n > Graph::kMaxAgents)
    throw InputError("Laplacian vector: N = " + std::to_string(n) + " exceeds " + std::to_string(Graph::kMaxAgents));
  Graph g(n);
  std::vector<double> diag(n);
  std::size_t k = 0;
  auto where = [](int i, int j) { return "(" + std::to_string(i + 1) + ", " + std::to_string(j + 1) + ")"; };
  for (int i = 0; i < n; ++i) {
    diag[i] = v[k++];
    if (!std::isfinite(diag[i])) throw InputError("Laplacian vector: entry " + where(i, i) + " is not finite");
    for (int j = i + 1; j < n; ++j) {
      const double x = v[k++];
      if (x == -1.0) {
        g.add_edge(i, j);
      } else if (x != 0.0) {
        throw InputError("Laplacian vector: entry " + where(i, j) + " = " + std::to_string(x) +
                         ": an off-diagonal entry must be 0 or -1");
      }
    }
  }
  for (int i = 0; i < n; ++i)
    if (diag[i] != static_cast<double>(g.degree(i)))
      throw InputError("Laplacian vector: entry " + where(i, i) + " = " + std::to_string(diag[i]) +
                       ": the diagonal must equal the degree " + std::to_string(g.degree(i)));
  return g;
}

Graph graph_from_laplacian_vector(const Eigen::Ref<const Eigen::VectorXd>& v) {
  if (v.innerStride() == 1) return graph_from_laplacian_vector(v.data(), static_cast<std::size_t>(v.size()));
  const Eigen::VectorXd copy = v;
  return graph_from_laplacian_vector(copy.data(), static_cast<std::size_t>(copy.size()));
}

namespace {
Graph graph_from_json(const nlohmann::json& j, const std::string& source) {
  io::ObjectReader r(j, source);
  const int n = r.get<int>("n_agents");
  if (n < 1 || n > Graph::kMaxAgents)
    r.fail("n_agents", "expected an integer in 1.." + std::to_string(Graph::kMaxAgents) + ", got " + std::to_string(n));
  const nlohmann::json& edges = r.at("edges");
  if (!edges.is_array())
    throw InputError(io::field_error(source, "edges", "expected an array of [i, j] pairs, got " + io::json_type_name(edges)));
  Graph g(n);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const std::string fld = "edges[" + std::to_string(e) + "]";
    const nlohmann::json& pair = edges[e];
    if (!pair.is_array() || pair.size() != 2)
      throw InputError(io::field_error(source, fld, "expected a pair [i, j] of agent ids, got " +
                                                        (pair.is_array() ? "an array of " + std::to_string(pair.size()) + " values"
                                                                         : io::json_type_name(pair))));
    int ids[2];
    for (int s = 0; s < 2; ++s) {
      ids[s] = r.convert<int>(pair[s], fld + "[" + std::to_string(s) + "]");
      if (ids[s] < 1 || ids[s] > n)
        throw InputError(io::field_error(source, fld + "[" + std::to_string(s) + "]",
                                         "agent id " + std::to_string(ids[s]) + " out of range 1.." + std::to_string(n)));
    }
    if (ids[0] == ids[1])
      throw InputError(io::field_error(source, fld, "self-loop [" + std::to_string(ids[0]) + ", " + std::to_string(ids[1]) +
                                                        "]: a link joins two different agents"));
    if (g.has_edge(ids[0] - 1, ids[1] - 1))
      throw InputError(io::field_error(source, fld, "duplicate link {" + std::to_string(std::min(ids[0], ids[1])) + ", " +
                                                        std::to_string(std::max(ids[0], ids[1])) + "}"));
    g.add_edge(ids[0] - 1, ids[1] - 1);
  }
  r.finish();
  return g;
}
}  // namespace

Graph parse_graph_json(std::string_view text, std::string_view source) {
  const std::string src(source);
  return graph_from_json(io::parse_json_text(text, src), src);
}

Graph read_graph_file(const std::filesystem::path& path) { return graph_from_json(io::read_json_file(path), path.string()); }

std::string graph_to_json(const Graph& g) {
  std::string s = "{\"n_agents\": " + std::to_string(g.n_agents()) + ", \"edges\": [";
  bool first = true;
  for (const Edge& e : g.edges()) {
    if (!first) s += ", ";
    first = false;
    s += '[';
    s += std::to_string(e.u + 1);
    s += ", ";
    s += std::to_string(e.v + 1);
    s += ']';
  }
  s += "]}";
  return s;
}

void write_graph_file(const Graph& g, const std::filesystem::path& path) {
  // Write to a temporary next to the target, then rename: a killed run never leaves a half-written file.
  const std::filesystem::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path.string() + ": cannot be opened for writing");
    out << graph_to_json(g) << '\n';
    out.flush();
    if (!out) throw InputError(path.string() + ": write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot be written (" + ec.message() + ")");
}

}  // namespace pdma::pinning
