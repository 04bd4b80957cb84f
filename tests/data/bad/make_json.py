#!/usr/bin/env python3
"""Writes the JSON part of pdma's malformed-input corpus (tests/data/bad/<format>/*.json) from the repository's
valid files: each file is a valid input with one defect. Python standard library only; run from anywhere:
    python3 tests/data/bad/make_json.py
The expected errors live in manifest.json (written by hand; not by this script)."""
import copy
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))


def load(rel):
    with open(os.path.join(ROOT, rel), encoding="utf-8") as f:
        return json.load(f)


def put(rel, doc=None, text=None, raw=None):
    path = os.path.join(HERE, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if raw is not None:
        with open(path, "wb") as f:
            f.write(raw)
        return
    if text is None:
        text = json.dumps(doc, allow_nan=False)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def num(doc, marker, literal):
    """Serialises doc with the string value `marker` replaced by a raw number literal (e.g. 1e400, which
    nlohmann::json parses as infinity)."""
    return json.dumps(doc).replace('"' + marker + '"', literal)


# --- graph files (pdma decide --graph, pdma topology degrade --graph) ---
put("graph/truncated.json", text='{"n_agents": 3, "edges": [[1, 2], [2,')
put("graph/empty.json", text="")
put("graph/binary.json", raw=bytes([0x89, 0x48, 0x44, 0x46, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0xff, 0xfe]))
put("graph/top_level_array.json", [[1, 2], [2, 3]])
put("graph/self_loop.json", {"n_agents": 4, "edges": [[1, 2], [2, 3], [4, 4]]})
put("graph/duplicate_reversed.json", {"n_agents": 4, "edges": [[1, 3], [2, 3], [3, 1]]})
put("graph/id_out_of_range.json", {"n_agents": 10, "edges": [[1, 11]]})
put("graph/id_fractional.json", {"n_agents": 4, "edges": [[1, 2.5]]})
put("graph/n_agents_inf.json", text='{"n_agents": 1e400, "edges": []}')
put("graph/n_agents_zero.json", {"n_agents": 0, "edges": []})
put("graph/unknown_key.json", {"n_agents": 3, "edges": [[1, 2]], "weights": [1.0]})
put("graph/triple.json", {"n_agents": 3, "edges": [[1, 2, 3]]})
put("graph/nan_literal.json", text='{"n_agents": NaN, "edges": []}')
put("graph/deep_nesting.json", text='{"n_agents": 3, "edges": ' + "[" * 5000 + "]" * 5000 + "}")

# --- dataset configs (pdma generate --config) ---
dcfg = load("tests/data/bad/good/dataset-n4.json")
d = copy.deepcopy(dcfg); del d["n_agents"]; put("dataset-config/missing_n_agents.json", d)
d = copy.deepcopy(dcfg); d["n_agents"] = 300; put("dataset-config/n_agents_too_large.json", d)
d = copy.deepcopy(dcfg); d["topology"]["k"] = 3; put("dataset-config/ws_k_odd.json", d)
d = copy.deepcopy(dcfg); d["topology"]["p"] = "@"; put("dataset-config/ws_p_inf.json", text=num(d, "@", "1e400"))
d = copy.deepcopy(dcfg); d["topology"]["p"] = 1.5; put("dataset-config/ws_p_above_one.json", d)
d = copy.deepcopy(dcfg); d["topologyy"] = d.pop("topology"); put("dataset-config/misspelt_key.json", d)
d = copy.deepcopy(dcfg); d["labeler"] = "oracle"; put("dataset-config/labeler_unknown.json", d)
d = copy.deepcopy(dcfg); d["seed"] = -1; put("dataset-config/seed_negative.json", d)
d = copy.deepcopy(dcfg); d["chunk_size"] = 0; put("dataset-config/chunk_size_zero.json", d)
d = copy.deepcopy(dcfg); d["n_topologies"] = "many"; put("dataset-config/n_topologies_string.json", d)
d = copy.deepcopy(dcfg); d["rho_star"] = "@"; put("dataset-config/rho_star_neg_inf.json", text=num(d, "@", "-1e999"))

# --- trainer configs (pdma train --config) ---
put("trainer-config/hidden_zero.json", {"hidden": [0]})
put("trainer-config/activation_unknown.json", {"activation": "gelu"})
put("trainer-config/learning_rate_inf.json", text='{"learning_rate": 1e999}')
put("trainer-config/validation_zero.json", {"split": {"validation": 0.0, "test": 0.1}})
put("trainer-config/schedule_unknown.json", {"schedule": {"kind": "exponential"}})
put("trainer-config/unknown_key.json", {"epochs": 2, "momentum": 0.9})
put("trainer-config/epochs_negative.json", {"epochs": -3})
put("trainer-config/not_object.json", text='"hidden"')

# --- model files (pdma evaluate --model) ---
model = load("tests/data/infer/valid.json")
m = copy.deepcopy(model); m["layers"][0]["weight"][1][2] = "@"
put("model/weight_inf.json", text=num(m, "@", "1e400"))
m = copy.deepcopy(model); m["normalization"]["std"][3] = 0.0; put("model/std_zero.json", m)
m = copy.deepcopy(model); m["layers"][1]["bias"] = m["layers"][1]["bias"][:-1]; put("model/bias_short.json", m)
m = copy.deepcopy(model); m["layers"][1]["in"] = 5; put("model/layers_not_chained.json", m)
m = copy.deepcopy(model); m["layers"][0]["activation"] = "softmax"; put("model/activation_unknown.json", m)
m = copy.deepcopy(model); m["format_version"] = 2; put("model/format_version_2.json", m)
m = copy.deepcopy(model); m["sha256"] = "0" * 64; put("model/hash_mismatch.json", m)
m = copy.deepcopy(model); m["test_vectors"] = []; put("model/no_test_vectors.json", m)
m = copy.deepcopy(model); m["test_vectors"][0]["input"][0] = "@"; put("model/test_input_nan.json", text=num(m, "@", "NaN"))
m = copy.deepcopy(model); m["weights_extra"] = 1; put("model/unknown_key.json", m)
put("model/truncated.json", text=json.dumps(model)[:700])

# --- microgrid cases (pdma powerflow --case) ---
case = load("cases/dg4.json")
c = copy.deepcopy(case); c["lines"][1]["to"] = 99; put("case/dangling_line.json", c)
c = copy.deepcopy(case); c["lines"][0]["R"] = -0.1; put("case/negative_resistance.json", c)
c = copy.deepcopy(case); c["lines"][2]["X"] = 0.0; put("case/zero_reactance.json", c)
c = copy.deepcopy(case); del c["dgs"][2]["inverter"]; put("case/dg_without_inverter.json", c)
c = copy.deepcopy(case); del c["lines"][1]; put("case/two_islands.json", c)
c = copy.deepcopy(case); c["buses"][3]["id"] = 2; put("case/duplicate_bus.json", c)
c = copy.deepcopy(case); c["base"]["S_VA"] = "@"; put("case/base_inf.json", text=num(c, "@", "1e400"))
c = copy.deepcopy(case); c["units"] = "imperial"; put("case/units_unknown.json", c)
c = copy.deepcopy(case); c["secondary"]["communication"].append([2, 2]); put("case/comm_self_link.json", c)
c = copy.deepcopy(case); c["dgs"][0]["mp"] = "@"; put("case/mp_nan.json", text=num(c, "@", "NaN"))
c = copy.deepcopy(case); c["dgs"][1]["inverter"]["Kpv"] = 0.0; put("case/kpv_zero.json", c)
c = copy.deepcopy(case); c["loads"][0]["colour"] = "red"; put("case/unknown_key.json", c)

# --- scenarios (pdma simulate --scenario) ---
sc = load("cases/scenarios/case1.json")
sc.pop("case", None)
s = copy.deepcopy(sc); s["duration"] = 0; put("scenario/duration_zero.json", s)
s = copy.deepcopy(sc); s["duration"] = "@"; put("scenario/duration_inf.json", text=num(s, "@", "1e400"))
s = copy.deepcopy(sc); s["events"][0]["time"], s["events"][1]["time"] = s["events"][1]["time"], s["events"][0]["time"]
put("scenario/events_out_of_order.json", s)
s = copy.deepcopy(sc); s["policy"] = {"kind": "random"}; put("scenario/policy_unknown.json", s)
s = copy.deepcopy(sc); s["events"].append({"time": 1.0, "kind": "link_failure", "links": [[2, 2]]})
s["events"].sort(key=lambda e: e["time"]); put("scenario/link_self.json", s)
s = copy.deepcopy(sc); s["solver"]["rtol"] = 2.0; put("scenario/rtol_above_one.json", s)
s = copy.deepcopy(sc); s["events"][0]["multiplier"] = -1.0; put("scenario/multiplier_negative.json", s)
