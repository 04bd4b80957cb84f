"""pdma.powerflow and pdma.modes: the dicts `pdma powerflow --json` and `pdma modes --json` print."""
import numpy as np
import pytest

import pdma


@pytest.mark.parametrize("case", ["dg4.json", "mg38.json", "mg38-5dg.json"])
@pytest.mark.parametrize("mode", [None, "primary", "secondary"])
def test_powerflow_equals_cli(src, cli, case, mode):
    path = src / "cases" / case
    args = ["powerflow", "--case", path, "--json"] + (["--mode", mode] if mode else [])
    assert pdma.powerflow(path, mode=mode) == cli.json(*args)


@pytest.mark.parametrize("case", ["dg4.json", "mg38.json"])
def test_modes_equal_cli(src, cli, case):
    path = src / "cases" / case
    got = pdma.modes(path, top=2)
    ev = got.pop("eigenvalues")
    assert got == cli.json("modes", "--case", path, "--json", "--top", 2)
    ms = got["analysis"]["modes"]
    assert ev.dtype == np.complex128 and ev.shape == (len(ms),)
    np.testing.assert_array_equal(ev.real, [m["real"] for m in ms])
    np.testing.assert_array_equal(ev.imag, [m["imag"] for m in ms])
    # a stable operating point: every eigenvalue in the open left half-plane, complex ones in conjugate pairs
    assert ev.real.max() < 0
    cplx = ev[np.abs(ev.imag) > 1e-9]
    np.testing.assert_allclose(np.sort_complex(cplx), np.sort_complex(cplx.conj()), rtol=1e-12)


def test_microgrid_errors(src, cli, tmp_path):
    with pytest.raises(pdma.InputError) as e:
        pdma.powerflow(tmp_path / "none.json")
    assert str(e.value) == cli.error("powerflow", "--case", tmp_path / "none.json")
    with pytest.raises(pdma.InputError):
        pdma.powerflow(src / "cases" / "dg4.json", mode="tertiary")
    with pytest.raises(pdma.InputError):
        pdma.modes(src / "cases" / "dg4.json", mode="tertiary")
    with pytest.raises(pdma.InputError, match="top: expected 1..20"):
        pdma.modes(src / "cases" / "dg4.json", top=0)
    with pytest.raises(pdma.InputError, match="tolerance"):
        pdma.powerflow(src / "cases" / "dg4.json", tolerance=0)
