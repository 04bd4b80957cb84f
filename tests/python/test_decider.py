"""pdma.Model and pdma.Decider: equal to `pdma decide --model --json`, decide_batch row by row equal to decide, the
forward pass equal to a numpy evaluation of the model file, and strict array checks."""
import json
import threading

import numpy as np
import pytest

import pdma


def without_time(d):
    return {k: v for k, v in d.items() if k != "elapsed_us"}


@pytest.fixture(scope="module")
def model(model_path):
    return pdma.Model.load(model_path)


def numpy_forward(path, X):
    """act(W x + b) layer by layer on (x - mean) / std, in float64, from the model file's JSON."""
    doc = json.load(open(path))
    h = (X.astype(np.float64) - np.array(doc["normalization"]["mean"])) / np.array(doc["normalization"]["std"])
    for layer in doc["layers"]:
        W = np.array(layer["weight"], dtype=np.float64).reshape(layer["out"], layer["in"])
        h = h @ W.T + np.array(layer["bias"])
        act = layer["activation"]
        h = {"relu": lambda z: np.maximum(z, 0), "sigmoid": lambda z: 1 / (1 + np.exp(-z)),
             "tanh": np.tanh, "linear": lambda z: z}[act](h)
    return h


def sample_graphs(count, n=10, seed0=100):
    out = []
    for s in range(seed0, seed0 + count):
        base = pdma.topology.watts_strogatz(n, 4, 0.3, seed=s, connected=True)
        graphs, _ = pdma.topology.degrade(base, seed=s)
        out += graphs
    return out


def test_model_properties(model, model_path):
    assert model.n_agents == 10 and model.input_size == 55
    assert (model.control_gain, model.pinning_gain, model.rho_star) == (30.0, 1.0, 10.0)
    assert model.threshold == 0.5
    assert model.path == str(model_path)
    doc = json.loads(model.to_json())
    assert doc["sha256"] == json.load(open(model_path))["sha256"]


def test_forward_equals_numpy(model, model_path):
    graphs = sample_graphs(40)
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    got = model.forward(X)
    assert got.shape == (len(graphs), 10) and got.dtype == np.float32
    np.testing.assert_allclose(got, numpy_forward(model_path, X), atol=1e-5, rtol=0)


def test_decide_equals_cli(tmp_path, model, model_path, cli):
    d = pdma.Decider(model)
    for i, g in enumerate(sample_graphs(3)[::3]):
        p = tmp_path / f"g{i}.json"
        g.save(p)
        want = cli.json("decide", "--graph", p, "--model", model_path, "--json")
        got = d.decide(g)
        assert set(got) == set(want)
        assert without_time(got) == without_time(want)


def test_decide_certified_against_exact(model):
    d = pdma.Decider(model)
    for g in sample_graphs(5):
        r = d.decide(g)
        ex = pdma.solve(g)
        assert r["feasible"] and r["certified"]
        assert r["rate"] >= 10.0 * (1 - 1e-9)
        assert r["cardinality"] >= ex["cardinality"]
        assert r["lambda_min"] == pytest.approx(pdma.rate(g, r["pinning"])["lambda_min"], rel=1e-6)


def test_exchange_and_swaps_at_n30(src):
    # Past 16 agents the exchange search and the rate swaps never add pins (and remove some), and every decision
    # stays certified: its lambda_min re-computed by pdma.rate (an independent eigen-solve) meets rho*.
    m30 = pdma.Model.load(str(src / "models" / "n30-ws-k4.json"))
    plain = pdma.Decider(m30, search_budget=0, rate_candidates=0, exchange_pairs=0, rate_swaps=0)
    full = pdma.Decider(m30, search_budget=0, rate_candidates=0)
    fewer = 0
    for g in sample_graphs(3, n=30, seed0=300):
        a, b = plain.decide(g), full.decide(g)
        assert b["certified"] and b["cardinality"] <= a["cardinality"]
        lam = pdma.rate(g, b["pinning"])["lambda_min"]
        assert b["lambda_min"] == pytest.approx(lam, rel=1e-6) and 30.0 * lam >= 10.0 * (1 - 1e-9)
        fewer += b["cardinality"] < a["cardinality"]
    assert fewer >= 1


