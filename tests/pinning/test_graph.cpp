// Graph, Laplacian (eqs. 26-27), vectorisation and its inverse, graph JSON files.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pdma/core/error.hpp"
#include "pdma/pinning/graph.hpp"
#include "pdma/pinning/random.hpp"
#include "pdma/pinning/topology.hpp"
#include "test_util.hpp"

using namespace pdma::pinning;

TEST(Graph, BasicsAndRefusals) {
  Graph g(4);
  g.add_edge(0, 1);
  g.add_edge(2, 1);
  EXPECT_EQ(g.n_edges(), 2);
  EXPECT_TRUE(g.has_edge(1, 2));
  EXPECT_EQ(g.degree(1), 2);
  EXPECT_EQ(g.edges(), (std::vector<Edge>{{0, 1}, {1, 2}}));
  EXPECT_EQ(g.neighbours(1), (std::vector<int>{0, 2}));
  EXPECT_EQ(g.n_components(), 2);
  EXPECT_EQ(g.component_labels(), (std::vector<int>{0, 0, 0, 1}));
  EXPECT_FALSE(g.is_connected());
  EXPECT_THROW(g.add_edge(1, 1), std::invalid_argument);
  EXPECT_THROW(g.add_edge(1, 0), std::invalid_argument);
  EXPECT_THROW(g.add_edge(0, 4), std::invalid_argument);
  EXPECT_THROW(g.add_edge(-1, 2), std::invalid_argument);
  EXPECT_THROW(g.remove_edge(0, 3), std::invalid_argument);
  g.remove_edge(1, 0);
  EXPECT_EQ(g.n_edges(), 1);
  EXPECT_THROW(Graph(0), std::invalid_argument);
  EXPECT_THROW(Graph(Graph::kMaxAgents + 1), std::invalid_argument);
  EXPECT_NO_THROW(Graph(128));
}

TEST(Graph, LaplacianIsDegreeMinusAdjacency) {
  const Graph g = test::graph1(4, {{1, 2}, {2, 3}, {2, 4}});
  Eigen::MatrixXd expect(4, 4);
  expect << 1, -1, 0, 0,  //
      -1, 3, -1, -1,      //
      0, -1, 1, 0,        //
      0, -1, 0, 1;
  EXPECT_EQ(g.laplacian(), expect);
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(4, 4);
  for (int i = 0; i < 4; ++i) d(i, i) = g.degree(i);
  EXPECT_EQ(g.laplacian(), d - g.adjacency());
  EXPECT_NEAR(g.laplacian().rowwise().sum().norm(), 0.0, 0.0);
}

TEST(Graph, VectorisationOrderAndRoundTrip) {
  const Graph g = test::graph1(3, {{1, 3}, {2, 3}});
  // (1,1),(1,2),(1,3),(2,2),(2,3),(3,3)
  const Eigen::VectorXd v = vectorize_laplacian(g);
  ASSERT_EQ(v.size(), 6);
  EXPECT_EQ(std::vector<double>(v.data(), v.data() + 6), (std::vector<double>{1, 0, -1, 1, -1, 2}));
  EXPECT_EQ(laplacian_vector_size(10), 55);
  EXPECT_EQ(agents_from_vector_size(55), 10);
  EXPECT_THROW(agents_from_vector_size(54), std::invalid_argument);
  EXPECT_THROW(agents_from_vector_size(0), std::invalid_argument);
  for (std::uint64_t s = 0; s < 50; ++s) {
    Rng rng(s);
    const int n = 1 + static_cast<int>(rng.uniform_int(40));
    const Graph h = erdos_renyi(n, rng.uniform01(), rng);
    EXPECT_EQ(graph_from_laplacian_vector(vectorize_laplacian(h)), h);
    std::vector<float> f(laplacian_vector_size(n));
    vectorize_laplacian(h, f.data());
    std::vector<double> back(f.begin(), f.end());
    EXPECT_EQ(graph_from_laplacian_vector(back.data(), back.size()), h);
  }
}

TEST(Graph, LaplacianVectorInverseRefusesNonLaplacians) {
  auto msg = [](std::vector<double> v) {
    try {
      graph_from_laplacian_vector(v.data(), v.size());
    } catch (const pdma::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg({1, -1, 1, 0}).find("N(N+1)/2"), std::string::npos);
  EXPECT_NE(msg({1, -0.5, 1}).find("(1, 2)"), std::string::npos);       // off-diagonal not 0/-1
  EXPECT_NE(msg({1, 1, 1}).find("(1, 2)"), std::string::npos);
  EXPECT_NE(msg({2, -1, 1}).find("(1, 1)"), std::string::npos);         // diagonal != degree
  EXPECT_NE(msg({1, -1, 0, 1, 0, 1}).find("(3, 3)"), std::string::npos);
  EXPECT_NE(msg({std::nan(""), 0, 0}).find("(1, 1)"), std::string::npos);
}

namespace {
std::string parse_error(const std::string& text) {
  try {
    parse_graph_json(text, "g.json");
  } catch (const pdma::InputError& e) {
    return e.what();
  }
  return "no error";
}
}  // namespace

TEST(GraphFile, RefusesBadInputNamingTheField) {
  EXPECT_EQ(parse_error(R"({"n_agents": 3, "edges": [[1, 1]]})").find("g.json: field 'edges[0]'"), 0u);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [[1, 1]]})").find("self-loop"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [[1, 2], [2, 1]]})").find("'edges[1]': duplicate link {1, 2}"),
            std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [[1, 4]]})").find("'edges[0][1]': agent id 4 out of range 1..3"),
            std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [[0, 1]]})").find("'edges[0][0]'"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [["1", 2]]})").find("'edges[0][0]': expected an integer"),
            std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [[1, 2.5]]})").find("'edges[0][1]': expected an integer"),
            std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [[1, 2, 3]]})").find("'edges[0]': expected a pair"),
            std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": {}})").find("'edges': expected an array"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": "3", "edges": []})").find("'n_agents': expected an integer"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 0, "edges": []})").find("'n_agents'"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3})").find("'edges': missing"), std::string::npos);
  EXPECT_NE(parse_error(R"({"edges": []})").find("'n_agents': missing"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [], "weights": []})").find("'weights': unknown key"),
            std::string::npos);
  EXPECT_NE(parse_error(R"([1, 2])").find("expected an object"), std::string::npos);
  EXPECT_NE(parse_error(R"({"n_agents": 3, "edges": [)").find("not valid JSON"), std::string::npos);
  EXPECT_THROW(read_graph_file("/nonexistent/g.json"), pdma::InputError);
}

TEST(GraphFile, RoundTrip) {
  const std::filesystem::path dir = PDMA_TEST_TMP;
  std::filesystem::create_directories(dir);
  for (std::uint64_t s = 0; s < 20; ++s) {
    Rng rng(s + 100);
    const Graph g = watts_strogatz(12 + static_cast<int>(s), 4, 0.5, rng);
    EXPECT_EQ(parse_graph_json(graph_to_json(g), "text"), g);
    const auto path = dir / ("graph_roundtrip_" + std::to_string(s) + ".json");
    write_graph_file(g, path);
    EXPECT_EQ(read_graph_file(path), g);
  }
  EXPECT_EQ(graph_to_json(test::graph1(3, {{3, 1}, {1, 2}})), R"({"n_agents": 3, "edges": [[1, 2], [1, 3]]})");
  EXPECT_EQ(graph_to_json(Graph(1)), R"({"n_agents": 1, "edges": []})");
}
