"""Fixtures of the pdma pytest suite: the repository, the build tree's `pdma` command and its Python package.

PDMA_BUILD_DIR names the build tree (default: build/ of the repository); its python/ folder is put first on
sys.path unless `pdma` is importable already (an installed package then wins only when PDMA_BUILD_DIR is unset
and the build tree has no module).
"""
import json
import os
import pathlib
import subprocess
import sys

import pytest

SRC = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("PDMA_BUILD_DIR", SRC / "build")).resolve()
if (BUILD / "python" / "pdma").is_dir():
    sys.path.insert(0, str(BUILD / "python"))

import pdma  # noqa: E402


@pytest.fixture(scope="session")
def src():
    """The repository root."""
    return SRC


@pytest.fixture(scope="session")
def exe():
    """Path of the build tree's `pdma` command."""
    p = BUILD / "cli" / "pdma"
    if not p.exists():
        pytest.fail(f"{p}: the pdma command is not built (cmake --build {BUILD} --target pdma)")
    return str(p)


class Cli:
    """Runs the pdma command: .json(...) parses --json output, .error(...) returns the one-line message of exit 2."""

    def __init__(self, exe):
        self.exe = exe

    def run(self, *args):
        return subprocess.run([self.exe, *map(str, args)], capture_output=True, text=True, timeout=600)

    def json(self, *args):
        r = self.run(*args)
        assert r.returncode == 0, f"pdma {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}"
        return json.loads(r.stdout)

    def text(self, *args):
        r = self.run(*args)
        assert r.returncode == 0, f"pdma {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr}"
        return r.stdout

    def error(self, *args):
        r = self.run(*args)
        assert r.returncode == 2, f"pdma {' '.join(map(str, args))}: exit {r.returncode}, expected 2: {r.stderr}"
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1, r.stderr
        prefix = "pdma: error: "
        assert lines[0].startswith(prefix), lines[0]
        return lines[0][len(prefix):]


@pytest.fixture(scope="session")
def cli(exe):
    """The pdma command of the build tree."""
    return Cli(exe)


@pytest.fixture(scope="session")
def model_path(src):
    """The shipped N = 10 model."""
    return src / "models" / "n10-ws-k4.json"
