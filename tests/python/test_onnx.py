"""ONNX, both ways: a PyTorch MLP exported with torch.onnx.export goes through `pdma model import` into pdma's
forward pass, `pdma evaluate` and `pdma simulate --policy dnn`; a pdma model exported with `pdma model export` is
evaluated in numpy from the ONNX graph."""
import json

import numpy as np
import onnx
import onnx.numpy_helper
import pytest
import torch

import pdma

N = 10
D = N * (N + 1) // 2


def training_set(count_paths=40, seed0=500):
    graphs = []
    for s in range(seed0, seed0 + count_paths):
        base = pdma.topology.watts_strogatz(N, 4, 0.3, seed=s, connected=True)
        graphs += pdma.topology.degrade(base, seed=s)[0]
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    Y = np.zeros((len(graphs), N), dtype=np.float32)
    for i, g in enumerate(graphs):
        Y[i, [p - 1 for p in pdma.solve(g)["pinning"]]] = 1.0
    return X, Y


def sample_inputs(count=1000):
    rng = np.random.default_rng(3)
    out = []
    for i in range(count):
        p = rng.uniform(0.2, 0.8)
        out.append(pdma.laplacian_vector(pdma.topology.erdos_renyi(N, p, seed=10_000 + i), dtype=np.float32))
    return np.stack(out)


class Mlp(torch.nn.Module):
    def __init__(self, mean, std, sigmoid=True, standardise=True):
        super().__init__()
        self.register_buffer("mean", torch.tensor(mean))
        self.register_buffer("std", torch.tensor(std))
        self.standardise = standardise
        self.net = torch.nn.Sequential(torch.nn.Linear(D, 48), torch.nn.ReLU(), torch.nn.Linear(48, 32),
                                       torch.nn.Tanh(), torch.nn.Linear(32, N))
        self.sigmoid = sigmoid

    def forward(self, x):
        if self.standardise:
            x = (x - self.mean) / self.std
        y = self.net(x)
        return torch.sigmoid(y) if self.sigmoid else y


def train(model, X, Y, steps=150):
    torch.manual_seed(0)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    xt, yt = torch.tensor(X), torch.tensor(Y)
    for _ in range(steps):
        opt.zero_grad()
        out = model(xt)
        p = out if model.sigmoid else torch.sigmoid(out)
        loss = torch.nn.functional.binary_cross_entropy(p, yt)
        loss.backward()
        opt.step()
    return float(loss)


@pytest.fixture(scope="module")
def data():
    X, Y = training_set()
    mean = X.mean(axis=0)
    std = np.maximum(X.std(axis=0), 1e-3).astype(np.float32)
    return X, Y, mean.astype(np.float32), std


def export(model, path):
    model.eval()
    torch.onnx.export(model, torch.zeros(1, D), str(path), input_names=["laplacian"], output_names=["scores"],
                      dynamic_axes={"laplacian": {0: "batch"}, "scores": {0: "batch"}}, opset_version=13)
    onnx.checker.check_model(onnx.load(str(path)))


@pytest.mark.parametrize("sigmoid", [True, False])
def test_pytorch_model_imports_with_equal_scores(tmp_path, cli, data, sigmoid):
    X, Y, mean, std = data
    torch.manual_seed(1)
    model = Mlp(mean, std, sigmoid=sigmoid)
    loss = train(model, X, Y)
    assert loss < 0.6  # it learned something
    path = tmp_path / "torch.onnx"
    export(model, path)
    out = tmp_path / "torch.json"
    summary = cli.text("model", "import", "--onnx", path, "--out", out)
    assert "standardisation in the graph" in summary
    assert ("sigmoid added" in summary) == (not sigmoid)
    m = pdma.Model.load(out)  # hash and pdma-computed test vectors verified
    assert m.n_agents == N and m.rho_star == 10.0
    doc = json.loads(out.read_text())
    assert doc["training"]["imported_from"]["producer"].startswith("pytorch")
    T = sample_inputs()
    with torch.no_grad():
        want = model(torch.tensor(T)).numpy()
    if not sigmoid:
        want = 1.0 / (1.0 + np.exp(-want.astype(np.float64)))
    got = m.forward(T)
    assert np.abs(got - want).max() <= 1e-5