def test_decide_batch_row_by_row(model):
    graphs = sample_graphs(30)
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    d = pdma.Decider(model, max_batch=64)
    out = d.decide_batch(X)
    assert out["pins"].shape == (len(graphs), 10) and out["pins"].dtype == np.uint8
    assert out["lambda_min"].dtype == np.float64 and out["rate"].dtype == np.float64
    assert out["feasible"].dtype == np.bool_
    single = pdma.Decider(model)
    for i, g in enumerate(graphs):
        r = single.decide(g)
        mask = np.zeros(10, dtype=np.uint8)
        mask[[p - 1 for p in r["pinning"]]] = 1
        np.testing.assert_array_equal(out["pins"][i], mask)
        assert out["rate"][i] == r["rate"]
        assert out["lambda_min"][i] == r["lambda_min"]
        assert bool(out["feasible"][i]) == r["feasible"]


def test_decide_batch_from_threads(model):
    graphs = sample_graphs(20)
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    d = pdma.Decider(model)
    want = d.decide_batch(X)
    results = [None] * 4

    def work(k):
        results[k] = d.decide_batch(X)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r["pins"], want["pins"])
        np.testing.assert_array_equal(r["rate"], want["rate"])


def test_decide_batch_empty(model):
    out = pdma.Decider(model).decide_batch(np.zeros((0, 55), dtype=np.float32))
    assert out["pins"].shape == (0, 10)


@pytest.mark.parametrize("make,msg", [
    (lambda X: X.astype(np.float64), "X: dtype float64, expected float32"),
    (lambda X: X.astype(np.int32), "X: dtype int32, expected float32"),
    (lambda X: X[0], "X: 1 dimensions, expected 2"),
    (lambda X: X[:, :54].copy(), "X: shape (4, 54), expected (B, 55) for N = 10"),
    (lambda X: np.asfortranarray(X), "X: not C-contiguous"),
    (lambda X: np.repeat(X, 2, axis=0)[::2], "X: not C-contiguous"),
    (lambda X: X.reshape(4, 55, 1), "X: 3 dimensions, expected 2"),
])
def test_decide_batch_array_checks(model, make, msg):
    graphs = sample_graphs(1)[:4]
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    d = pdma.Decider(model)
    with pytest.raises(pdma.InputError) as e:
        d.decide_batch(make(X))
    assert msg in str(e.value)
    with pytest.raises(pdma.InputError) as e:
        model.forward(make(X))
    assert msg in str(e.value)


def test_decide_batch_refuses_a_non_laplacian_row(model):
    graphs = sample_graphs(1)[:4]
    X = np.stack([pdma.laplacian_vector(g, dtype=np.float32) for g in graphs])
    X[2, 3] = 0.5
    with pytest.raises(pdma.InputError):
        pdma.Decider(model).decide_batch(X)


def test_decide_wrong_n(model):
    with pytest.raises(pdma.InputError):
        pdma.Decider(model).decide(pdma.topology.watts_strogatz(12, 4, 0.3, seed=1))


@pytest.mark.parametrize("kwargs,msg", [
    ({"decoding": "greedy"}, "decoding = 'greedy': expected certified, raw or guided_exact"),
    ({"threshold": 1.5}, "threshold = 1.500000: expected a value in (0, 1)"),
    ({"search_budget": -1}, "search_budget: expected >= 0 or None"),
    ({"rate_candidates": -3}, "rate_candidates: expected >= 0 or None"),
    ({"exchange_pairs": -1}, "exchange_pairs: expected >= 0"),
    ({"rate_swaps": -1}, "rate_swaps: expected >= 0"),
    ({"swap_min_gain": 1.0}, "swap_min_gain: expected a value in [0, 1)"),
    ({"max_batch": 0}, "max_batch: expected >= 1"),
])
def test_decider_option_errors(model, kwargs, msg):
    with pytest.raises(pdma.InputError) as e:
        pdma.Decider(model, **kwargs)
    assert str(e.value) == msg


