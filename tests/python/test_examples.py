"""The scripts of examples/python run and do what they say."""
import os
import subprocess
import sys

import pytest

from conftest import BUILD, SRC


def run(*args):
    env = dict(os.environ, PYTHONPATH=str(BUILD / "python"), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, env=env, timeout=600)


def test_disruption_path(tmp_path):
    png = tmp_path / "d.png"
    r = run(SRC / "examples" / "python" / "disruption_path.py", "--out", png)
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "step  0:" in r.stdout


def test_dataset_pandas(tmp_path):
    r = run(SRC / "examples" / "python" / "dataset_pandas.py")
    assert r.returncode == 0, r.stderr
    assert "certified DNN: feasible 100.0%" in r.stdout


def test_pytorch_onnx(tmp_path):
    r = run(SRC / "examples" / "python" / "pytorch_onnx.py", "--out-dir", tmp_path, "--pdma", BUILD / "cli" / "pdma")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "torch-mlp.json").exists()
    assert "certified True" in r.stdout
