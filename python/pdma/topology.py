"""Seeded random communication graphs and link-failure sequences; the same seed and settings give the same graph
as ``pdma topology`` (the generators are the library's, with its random stream)."""
from . import _pdma

__all__ = ["watts_strogatz", "erdos_renyi", "barabasi_albert", "degrade"]


def watts_strogatz(n=10, k=4, p=0.3, seed=1, connected=False, max_tries=1000):
    """Watts-Strogatz small world (``pdma topology ws``); `connected` redraws until connected."""
    return _pdma._watts_strogatz(int(n), int(k), float(p), int(seed), bool(connected), int(max_tries))


def erdos_renyi(n=10, p=0.4, seed=1):
    """Erdos-Renyi G(n, p) (``pdma topology er``)."""
    return _pdma._erdos_renyi(int(n), float(p), int(seed))


def barabasi_albert(n=10, m=2, seed=1):
    """Barabasi-Albert preferential attachment (``pdma topology ba``)."""
    return _pdma._barabasi_albert(int(n), int(m), int(seed))


def degrade(graph, seed=1, include_disconnected=False):
    """Disruption sequence (``pdma topology degrade``): random links fail one at a time until the graph splits.

    Returns ``(graphs, failed_links)``: the graphs from `graph` itself on, and the 1-based link removed at each step.
    """
    graphs, failed = _pdma._degrade(graph, int(seed), bool(include_disconnected))
    return graphs, [tuple(f) for f in failed]
