"""A labelled set written with h5py carrying only the required arrays and attributes (docs/formats.md) is read by
`pdma dataset info/check`, `pdma evaluate` and `pdma train`; absent provenance is reported as unknown."""
import json

import h5py
import numpy as np
import pytest

import pdma


def write_minimal(path, count=120, n=10, drop=()):
    graphs = []
    for s in range(1, count + 1):
        graphs.append(pdma.topology.watts_strogatz(n, 4, 0.3, seed=s, connected=True))
    labels = [pdma.solve(g) for g in graphs]
    with h5py.File(path, "w") as f:
        f["laplacian"] = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
        f["pinning"] = np.array([[int(i + 1 in r["pinning"]) for i in range(n)] for r in labels], dtype=np.uint8)
        f["rate"] = np.array([r["rate"] for r in labels], dtype=np.float64)
        f["cardinality"] = np.array([r["cardinality"] for r in labels], dtype=np.uint8)
        attrs = {"format": "pinning-dataset", "format_version": np.int32(1), "n_agents": np.int32(n),
                 "control_gain": 30.0, "pinning_gain": 1.0, "rho_star": 10.0}
        for k, v in attrs.items():
            if k not in drop:
                f.attrs[k] = v
    return graphs, labels


def test_minimal_file_info(tmp_path, cli):
    p = tmp_path / "mine.h5"
    _, labels = write_minimal(p)
    info = cli.json("dataset", "info", p, "--json")
    assert info["samples"] == 120
    a = info["attributes"]
    assert a["n_agents"] == 10 and a["rho_star"] == 10.0
    for k in ("topology_model", "n_topologies", "seed", "labeler", "complete", "config", "created_utc"):
        assert a[k] is None and k in info["unknown"], k
    assert info["optimal"] is None and info["topologies"] is None
    assert "dataset 'optimal'" in info["unknown"]
    assert info["feasible"] == sum(r["feasible"] for r in labels)
    text = cli.text("dataset", "info", p)
    assert "topology          unknown" in text and "seed              unknown" in text


def test_minimal_file_check_rederives_labels(tmp_path, cli):
    p = tmp_path / "mine.h5"
    write_minimal(p)
    rep = cli.json("dataset", "check", p, "--sample", 40, "--json")
    assert rep["ok"] and rep["bad_rows"] == 0 and rep["relabelled"] == 40 and rep["label_mismatches"] == 0


def test_minimal_file_check_finds_a_wrong_label(tmp_path, cli):
    p = tmp_path / "mine.h5"
    write_minimal(p, count=30)
    with h5py.File(p, "r+") as f:
        r = f["rate"][()]
        r[:] *= 1.5
        f["rate"][...] = r
    res = cli.run("dataset", "check", p, "--sample", 30, "--json")
    assert res.returncode == 1
    assert json.loads(res.stdout)["rate_mismatches"] == 30


def test_minimal_file_evaluate(tmp_path, cli, model_path):
    p = tmp_path / "mine.h5"
    _, labels = write_minimal(p)
    out = cli.json("evaluate", "--model", model_path, "--data", p, "--json", "--latency-samples", 0)
    assert out["certified"]["samples"] == 120 and out["certified"]["feasible"] == 1.0
    assert out["raw"]["samples"] == 120
    # the certified decisions are feasible: pdma evaluate's own figure, checked against the Python decider
    d = pdma.Decider(pdma.Model.load(model_path))
    with h5py.File(p, "r") as f:
        X = f["laplacian"][()]
    batch = d.decide_batch(X)
    assert batch["feasible"].all()


def test_minimal_file_train(tmp_path, cli):
    p = tmp_path / "mine.h5"
    write_minimal(p, count=200)
    cfg = tmp_path / "trainer.json"
    cfg.write_text(json.dumps({"hidden": [16], "epochs": 2, "batch_size": 32, "test_vectors": 2,
                               "split": {"validation": 0.2, "test": 0.1}}))
    m = tmp_path / "m.json"
    cli.text("train", "--data", p, "--config", cfg, "--out", m, "--quiet", "--threads", 1)
    model = pdma.Model.load(m)
    assert model.n_agents == 10 and model.rho_star == 10.0


@pytest.mark.parametrize("attr", ["format", "format_version", "n_agents", "control_gain", "pinning_gain", "rho_star"])
def test_required_attribute_missing(tmp_path, cli, attr):
    p = tmp_path / "mine.h5"
    write_minimal(p, count=5, drop=(attr,))
    msg = cli.error("dataset", "info", p)
    assert attr in msg and str(p) in msg


def test_required_dataset_missing(tmp_path, cli):
    p = tmp_path / "mine.h5"
    write_minimal(p, count=5)
    with h5py.File(p, "r+") as f:
        del f["cardinality"]
    assert cli.error("dataset", "info", p) == f"{p}: missing dataset 'cardinality'"
