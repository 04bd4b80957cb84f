"""A model file's `sha256` is reproducible in Python with the recipe of docs/formats.md ("Hash"): json.dumps of the
document without `sha256`, keys sorted, no whitespace, ensure_ascii=False. The shipped models hold numbers whose
shortest form differs from other printers' (e.g. -0.12247918, which a Grisu2 printer writes -0.12247918000000001),
so they test the number rule; a model edited and re-hashed in Python is accepted, and refused when not re-hashed.
"""
import hashlib
import json

import pdma
import pytest


def recipe(doc):
    body = {k: v for k, v in doc.items() if k != "sha256"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@pytest.mark.parametrize("name", ["n10-ws-k4.json", "n30-ws-k4.json"])
def test_the_recipe_gives_the_shipped_models_hash(src, name):
    doc = json.load(open(src / "models" / name))
    assert recipe(doc) == doc["sha256"]
    assert json.loads(pdma.Model.load(src / "models" / name).to_json())["sha256"] == doc["sha256"]


def test_a_model_edited_and_rehashed_in_python_is_accepted(src, tmp_path, cli):
    graph = src / "cases" / "comm" / "paper-gb.json"
    doc = json.load(open(src / "models" / "n10-ws-k4.json"))
    # Every 7th weight moved by 2^-40 relative: doubles of 16-17 significant digits, the cases where printers differ.
    # The network uses its weights as floats, so its scores (and its test vectors) are unchanged.
    for row in doc["layers"][0]["weight"]:
        for i in range(0, len(row), 7):
            row[i] *= 1.0 + 2.0 ** -40
    stale = tmp_path / "stale.json"
    json.dump(doc, open(stale, "w"))
    assert "field 'sha256'" in cli.error("decide", "--model", stale, "--graph", graph, "--json")
    doc["sha256"] = recipe(doc)
    fresh = tmp_path / "fresh.json"
    json.dump(doc, open(fresh, "w"))
    got = cli.json("decide", "--model", fresh, "--graph", graph, "--json")
    want = cli.json("decide", "--model", src / "models" / "n10-ws-k4.json", "--graph", graph, "--json")
    assert (got["pinning"], got["lambda_min"], got["scores"]) == (want["pinning"], want["lambda_min"], want["scores"])
