#!/usr/bin/python3
"""A networkx graph -> pinning decisions along a link-failure path -> a matplotlib figure.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/disruption_path.py [--out disruption.png] [--seed 4]

The communication graph is networkx's connected Watts-Strogatz graph (N = 10, k = 4, p = 0.3; node i is DGi+1).
Links fail one at a time (pdma.topology.degrade) until the graph splits; at every step the exact solver
(problems (33)-(34)) and the certified DNN decision of models/n10-ws-k4.json pick the pinned DGs. The figure shows
both rates Gc * lambda_min(L + C Psi) (eq. 30) against rho* and the number of pinned DGs.
"""
import argparse
import pathlib

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import networkx as nx  # noqa: E402

import pdma  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="disruption.png", help="figure to write (PNG)")
    ap.add_argument("--seed", type=int, default=4, help="seed of the graph and of the failures")
    ap.add_argument("--model", default=str(ROOT / "models" / "n10-ws-k4.json"), help="pinning model (N = 10)")
    a = ap.parse_args()

    G = nx.connected_watts_strogatz_graph(10, 4, 0.3, seed=a.seed)
    base = pdma.Graph.from_networkx(G)
    graphs, failed = pdma.topology.degrade(base, seed=a.seed)
    decider = pdma.Decider(pdma.Model.load(a.model))

    steps, exact_rate, dnn_rate, exact_k, dnn_k = [], [], [], [], []
    for i, g in enumerate(graphs):
        ex = pdma.solve(g)
        dn = decider.decide(g)
        steps.append(i)
        exact_rate.append(ex["rate"])
        dnn_rate.append(dn["rate"])
        exact_k.append(ex["cardinality"])
        dnn_k.append(dn["cardinality"])
        link = "" if i == 0 else f"  (link {failed[i - 1][0]}-{failed[i - 1][1]} failed)"
        print(f"step {i:2d}: {g.n_edges:2d} links  exact {ex['pinning']} {ex['rate']:.3f} 1/s   "
              f"dnn {dn['pinning']} {dn['rate']:.3f} 1/s{link}")

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax1.plot(steps, exact_rate, "o-", label="exact solver")
    ax1.plot(steps, dnn_rate, "s--", label="certified DNN")
    ax1.axhline(10.0, color="k", lw=0.8, ls=":", label="rho* = 10 1/s")
    ax1.set_ylabel("rate Gc lambda_min (1/s)")
    ax1.legend()
    ax2.step(steps, exact_k, where="mid", label="exact solver")
    ax2.step(steps, dnn_k, where="mid", ls="--", label="certified DNN")
    ax2.set_ylabel("pinned DGs")
    ax2.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    ax2.set_xlabel("links failed")
    ax2.legend()
    fig.suptitle(f"disruption path of a Watts-Strogatz graph (N = 10, seed {a.seed})")
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
