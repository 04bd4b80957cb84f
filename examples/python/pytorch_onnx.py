#!/usr/bin/python3
"""A pinning MLP trained in PyTorch, exported with torch.onnx.export, imported by `pdma model import`, then used for
certified decisions.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/pytorch_onnx.py [--out-dir DIR]

Labels come from pdma's exact solver on Watts-Strogatz disruption paths (N = 10). The network standardises its
input itself ((x - mean) / std: Sub and Div nodes in the ONNX graph) and ends in a Sigmoid.
"""
import argparse
import pathlib
import subprocess
import tempfile

import numpy as np
import torch

import pdma

ROOT = pathlib.Path(__file__).resolve().parents[2]
N, D = 10, 55


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", default=None, help="where the .onnx and .json files go (default: a temporary folder)")
    ap.add_argument("--pdma", default=str(ROOT / "build" / "cli" / "pdma"), help="the pdma command")
    a = ap.parse_args()
    out = pathlib.Path(a.out_dir or tempfile.mkdtemp())
    out.mkdir(parents=True, exist_ok=True)

    graphs = []
    for s in range(1, 61):
        graphs += pdma.topology.degrade(pdma.topology.watts_strogatz(N, 4, 0.3, seed=s, connected=True), seed=s)[0]
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    Y = np.zeros((len(graphs), N), dtype=np.float32)
    for i, g in enumerate(graphs):
        Y[i, [p - 1 for p in pdma.solve(g)["pinning"]]] = 1
    mean, std = X.mean(0), np.maximum(X.std(0), 1e-3)

    class Mlp(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.register_buffer("mean", torch.tensor(mean))
            self.register_buffer("std", torch.tensor(std))
            self.net = torch.nn.Sequential(torch.nn.Linear(D, 64), torch.nn.ReLU(), torch.nn.Linear(64, N),
                                           torch.nn.Sigmoid())

        def forward(self, x):
            return self.net((x - self.mean) / self.std)

    torch.manual_seed(0)
    model = Mlp()
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(300):
        opt.zero_grad()
        loss = torch.nn.functional.binary_cross_entropy(model(torch.tensor(X)), torch.tensor(Y))
        loss.backward()
        opt.step()
    print(f"trained on {len(X)} graphs, loss {float(loss):.4f}")
    model.eval()
    onnx_path, json_path = out / "torch-mlp.onnx", out / "torch-mlp.json"
    torch.onnx.export(model, torch.zeros(1, D), str(onnx_path), input_names=["laplacian"], output_names=["scores"],
                      dynamic_axes={"laplacian": {0: "batch"}, "scores": {0: "batch"}}, opset_version=13)
    print(subprocess.run([a.pdma, "model", "import", "--onnx", str(onnx_path), "--out", str(json_path)],
                         check=True, capture_output=True, text=True).stdout.strip())
    m = pdma.Model.load(json_path)
    with torch.no_grad():
        diff = np.abs(m.forward(X) - model(torch.tensor(X)).numpy()).max()
    print(f"pdma's scores vs PyTorch's: max |difference| {diff:.2e}")
    g = pdma.Graph.load(ROOT / "cases" / "comm" / "paper-ga.json")
    r = pdma.Decider(m).decide(g)
    print(f"paper graph G^a: pins {r['pinning']}, rate {r['rate']:.4f} 1/s, certified {r['certified']}; "
          f"exact: {pdma.solve(g)['pinning']}")


if __name__ == "__main__":
    main()
