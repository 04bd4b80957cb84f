"""pdma.solve and pdma.rate against the CLI (same inputs, same answers) and against a numpy brute force."""
import itertools

import numpy as np
import pytest

import pdma

SOLVER_KEYS = {"pinning", "cardinality", "lambda_min", "rate", "feasible", "optimal", "solver", "elapsed_us"}
# The exact solver also reports its proven bounds (k* >= cardinality_lower_bound, lambda_min <= lambda_upper_bound).
EXACT_KEYS = SOLVER_KEYS | {"cardinality_lower_bound", "lambda_upper_bound", "stopped"}


def without_time(d):
    return {k: v for k, v in d.items() if k != "elapsed_us"}


def graphs(tmp_path, src):
    out = [src / "cases" / "comm" / f"paper-g{c}.json" for c in "abc"]
    for i, g in enumerate([pdma.topology.watts_strogatz(10, 4, 0.3, seed=s) for s in (1, 2, 3)] +
                          [pdma.topology.erdos_renyi(12, 0.35, seed=5), pdma.topology.barabasi_albert(11, 2, seed=9)]):
        p = tmp_path / f"g{i}.json"
        g.save(p)
        out.append(p)
    return out


@pytest.mark.parametrize("solver", ["exact", "greedy", "degree", "ga"])
def test_solve_equals_cli(tmp_path, src, cli, solver):
    for path in graphs(tmp_path, src):
        want = cli.json("decide", "--graph", path, "--solver", solver, "--seed", 3, "--json")
        got = pdma.solve(pdma.Graph.load(path), solver=solver, seed=3)
        assert set(got) == (EXACT_KEYS if solver == "exact" else SOLVER_KEYS) == set(want)
        assert without_time(got) == without_time(want), path
        if solver == "exact":
            assert got["stopped"] is False and got["optimal"] is True
            assert got["cardinality_lower_bound"] <= got["cardinality"]
            assert got["lambda_upper_bound"] >= got["lambda_min"]
        assert got["elapsed_us"] >= 0


def test_solve_accepts_paths_and_networkx(src):
    path = src / "cases" / "comm" / "paper-ga.json"
    g = pdma.Graph.load(path)
    assert without_time(pdma.solve(path)) == without_time(pdma.solve(g))
    assert without_time(pdma.solve(str(path))) == without_time(pdma.solve(g.to_networkx()))
    with pytest.raises(pdma.InputError, match="expected a pdma.Graph"):
        pdma.solve(42)


@pytest.mark.parametrize("gains", [(30, 1, 10), (20, 2, 8), (45, 0.5, 12)])
def test_gains_equal_cli(src, cli, gains):
    gc, c, rho = gains
    path = src / "cases" / "comm" / "paper-gb.json"
    want = cli.json("decide", "--graph", path, "--control-gain", gc, "--pinning-gain", c, "--rho-star", rho, "--json")
    got = pdma.solve(path, control_gain=gc, pinning_gain=c, rho_star=rho)
    assert without_time(got) == without_time(want)


def brute_force(g, gc, c, rho):
    """(33)-(34) by enumerating every set, numpy's eigvalsh: fewest pins with Gc*lambda_min >= rho*, then fastest."""
    L = g.laplacian()
    n = g.n_agents
    for k in range(1, n + 1):
        best = None
        for s in itertools.combinations(range(n), k):
            M = L.copy()
            M[list(s), list(s)] += c
            lam = np.linalg.eigvalsh(M)[0]
            if gc * lam >= rho * (1 - 1e-12) and (best is None or lam > best[1] * (1 + 1e-12)):
                best = (s, lam)
        if best:
            return [i + 1 for i in best[0]], best[1]
    return None, None


@pytest.mark.parametrize("seed", range(4))
def test_exact_equals_numpy_brute_force(seed):
    g = pdma.topology.watts_strogatz(9, 4, 0.3, seed=seed)
    r = pdma.solve(g)
    pins, lam = brute_force(g, 30.0, 1.0, 10.0)
    assert r["feasible"] and r["optimal"]
    assert r["cardinality"] == len(pins)
    assert r["lambda_min"] == pytest.approx(lam, rel=1e-9)
    # the set's lambda_min is what numpy says it is
    M = g.laplacian()
    idx = [p - 1 for p in r["pinning"]]
    M[idx, idx] += 1.0
    assert r["lambda_min"] == pytest.approx(np.linalg.eigvalsh(M)[0], rel=1e-9)
    assert r["rate"] == pytest.approx(30.0 * r["lambda_min"], rel=1e-12)


def test_rate_equals_cli_set(src, cli):
    path = src / "cases" / "comm" / "paper-ga.json"
    for pins in ([1, 2, 6, 9], [3], [10, 1, 5], list(range(1, 11))):
        want = cli.json("decide", "--graph", path, "--set", ",".join(map(str, pins)), "--json")
        got = pdma.rate(path, pins)
        assert without_time(got) == without_time(want)
        assert got["solver"] == "given" and got["optimal"] is False


