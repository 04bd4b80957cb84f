"""pdma.topology: the same seeds and settings give the same graphs as `pdma topology`."""
import pytest

import pdma


@pytest.mark.parametrize("seed", [1, 2, 17, 2**40])
def test_generators_equal_cli(cli, seed):
    cases = [
        (pdma.topology.watts_strogatz(10, 4, 0.3, seed=seed), ["ws", "--n", 10, "--k", 4, "--p", 0.3]),
        (pdma.topology.watts_strogatz(20, 6, 0.5, seed=seed, connected=True),
         ["ws", "--n", 20, "--k", 6, "--p", 0.5, "--connected"]),
        (pdma.topology.erdos_renyi(14, 0.25, seed=seed), ["er", "--n", 14, "--p", 0.25]),
        (pdma.topology.barabasi_albert(16, 3, seed=seed), ["ba", "--n", 16, "--m", 3]),
    ]
    for g, args in cases:
        assert g.to_json() == cli.text("topology", *args, "--seed", seed).strip(), args


@pytest.mark.parametrize("include", [False, True])
def test_degrade_equals_cli(tmp_path, cli, include):
    base = pdma.topology.watts_strogatz(10, 4, 0.3, seed=4)
    p = tmp_path / "base.json"
    base.save(p)
    args = ["topology", "degrade", "--graph", p, "--seed", 6] + (["--include-disconnected"] if include else [])
    want = cli.json(*args)
    graphs, failed = pdma.topology.degrade(base, seed=6, include_disconnected=include)
    assert [list(f) for f in failed] == want["failed_links"]
    assert [g.to_json() for g in graphs] == [pdma.Graph.from_json(__import__("json").dumps(w)).to_json()
                                             for w in want["graphs"]]
    assert graphs[0] == base
    for a, b, f in zip(graphs, graphs[1:], failed):
        assert a.n_edges == b.n_edges + 1 and a.has_edge(*f) and not b.has_edge(*f)
    assert all(g.is_connected() for g in graphs[:-1])
    assert graphs[-1].is_connected() != include


def test_same_seed_same_graph_other_seed_other_graph():
    a = pdma.topology.watts_strogatz(30, 4, 0.3, seed=5)
    assert a == pdma.topology.watts_strogatz(30, 4, 0.3, seed=5)
    assert a != pdma.topology.watts_strogatz(30, 4, 0.3, seed=6)


@pytest.mark.parametrize("call,args", [
    (pdma.topology.watts_strogatz, dict(n=10, k=3, p=0.3)),
    (pdma.topology.watts_strogatz, dict(n=10, k=4, p=1.5)),
    (pdma.topology.erdos_renyi, dict(n=10, p=-0.1)),
    (pdma.topology.barabasi_albert, dict(n=5, m=5)),
    (pdma.topology.watts_strogatz, dict(n=10, k=0, p=0.0, connected=True, max_tries=3)),
])
def test_generator_errors_equal_cli(cli, call, args):
    with pytest.raises(pdma.InputError) as e:
        call(seed=1, **args)
    name = {pdma.topology.watts_strogatz: "ws", pdma.topology.erdos_renyi: "er",
            pdma.topology.barabasi_albert: "ba"}[call]
    flags = []
    for k, v in args.items():
        if k == "connected":
            flags.append("--connected")
        elif k == "max_tries":
            flags += ["--max-tries", v]
        else:
            flags += [f"--{k}", v]
    assert str(e.value) == cli.error("topology", name, *flags, "--seed", 1)
