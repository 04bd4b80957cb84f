#!/usr/bin/python3
"""A pinning dataset read with h5py into pandas, and the DNN decided on every row with Decider.decide_batch.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/dataset_pandas.py [DATASET.h5]

Without an argument a small dataset is written first (h5py; the required arrays and attributes of docs/formats.md,
labels from pdma.solve). Prints the cardinality histogram and rate statistics of the labels, and how often the
certified decision pins as few DGs as the label.
"""
import pathlib
import sys
import tempfile

import h5py
import numpy as np
import pandas as pd

import pdma

ROOT = pathlib.Path(__file__).resolve().parents[2]


def write_small(path, paths=30):
    graphs = []
    for s in range(1, paths + 1):
        graphs += pdma.topology.degrade(pdma.topology.watts_strogatz(10, 4, 0.3, seed=s, connected=True), seed=s)[0]
    labels = [pdma.solve(g) for g in graphs]
    with h5py.File(path, "w") as f:
        f["laplacian"] = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
        f["pinning"] = np.array([[int(i + 1 in r["pinning"]) for i in range(10)] for r in labels], dtype=np.uint8)
        f["rate"] = np.array([r["rate"] for r in labels])
        f["cardinality"] = np.array([r["cardinality"] for r in labels], dtype=np.uint8)
        f.attrs["format"] = "pinning-dataset"
        f.attrs["format_version"] = np.int32(1)
        f.attrs["n_agents"] = np.int32(10)
        f.attrs["control_gain"], f.attrs["pinning_gain"], f.attrs["rho_star"] = 30.0, 1.0, 10.0


def main():
    if len(sys.argv) > 1:
        path = pathlib.Path(sys.argv[1])
    else:
        path = pathlib.Path(tempfile.mkdtemp()) / "small.h5"
        write_small(path)
        print(f"wrote {path}")
    with h5py.File(path, "r") as f:
        n = int(f.attrs["n_agents"])
        X = f["laplacian"][()]
        df = pd.DataFrame({"rate": f["rate"][()], "cardinality": f["cardinality"][()]})
    print(f"{len(df)} samples, N = {n}")
    print("labels by cardinality:\n" + df["cardinality"].value_counts().sort_index().to_string())
    print("label rate (1/s):\n" + df["rate"].describe().to_string())
    if n == 10:
        out = pdma.Decider(pdma.Model.load(ROOT / "models" / "n10-ws-k4.json")).decide_batch(X)
        df["dnn_cardinality"] = out["pins"].sum(axis=1)
        df["dnn_rate"] = out["rate"]
        print(f"certified DNN: feasible {out['feasible'].mean():.1%}, "
              f"cardinality-optimal {(df['dnn_cardinality'] == df['cardinality']).mean():.1%}, "
              f"rate ratio {(df['dnn_rate'] / df['rate'])[df['dnn_cardinality'] == df['cardinality']].mean():.3f}")


if __name__ == "__main__":
    main()
