#!/usr/bin/env python3
"""Writes the small model-file fixtures of tests/infer (N = 3) in pdma's model format v1, with nothing but the
Python standard library: it is also the reference for writing a model trained elsewhere (PyTorch, Keras).

    python3 tests/data/infer/make_fixtures.py      # rewrites valid.json here and the malformed models in tests/data/bad/model/

The hash is SHA-256 of the document without "sha256", dumped with sorted keys, no whitespace and UTF-8 strings.
"""
import copy
import hashlib
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def model_hash(doc):
    body = {k: v for k, v in doc.items() if k != "sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def forward(doc, x):
    norm = doc["normalization"]
    h = [(xi - m) / s for xi, m, s in zip(x, norm["mean"], norm["std"])]
    for layer in doc["layers"]:
        z = [sum(w * v for w, v in zip(row, h)) + b for row, b in zip(layer["weight"], layer["bias"])]
        if layer["activation"] == "relu":
            h = [max(0.0, v) for v in z]
        elif layer["activation"] == "sigmoid":
            h = [1.0 / (1.0 + math.exp(-v)) for v in z]
        else:
            raise ValueError(layer["activation"])
    return h


def base_model():
    # N = 3 agents; input: the upper triangle of L, row-major: (1,1),(1,2),(1,3),(2,2),(2,3),(3,3).
    doc = {
        "format": "pinning-mlp",
        "format_version": 1,
        "n_agents": 3,
        "input": "laplacian_upper_rowmajor",
        "input_size": 6,
        "normalization": {"mean": [1.0, -0.5, -0.5, 1.0, -0.5, 1.0], "std": [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]},
        "layers": [
            {"type": "dense", "in": 6, "out": 4, "activation": "relu",
             "weight": [[0.5, -0.25, 0.125, 0.0, 0.75, -0.5],
                        [-0.375, 0.25, 0.5, -0.125, 0.0, 0.25],
                        [0.0, 0.5, -0.5, 0.25, 0.125, 0.375],
                        [0.25, 0.0, 0.25, -0.75, 0.5, -0.125]],
             "bias": [0.1, -0.2, 0.05, 0.0]},
            {"type": "dense", "in": 4, "out": 3, "activation": "sigmoid",
             "weight": [[1.5, -0.5, 0.25, 0.75], [-1.0, 0.5, 1.25, 0.0], [0.25, 1.0, -0.75, 0.5]],
             "bias": [-0.25, 0.5, 0.0]},
        ],
        "decision": {"control_gain": 30, "pinning_gain": 1, "rho_star": 10},
        "training": {"note": "hand-written fixture (tests/data/infer/make_fixtures.py)"},
    }
    inputs = [[2, -1, -1, 2, -1, 2],    # triangle
              [1, -1, 0, 2, -1, 1],     # path 1-2-3
              [0, 0, 0, 1, -1, 1]]      # link 2-3, agent 1 isolated
    doc["test_vectors"] = [{"input": [float(v) for v in x], "output": forward(doc, x)} for x in inputs]
    return doc


BAD = os.path.join(HERE, "..", "bad", "model")  # the malformed-input corpus (tests/data/bad/, manifest.json)


def write(name, doc, rehash=True, allow_nan=False):
    doc = copy.deepcopy(doc)
    if rehash:
        doc["sha256"] = model_hash(doc)
    with open(os.path.join(HERE if name == "valid.json" else BAD, name), "w", encoding="utf-8") as f:
        json.dump(doc, f, allow_nan=allow_nan)
        f.write("\n")


def main():
    good = base_model()
    write("valid.json", good)

    d = copy.deepcopy(good); del d["normalization"]
    write("missing_key.json", d)

    d = copy.deepcopy(good); d["layers"][0]["weight"][2] = d["layers"][0]["weight"][2][:5]
    write("wrong_shape.json", d)

    d = copy.deepcopy(good); d["layers"][1]["in"] = 5
    write("wrong_layer_in.json", d)

    d = copy.deepcopy(good); d["layers"][0]["weight"][1][3] = float("nan")
    write("nan_weight.json", d, rehash=False, allow_nan=True)

    d = copy.deepcopy(good); d["layers"][1]["bias"][1] = 1e39
    write("huge_weight.json", d)

    d = copy.deepcopy(good); d["sha256"] = model_hash(good); d["layers"][1]["bias"][2] = 0.001
    write("bad_hash.json", d, rehash=False)

    d = copy.deepcopy(good); d["test_vectors"][1]["output"][2] += 1e-3
    write("failing_test_vectors.json", d)

    d = copy.deepcopy(good); d["n_agents"] = 4
    write("wrong_n.json", d)

    d = copy.deepcopy(good); d["format"] = "keras-sequential"
    write("foreign_format.json", d)

    d = copy.deepcopy(good); d["extra"] = 1
    write("unknown_top_level_key.json", d)


if __name__ == "__main__":
    main()