@pytest.mark.parametrize("kwargs,msg", [
    ({"solver": "simplex"}, "simplex"),
    ({"control_gain": 0}, "control_gain = 0.000000: expected a finite value > 0"),
    ({"pinning_gain": -1}, "pinning_gain = -1.000000: expected a finite value > 0"),
    ({"rho_star": float("nan")}, "rho_star = nan: expected a finite value > 0"),
    ({"rho_star": float("inf")}, "rho_star = inf: expected a finite value > 0"),
    ({"time_limit": -1}, "time_limit = -1.000000: expected seconds >= 0"),
    ({"time_limit": float("nan")}, "time_limit = nan: expected seconds >= 0"),
    ({"node_limit": -3}, "node_limit = -3: expected search nodes >= 0"),
    ({"solver": "ga", "node_limit": 100}, "node_limit budgets the exact solver; solver is 'ga'"),
    ({"solver": "degree", "time_limit": 1.0}, "time_limit budgets the exact solver; solver is 'degree'"),
])
def test_solve_errors(src, kwargs, msg):
    with pytest.raises(pdma.InputError) as e:
        pdma.solve(src / "cases" / "comm" / "paper-ga.json", **kwargs)
    assert msg in str(e.value)


def test_solver_name_error_is_the_clis(src, cli):
    path = src / "cases" / "comm" / "paper-ga.json"
    with pytest.raises(pdma.InputError) as e:
        pdma.solve(path, solver="simplex")
    assert str(e.value) == cli.error("decide", "--graph", path, "--solver", "simplex")


def test_exact_solves_beyond_24_agents_as_the_cli(tmp_path, cli):
    g = pdma.topology.watts_strogatz(25, 4, 0.3, seed=1)
    path = tmp_path / "g25.json"
    g.save(path)
    got = pdma.solve(g)
    assert got["optimal"] and not got["stopped"]
    assert without_time(got) == without_time(cli.json("decide", "--graph", path, "--json"))


@pytest.mark.parametrize("pins,msg", [
    ([0], "pins: agent 0 out of range 1..10"),
    ([11], "pins: agent 11 out of range 1..10"),
    ([2, 2], "pins: agent 2 listed twice"),
])
def test_rate_errors(src, pins, msg):
    with pytest.raises(pdma.InputError) as e:
        pdma.rate(src / "cases" / "comm" / "paper-ga.json", pins)
    assert str(e.value) == msg


def budgeted_on_a_path_graph(n, seed, tmp_path, cli):
    """The middle graph of a WS(n, 4, 0.2) disruption path and its answer under 20,000 search nodes, checked to be
    deterministic and the CLI's."""
    seq, _ = pdma.topology.degrade(pdma.topology.watts_strogatz(n, 4, 0.2, seed=seed, connected=True), seed=seed)
    g = seq[len(seq) // 2]
    path = tmp_path / f"g{n}.json"
    g.save(path)
    got = pdma.solve(g, node_limit=20000)
    assert got["stopped"] is True and got["optimal"] is False
    assert without_time(got) == without_time(pdma.solve(g, node_limit=20000))
    assert without_time(got) == without_time(cli.json("decide", "--graph", path, "--json", "--node-limit", 20000))
    return g, got


def test_node_limit_gives_the_clis_budgeted_answer_with_sound_bounds(tmp_path, cli):
    # N = 40: bounds that hold the proven optimum.
    g, got = budgeted_on_a_path_graph(40, 4, tmp_path, cli)
    opt = pdma.solve(g)
    assert opt["optimal"] is True
    assert got["cardinality_lower_bound"] <= opt["cardinality"] <= got["cardinality"]
    assert got["feasible"] and got["lambda_min"] >= 10.0 / 30.0
    if got["cardinality"] == opt["cardinality"]:
        assert got["lambda_min"] <= opt["lambda_min"] * (1 + 1e-12) <= got["lambda_upper_bound"] * (1 + 1e-12)


def test_exact_takes_128_agents_under_a_node_limit(tmp_path, cli):
    # N = 100: feasible by numpy's eigvalsh, inside its own bounds; N = 129 is refused.
    g, got = budgeted_on_a_path_graph(100, 6, tmp_path, cli)
    M = g.laplacian()
    for a in got["pinning"]:
        M[a - 1, a - 1] += 1.0
    lam = np.linalg.eigvalsh(M)[0]
    assert lam == pytest.approx(got["lambda_min"], rel=1e-10) and lam >= 10.0 / 30.0
    assert got["cardinality_lower_bound"] <= got["cardinality"] == len(got["pinning"])
    assert got["lambda_upper_bound"] >= got["lambda_min"]
    with pytest.raises(pdma.InputError) as e:
        pdma.solve(pdma.Graph(129, [(1, 2)]))
    assert "N = 129 exceeds max_agents = 128" in str(e.value)