def test_other_decodings(model):
    g = sample_graphs(1)[3]
    raw = pdma.Decider(model, decoding="raw").decide(g)
    ex = pdma.Decider(model, decoding="guided_exact").decide(g)
    opt = pdma.solve(g)
    assert ex["pinning"] == opt["pinning"]
    assert raw["decoding"] == "raw"
    assert raw["pinning"] == [i + 1 for i, s in enumerate(raw["scores"]) if s >= 0.5]


def test_model_load_errors(src, tmp_path):
    with pytest.raises(pdma.InputError):
        pdma.Model.load(tmp_path / "missing.json")
    with pytest.raises(pdma.InputError, match="hash mismatch"):
        pdma.Model.load(src / "tests" / "data" / "bad" / "model" / "hash_mismatch.json")
    m = pdma.Model.load(src / "tests" / "data" / "bad" / "model" / "hash_mismatch.json", verify_hash=False)
    assert m.n_agents >= 1


def test_cli_decide_model_compare(cli, model_path, src):
    g = src / "cases" / "comm" / "paper-ga.json"
    out = cli.json("decide", "--graph", g, "--model", model_path, "--compare", "--json")
    assert out["exact"] == {**cli.json("decide", "--graph", g, "--json"), "elapsed_us": out["exact"]["elapsed_us"]}
    assert out["solver"] == "dnn" and out["certified"] and out["feasible"]
    assert out["cardinality"] >= out["exact"]["cardinality"]
    text = cli.text("decide", "--graph", g, "--model", model_path, "--compare")
    assert "solver:       dnn" in text and "dnn / exact:" in text


def test_cli_decide_model_decoder_options(cli, src, tmp_path):
    # `pdma decide --model` with the decoder's searches set decides as pdma.Decider with the same settings; without
    # them, as the defaults (past 16 agents: no rank-window searches).
    m30_path = src / "models" / "n30-ws-k4.json"
    m30 = pdma.Model.load(str(m30_path))
    settings = [({}, []),
                ({"search_budget": 128, "rate_candidates": 12},
                 ["--search-budget", 128, "--rate-candidates", 12]),
                ({"rate_swaps": 0}, ["--rate-swaps", 0]),
                ({"swap_min_gain": 0.0}, ["--swap-min-gain", 0.0]),
                ({"exchange_pairs": 0, "rate_swaps": 0}, ["--exchange-pairs", 0, "--rate-swaps", 0])]
    distinct = 0
    for i, g in enumerate(sample_graphs(1, n=30, seed0=310)[:3]):
        p = tmp_path / f"g{i}.json"
        g.save(p)
        rates = set()
        for kwargs, flags in settings:
            want = pdma.Decider(m30, **kwargs).decide(g)
            got = cli.json("decide", "--graph", p, "--model", m30_path, "--json", *flags)
            assert got["pinning"] == want["pinning"] and got["rate"] == pytest.approx(want["rate"], rel=1e-12)
            rates.add(round(want["rate"], 9))
        distinct += len(rates) > 1
    assert distinct >= 1  # the settings matter on these graphs: options the command ignored would fail above
    assert "need --model" in cli.error("decide", "--graph", tmp_path / "g0.json", "--rate-swaps", 2)


def test_cli_decide_model_errors(cli, model_path, src):
    g = src / "cases" / "comm" / "paper-ga.json"
    assert "the gains given on the command line differ" in cli.error("decide", "--graph", g, "--model", model_path,
                                                                     "--rho-star", 12)
    # the model's own gains, given explicitly, are fine
    assert cli.json("decide", "--graph", g, "--model", model_path, "--rho-star", 10, "--json")["feasible"]
    assert "--compare needs --model" in cli.error("decide", "--graph", g, "--compare")
    assert "excludes" in cli.error("decide", "--graph", g, "--model", model_path, "--set", "1,2").lower()
    small = src / "tests" / "data" / "infer" / "valid.json"
    assert "10 agents; the model" in cli.error("decide", "--graph", g, "--model", small)
    assert "hash mismatch" in cli.error("decide", "--graph", g, "--model",
                                        src / "tests" / "data" / "bad" / "model" / "hash_mismatch.json")