def test_pytorch_model_with_normalization_file(tmp_path, cli, data):
    X, Y, mean, std = data
    torch.manual_seed(2)
    model = Mlp(mean, std, standardise=False)
    train(model, (X - mean) / std, Y)
    path = tmp_path / "plain.onnx"
    export(model, path)
    norm = tmp_path / "norm.json"
    norm.write_text(json.dumps({"mean": mean.tolist(), "std": std.tolist()}))
    out = tmp_path / "plain.json"
    cli.text("model", "import", "--onnx", path, "--out", out, "--normalization", norm)
    T = sample_inputs(200)
    with torch.no_grad():
        want = model(torch.tensor((T - mean) / std)).numpy()
    assert np.abs(pdma.Model.load(out).forward(T) - want).max() <= 1e-5
    # the standardisation in the graph and on the command line: refused
    export(Mlp(mean, std), tmp_path / "std.onnx")
    msg = cli.error("model", "import", "--onnx", tmp_path / "std.onnx", "--out", tmp_path / "x.json",
                    "--normalization", norm)
    assert "a standardisation was given too" in msg
    assert not (tmp_path / "x.json").exists()


def test_pytorch_model_in_evaluate_and_simulate(tmp_path, cli, data, src):
    X, Y, mean, std = data
    torch.manual_seed(3)
    model = Mlp(mean, std)
    train(model, X, Y, steps=300)
    export(model, tmp_path / "m.onnx")
    mj = tmp_path / "m.json"
    cli.text("model", "import", "--onnx", tmp_path / "m.onnx", "--out", mj)
    # a test set written with h5py (only the required arrays and attributes)
    import h5py
    Xt, Yt = training_set(count_paths=15, seed0=900)
    rates = [pdma.rate(pdma.graph_from_laplacian_vector(x.astype(np.float64)), [i + 1 for i in np.flatnonzero(y)])
             for x, y in zip(Xt, Yt)]
    with h5py.File(tmp_path / "test.h5", "w") as f:
        f["laplacian"] = Xt
        f["pinning"] = Yt.astype(np.uint8)
        f["rate"] = np.array([r["rate"] for r in rates])
        f["cardinality"] = Yt.sum(axis=1).astype(np.uint8)
        f.attrs["format"] = "pinning-dataset"
        f.attrs["format_version"] = np.int32(1)
        f.attrs["n_agents"] = np.int32(N)
        f.attrs["control_gain"], f.attrs["pinning_gain"], f.attrs["rho_star"] = 30.0, 1.0, 10.0
    ev = cli.json("evaluate", "--model", mj, "--data", tmp_path / "test.h5", "--json", "--latency-samples", 0)
    assert ev["n_agents"] == N and ev["certified"]["samples"] == len(Xt)
    assert ev["certified"]["feasible"] == 1.0  # certified decoding meets rho* on every graph
    run = tmp_path / "run.h5"
    cli.text("simulate", "--case", src / "cases" / "mg38.json", "--scenario", src / "cases" / "scenarios" / "case2.json",
             "--policy", "dnn", "--model", mj, "--out", run, "--quiet")
    summary = json.loads((tmp_path / "run.summary.json").read_text())
    assert summary["complete"]
    decisions = summary["decisions"]
    assert len(decisions) == 3  # t = 0 and the two link failures of Case 2
    for d in decisions:
        assert d["policy"] == "dnn" and d["feasible"] and d["rate"] >= 10.0


