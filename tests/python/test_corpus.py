"""Every malformed graph, case and model file of tests/data/bad/ raises pdma.InputError with the CLI's message."""
import json

import pytest

import pdma
from conftest import SRC

MANIFEST = json.load(open(SRC / "tests" / "data" / "bad" / "manifest.json"))
CASES = [c for c in MANIFEST["cases"] if c["file"].split("/")[0] in ("graph", "case", "model")]


def call_for(entry, path):
    kind = entry["file"].split("/")[0]
    if kind == "graph":
        return lambda: pdma.solve(path)
    if kind == "model":
        return lambda: pdma.Model.load(path)
    if entry["args"][0] == "modes":
        return lambda: pdma.modes(path)
    return lambda: pdma.powerflow(path)


def test_corpus_has_entries():
    assert len(CASES) >= 30


@pytest.mark.parametrize("entry", CASES, ids=[c["file"] for c in CASES])
def test_bad_file_message_is_the_clis(tmp_path, cli, entry):
    bad = SRC / "tests" / "data" / "bad"
    path = bad / entry["file"]
    with pytest.raises(pdma.InputError) as e:
        call_for(entry, path)()
    msg = str(e.value)
    assert "\n" not in msg
    assert entry["expect"] in msg
    args = [a.replace("{file}", str(path)).replace("{tmp}", str(tmp_path)).replace("{bad}", str(bad))
            .replace("{src}", str(SRC)) for a in entry["args"]]
    assert msg == cli.error(*args)
