"""pdma from Python: pinning decisions for distributed secondary control of islanded microgrids.

Agents are numbered 1..N everywhere on this surface (graph files, pins, CLI output). Results carry the keys that
`pdma <command> --json` prints. Bad input raises :class:`pdma.InputError` (a ``ValueError``) with the CLI's one-line
message. See docs/python.md.
"""
import json as _json
import os as _os

import numpy as _np

from ._pdma import Decider, Graph, InputError, Model, graph_from_laplacian_vector, laplacian_vector
from . import _pdma
from . import topology

__all__ = ["Decider", "Graph", "InputError", "Model", "graph_from_laplacian_vector", "laplacian_vector", "modes",
           "powerflow", "rate", "solve", "topology"]


def _from_networkx(G):
    """Graph of a networkx-like object (``number_of_nodes()`` and ``edges()``).

    Node-to-agent mapping: when the nodes are exactly the integers 0..N-1 (networkx's generators), node i is agent
    i + 1; otherwise the k-th node of ``G.nodes()`` (iteration order) is agent k (1-based). Self-loops and
    multi-links are refused (pdma.InputError).
    """
    n = int(G.number_of_nodes())
    nodes = list(G.nodes()) if hasattr(G, "nodes") else None
    if nodes is not None and len(nodes) != n:
        raise InputError(f"from_networkx: nodes() lists {len(nodes)} nodes, number_of_nodes() says {n}")
    if nodes is None or set(nodes) == set(range(n)) and all(type(v) is int for v in nodes):
        index = {v: v + 1 for v in range(n)}
    else:
        index = {v: k + 1 for k, v in enumerate(nodes)}
    edges = []
    for e in G.edges():
        u, v = e[0], e[1]
        if u not in index or v not in index:
            raise InputError(f"from_networkx: link ({u!r}, {v!r}) names a node that is not among the {n} nodes")
        edges.append((index[u], index[v]))
    return Graph(n, edges)


def _to_networkx(self):
    """A networkx.Graph with nodes 0..N-1 (agent k is node k - 1), the inverse of Graph.from_networkx."""
    import networkx as nx
    G = nx.Graph()
    G.add_nodes_from(range(self.n_agents))
    G.add_edges_from((u - 1, v - 1) for u, v in self.edges)
    return G


Graph.from_networkx = staticmethod(_from_networkx)
Graph.to_networkx = _to_networkx


def _graph(graph):
    if isinstance(graph, Graph):
        return graph
    if isinstance(graph, (str, _os.PathLike)):
        return Graph.load(graph)
    if hasattr(graph, "number_of_nodes") and hasattr(graph, "edges"):
        return _from_networkx(graph)
    raise InputError(f"graph: a {type(graph).__name__}, expected a pdma.Graph, a graph file path or a networkx graph")


def solve(graph, solver="exact", control_gain=30.0, pinning_gain=1.0, rho_star=10.0, seed=1, time_limit=0.0,
          node_limit=0):
    """Solves problems (33)-(34) for `graph` (pdma.Graph, networkx graph or graph file path).

    Returns a dict with the keys of ``pdma decide --json``: pinning (1-based ids), cardinality, lambda_min, rate
    (1/s), feasible, optimal, solver, elapsed_us. `solver` is exact, ga, greedy or degree; `seed` seeds the GA.
    `time_limit` (seconds) and `node_limit` (search nodes; deterministic) budget the exact solver (0 = run to
    proof): when one runs out, the best set found is returned with optimal False, stopped True and the proven
    bounds cardinality_lower_bound and lambda_upper_bound (docs/pinning.md, "Budget").
    """
    return _pdma._solve(_graph(graph), str(solver), float(control_gain), float(pinning_gain), float(rho_star),
                        int(seed), float(time_limit), int(node_limit))


def rate(graph, pins, control_gain=30.0, pinning_gain=1.0, rho_star=10.0):
    """lambda_min, rate Gc * lambda_min(L + C Psi) (eq. 30) and feasibility of a given set of 1-based pins.

    The keys of ``pdma decide --set ... --json`` (solver "given", optimal False).
    """
    return _pdma._rate(_graph(graph), [int(p) for p in pins], float(control_gain), float(pinning_gain),
                       float(rho_star))


def powerflow(case, mode=None, tolerance=1e-10, max_iterations=30):
    """Islanded power flow of a case file: the dict ``pdma powerflow --json`` prints (p.u., degrees)."""
    return _json.loads(_pdma._powerflow(_os.fspath(case), mode or "", float(tolerance), int(max_iterations)))


def modes(case, mode=None, top=3):
    """Small-signal modes of a case at its steady state: the dict ``pdma modes --json`` prints, plus
    ``"eigenvalues"``: every eigenvalue (1/s) as a complex128 numpy array in the order of ``analysis.modes``."""
    out = _json.loads(_pdma._modes(_os.fspath(case), mode or "", int(top)))
    ms = out["analysis"]["modes"]
    out["eigenvalues"] = _np.array([complex(m["real"], m["imag"]) for m in ms], dtype=_np.complex128)
    return out