def numpy_run(model_proto, X):
    """Evaluates the exported graph node by node in float64 (Sub, Div, Gemm, Relu, Tanh, Sigmoid)."""
    env = {t.name: onnx.numpy_helper.to_array(t).astype(np.float64) for t in model_proto.graph.initializer}
    env[model_proto.graph.input[0].name] = X.astype(np.float64)
    for nd in model_proto.graph.node:
        a = [env[i] for i in nd.input]
        attrs = {x.name: onnx.helper.get_attribute_value(x) for x in nd.attribute}
        if nd.op_type == "Sub":
            y = a[0] - a[1]
        elif nd.op_type == "Div":
            y = a[0] / a[1]
        elif nd.op_type == "Gemm":
            w = a[1].T if attrs.get("transB", 0) else a[1]
            y = a[0] @ w + a[2]
        elif nd.op_type == "Relu":
            y = np.maximum(a[0], 0)
        elif nd.op_type == "Tanh":
            y = np.tanh(a[0])
        elif nd.op_type == "Sigmoid":
            y = 1 / (1 + np.exp(-a[0]))
        else:
            raise AssertionError(nd.op_type)
        env[nd.output[0]] = y
    return env[model_proto.graph.output[0].name]


def test_pdma_model_exports_to_onnx(tmp_path, cli, model_path):
    path = tmp_path / "n10.onnx"
    cli.text("model", "export", "--model", model_path, "--onnx", path)
    proto = onnx.load(str(path))
    onnx.checker.check_model(proto, full_check=True)
    meta = {p.key: p.value for p in proto.metadata_props}
    assert meta["pdma.sha256"] == json.load(open(model_path))["sha256"]
    assert float(meta["pdma.rho_star"]) == 10.0
    T = sample_inputs()
    got = numpy_run(proto, T)
    # The graph is the model file exactly: a float64 evaluation of the file's values read as float32 (as pdma reads
    # them) agrees to float64 rounding.
    doc = json.load(open(model_path))
    f32 = lambda v: np.array(v, dtype=np.float32).astype(np.float64)  # noqa: E731
    h = (T.astype(np.float64) - f32(doc["normalization"]["mean"])) / f32(doc["normalization"]["std"])
    for layer in doc["layers"]:
        h = h @ f32(layer["weight"]).reshape(layer["out"], layer["in"]).T + f32(layer["bias"])
        h = np.maximum(h, 0) if layer["activation"] == "relu" else 1 / (1 + np.exp(-h))
    assert np.abs(got - h).max() <= 1e-12
    # pdma's own float32 forward pass (accumulating 128-wide layers in float32) is within 1.4e-6 of that exact
    # evaluation on these inputs; 2e-6 bounds it.
    want = pdma.Model.load(model_path).forward(T)
    assert got.shape == want.shape == (1000, N)
    assert np.abs(got - want).max() <= 2e-6
    # and back: the same model, the same scores
    back = tmp_path / "back.json"
    cli.text("model", "import", "--onnx", path, "--out", back)
    np.testing.assert_array_equal(pdma.Model.load(back).forward(T), want)


def test_unsupported_pytorch_model_is_refused(tmp_path, cli, data):
    X, Y, mean, std = data

    class Soft(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.lin = torch.nn.Linear(D, N)

        def forward(self, x):
            return torch.softmax(self.lin(x), dim=1)

    path = tmp_path / "soft.onnx"
    torch.onnx.export(Soft(), torch.zeros(1, D), str(path), opset_version=13)
    msg = cli.error("model", "import", "--onnx", path, "--out", tmp_path / "soft.json")
    assert "(Softmax): unsupported operator" in msg and str(path) in msg
    assert not (tmp_path / "soft.json").exists()


@pytest.mark.parametrize("args,part", [
    (["--control-gain", "30"], "go together"),
    (["--control-gain", "0", "--pinning-gain", "1", "--rho-star", "10"], "control_gain"),
    (["--test-vectors", "0"], "--test-vectors"),
])
def test_import_option_errors(tmp_path, cli, model_path, args, part):
    path = tmp_path / "n10.onnx"
    cli.text("model", "export", "--model", model_path, "--onnx", path)
    assert part in cli.error("model", "import", "--onnx", path, "--out", tmp_path / "o.json", *args)
