"""pdma.Graph, the networkx bridge, Laplacians and their vectors."""
import itertools

import networkx as nx
import numpy as np
import pytest

import pdma


def test_graph_edges_are_one_based_and_sorted():
    g = pdma.Graph(4, [(3, 1), (2, 4), (1, 2)])
    assert g.n_agents == 4 and g.n_edges == 3
    assert g.edges == [(1, 2), (1, 3), (2, 4)]
    assert g.has_edge(1, 3) and g.has_edge(3, 1) and not g.has_edge(3, 4)
    assert [g.degree(i) for i in range(1, 5)] == [2, 2, 1, 1]
    assert g.is_connected() and g.n_components() == 1


@pytest.mark.parametrize("n,edges,msg", [
    (0, [], "n_agents = 0: expected 1..1024"),
    (1025, [], "n_agents = 1025: expected 1..1024"),
    (3, [(1, 1)], "edges[0] = (1, 1): a self-loop"),
    (3, [(1, 2), (2, 1)], "edges[1] = (2, 1): a duplicate link"),
    (3, [(1, 4)], "edges[0] = (1, 4): agent ids are 1..3"),
    (3, [(0, 2)], "edges[0] = (0, 2): agent ids are 1..3"),
])
def test_graph_refuses_bad_links(n, edges, msg):
    with pytest.raises(pdma.InputError) as e:
        pdma.Graph(n, edges)
    assert str(e.value) == msg
    assert isinstance(e.value, ValueError)


def test_graph_query_errors():
    g = pdma.Graph(3, [(1, 2)])
    with pytest.raises(pdma.InputError, match="agent ids are 1..3"):
        g.has_edge(0, 1)
    with pytest.raises(pdma.InputError, match="agent ids are 1..3"):
        g.degree(4)
    with pytest.raises(TypeError):
        pdma.Graph(3, [(1, 2, 3)])


def test_laplacian_matches_networkx():
    G = nx.watts_strogatz_graph(12, 4, 0.3, seed=7)
    g = pdma.Graph.from_networkx(G)
    A = nx.to_numpy_array(G, nodelist=range(12))
    L = np.diag(A.sum(axis=1)) - A
    np.testing.assert_array_equal(g.laplacian(), L)


def test_laplacian_vector_is_the_upper_triangle_row_major():
    G = nx.erdos_renyi_graph(9, 0.4, seed=3)
    g = pdma.Graph.from_networkx(G)
    L = g.laplacian()
    want = np.concatenate([L[i, i:] for i in range(9)])
    v = pdma.laplacian_vector(g)
    assert v.dtype == np.float64 and v.shape == (45,)
    np.testing.assert_array_equal(v, want)
    v32 = pdma.laplacian_vector(g, dtype=np.float32)
    assert v32.dtype == np.float32
    np.testing.assert_array_equal(v32, want.astype(np.float32))
    assert pdma.graph_from_laplacian_vector(v) == g
    with pytest.raises(pdma.InputError, match="expected float32 or float64"):
        pdma.laplacian_vector(g, dtype=np.int32)


def test_graph_from_laplacian_vector_errors():
    g = pdma.Graph(3, [(1, 2), (2, 3)])
    v = pdma.laplacian_vector(g)
    with pytest.raises(pdma.InputError, match="dtype float32, expected float64"):
        pdma.graph_from_laplacian_vector(v.astype(np.float32))
    with pytest.raises(pdma.InputError, match="not C-contiguous"):
        pdma.graph_from_laplacian_vector(np.repeat(v, 2)[::2])
    bad = v.copy()
    bad[1] = -0.5
    with pytest.raises(pdma.InputError):
        pdma.graph_from_laplacian_vector(bad)
    with pytest.raises(pdma.InputError):
        pdma.graph_from_laplacian_vector(np.zeros(5))


@pytest.mark.parametrize("seed", range(5))
def test_networkx_round_trip(seed):
    G = nx.connected_watts_strogatz_graph(15, 4, 0.4, seed=seed)
    g = pdma.Graph.from_networkx(G)
    assert g.n_agents == 15 and g.n_edges == G.number_of_edges()
    assert {(u + 1, v + 1) if u < v else (v + 1, u + 1) for u, v in G.edges()} == set(g.edges)
    H = g.to_networkx()
    assert sorted(H.nodes()) == list(range(15))
    assert nx.utils.graphs_equal(nx.Graph(G), H)
    assert pdma.Graph.from_networkx(H) == g


def test_from_networkx_labels_follow_node_order():
    G = nx.Graph()
    G.add_nodes_from(["b", "a", "c"])
    G.add_edges_from([("a", "c"), ("b", "a")])
    g = pdma.Graph.from_networkx(G)  # b -> 1, a -> 2, c -> 3
    assert g.edges == [(1, 2), (2, 3)]
    # integers that are not 0..N-1 follow the node order too
    G = nx.Graph([(10, 20), (20, 30)])
    assert pdma.Graph.from_networkx(G).edges == [(1, 2), (2, 3)]


def test_from_networkx_errors():
    G = nx.Graph([(0, 0), (0, 1)])
    with pytest.raises(pdma.InputError, match="a self-loop"):
        pdma.Graph.from_networkx(G)

    class Dangling:
        def number_of_nodes(self):
            return 2

        def edges(self):
            return [(0, 5)]

    with pytest.raises(pdma.InputError, match=r"link \(0, 5\) names a node"):
        pdma.Graph.from_networkx(Dangling())


def test_json_and_files(tmp_path, src, cli):
    g = pdma.Graph.load(src / "cases" / "comm" / "paper-ga.json")
    assert g.n_agents == 10 and g.n_edges == 20
    assert pdma.Graph.from_json(g.to_json()) == g
    p = tmp_path / "g.json"
    g.save(p)
    assert pdma.Graph.load(p) == g
    assert cli.json("decide", "--graph", p, "--json")["pinning"] == pdma.solve(g)["pinning"]
    with pytest.raises(pdma.InputError, match="unknown key"):
        pdma.Graph.from_json('{"n_agents": 2, "edges": [], "weights": 1}')


def test_graph_equality_and_all_pairs():
    edges = list(itertools.combinations(range(1, 6), 2))
    k5 = pdma.Graph(5, edges)
    assert k5 == pdma.Graph.from_networkx(nx.complete_graph(5))
    assert k5 != pdma.Graph(5, edges[:-1])
    assert "5 agents, 10 links" in repr(k5)
