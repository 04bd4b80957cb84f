#!/usr/bin/env python3
"""Builds cases/mg38.json, cases/mg38-5dg.json and cases/dg4.json from the reference data in DATA_DIR (the project's
reference-data folder; its README gives the provenance of every number). Run by the developers when the reference
data changes; the JSON files are what pdma reads. Usage: make_cases.py DATA_DIR [OUT_DIR] (OUT_DIR: cases/)"""
import csv, json, math, os, sys

if len(sys.argv) < 2 or not os.path.isdir(sys.argv[1]):
    sys.exit("usage: make_cases.py DATA_DIR [OUT_DIR]: DATA_DIR is the reference-data folder (table1_droop.csv, "
             "mg38/, dg4_microgrid_params.csv, ...)" + ("" if len(sys.argv) < 2 else f"; {sys.argv[1]} is not a folder"))
data = sys.argv[1]
out = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "..", "cases")

def rows(path):
    with open(path) as f:
        # quoting=QUOTE_NONE: a few "origin" fields of data/mg38/lines.csv open a quote they never close.
        return list(csv.DictReader((l for l in f if not l.startswith("#")), quoting=csv.QUOTE_NONE))

def sig(x, n=7):
    return float(f"{x:.{n}g}")

# Pogaku, Prodanovic & Green 2007, Table I: 10 kVA, 381 V, 50 Hz inverter, in p.u. of its own rating.
Zb, wb = 381.0**2 / 1e4, 2 * math.pi * 50
POGAKU_PU = {"omega_c": 31.41, "rf": sig(0.1 / Zb), "Lf": sig(wb * 1.35e-3 / Zb), "Cf": sig(wb * 50e-6 * Zb),
             "rc": sig(0.03 / Zb), "Lc": sig(wb * 0.35e-3 / Zb), "Kpv": sig(0.05 * Zb), "Kiv": sig(390 * Zb),
             "Kpc": sig(10.5 / Zb), "Kic": sig(16e3 / Zb), "F": 0.75}
MP_POGAKU_PU = 9.4e-5 * 1e4 / wb  # Pogaku's mp = 9.4e-5 rad/s/W on its own 10 kVA rating, in p.u.: 0.0029921

def rating_from_mp(mp):
    # The rating at which the case's mp (system p.u.) equals Pogaku's per-unit droop on the DG's own rating.
    return round(MP_POGAKU_PU / mp, 4)

comm = json.load(open(os.path.join(data, "paper_comm_graph.json")))

# ---- mg38: the paper's 38-node, 10-DG microgrid (reconstruction in data/mg38) ----
lines = [{"from": int(r["from"]), "to": int(r["to"]), "R": float(r["R_pu"]), "X": float(r["X_pu"])}
         for r in rows(os.path.join(data, "mg38", "lines.csv"))]
K = 0.99012  # load factor of data/mg38/README.md: P = P0 (k V)^alpha, i.e. V0 = 1/k
loads = []
for r in rows(os.path.join(data, "mg38", "loads.csv")):
    if r["type"] == "none":
        continue
    loads.append({"bus": int(r["node"]), "model": "exponential", "P0": float(r["P0_pu"]), "Q0": float(r["Q0_pu"]),
                  "V0": sig(1 / K), "alpha": float(r["alpha"]), "beta": float(r["beta"])})
dgs = []
for r in rows(os.path.join(data, "mg38", "dgs.csv")):
    mp, nq = float(r["mp_pu"]), float(r["nq_pu"])
    dgs.append({"id": int(r["dg"][2:]), "bus": int(r["node"]), "mp": mp, "nq": nq, "rating": rating_from_mp(mp),
                "inverter": dict(POGAKU_PU)})
mg38 = {
    "name": "mg38",
    "description": "The paper's 38-node, 10-DG islanded microgrid (nodes 1-28 loads, 29-38 = DG1-DG10), network and "
                   "loads reconstructed from its Table II (data/mg38), droops of Table I, Pogaku inverters on each "
                   "DG's own rating (docs/cases.md).",
    "units": "pu",
    "base": {"S_VA": 1.0e6, "V_V": 12660.0, "f_Hz": 50.0},
    "virtual_resistance": 1000.0,
    "reference_dg": 1,
    "control": "secondary",
    "buses": [{"id": i} for i in range(1, 39)],
    "lines": lines,
    "loads": loads,
    "dgs": dgs,
    "secondary": {"omega_ref": 1.0, "V_ref": 1.0, "Cv": 30.0, "C_omega": 30.0, "CP": 30.0, "Cgv": 1.0,
                  "Cg_omega": 1.0, "communication": comm["edges"], "pinned": [1, 2, 6, 9]},
}

# ---- mg38-5dg: the standard 38-bus islanded microgrid (Baran & Wu + DG buses 34-38, Mumtaz MNR droops) ----
lines5 = [{"from": int(r["from"]), "to": int(r["to"]), "R": float(r["R_pu"]), "X": float(r["X_pu"])}
          for r in rows(os.path.join(data, "mg38_5dg_lines_pu.csv"))]
loads5 = []
for r in rows(os.path.join(data, "bw33_loads.csv")):
    if r["load_type"] == "none":
        continue
    loads5.append({"bus": int(r["bus"]), "model": "exponential", "P0": float(r["P_kW"]) / 1000,
                   "Q0": float(r["Q_kVAr"]) / 1000, "V0": 1.0, "alpha": float(r["alpha_P_inferred"]),
                   "beta": float(r["beta_Q"])})
dgs5 = []
for i, r in enumerate([r for r in rows(os.path.join(data, "mg38_5dg_droop_sets.csv")) if r["set"] == "MNR"]):
    mp, nq = float(r["mp"]), float(r["nq"])
    dgs5.append({"id": i + 1, "bus": int(r["bus"]), "mp": mp, "nq": nq, "rating": rating_from_mp(mp),
                 "omega_nl": 1.0, "V_nl": 1.01, "inverter": dict(POGAKU_PU)})
mg38_5 = {
    "name": "mg38-5dg",
    "description": "The standard 38-bus islanded microgrid: Baran & Wu 33-bus feeder plus DG buses 34-38 "
                   "(Singh & Misra 2007; Mumtaz et al. 2016), MNR droop set, voltage-dependent loads, Pogaku "
                   "inverters on each DG's own rating; rN, set points and communication graph are pdma's choices.",
    "units": "pu",
    "base": {"S_VA": 1.0e6, "V_V": 12660.0, "f_Hz": 50.0},
    "virtual_resistance": 1000.0,
    "reference_dg": 1,
    "control": "secondary",
    "buses": [{"id": i} for i in range(1, 39)],
    "lines": lines5,
    "loads": loads5,
    "dgs": dgs5,
    "secondary": {"omega_ref": 1.0, "V_ref": 1.0, "Cv": 30.0, "C_omega": 30.0, "CP": 30.0, "Cgv": 1.0,
                  "Cg_omega": 1.0, "communication": [[1, 2], [2, 3], [3, 4], [4, 5], [1, 5]], "pinned": [1]},
}

# ---- dg4: 4-DG, 4-bus, 380 V, 50 Hz (Bidram et al. 2014 / GridKit) in SI ----
p = {}
for r in rows(os.path.join(data, "dg4_microgrid_params.csv")):
    p[r["item"]] = [float(r[f"DG{k}"]) for k in range(1, 5)]
dgs4 = []
for k in range(4):
    dgs4.append({"id": k + 1, "bus": k + 1, "mp": p["mp_rad_s_per_W"][k], "nq": p["nq_V_per_var"][k],
                 "rating": 10000.0, "omega_nl": p["wb_rad_s"][k], "V_nl": p["Vn_V"][k],
                 "inverter": {"omega_c": p["wc_rad_s"][k], "rf": p["rLf_ohm"][k], "Lf": p["Lf_H"][k],
                              "Cf": p["Cf_F"][k], "rc": p["rLc_ohm"][k], "Lc": p["Lc_H"][k], "Kpv": p["Kpv"][k],
                              "Kiv": p["Kiv"][k], "Kpc": p["Kpc"][k], "Kic": p["Kic"][k], "F": p["F"][k]}})
dg4 = {
    "name": "dg4",
    "description": "4-DG, 4-bus, 380 V, 50 Hz islanded microgrid with Pogaku-type inverters (Bidram et al. 2014, "
                   "as in ORNL GridKit's microgrid example); SI units. Communication path and pinning are pdma's.",
    "units": "si",
    "base": {"S_VA": 1.0e4, "V_V": 380.0, "f_Hz": 50.0},
    "virtual_resistance": 1.0e4,
    "reference_dg": 1,
    "control": "primary",
    "buses": [{"id": i} for i in range(1, 5)],
    "lines": [{"from": 1, "to": 2, "R": 0.23, "X": 0.1}, {"from": 2, "to": 3, "R": 0.35, "X": 0.58},
              {"from": 3, "to": 4, "R": 0.23, "X": 0.1}],
    "loads": [{"bus": 1, "model": "impedance", "R": 3.0, "X": 2.0}, {"bus": 3, "model": "impedance", "R": 2.0, "X": 1.0}],
    "dgs": dgs4,
    "secondary": {"omega_ref": 2 * math.pi * 50, "V_ref": 380.0, "Cv": 30.0, "C_omega": 30.0, "CP": 30.0,
                  "Cgv": 1.0, "Cg_omega": 1.0, "communication": [[1, 2], [2, 3], [3, 4]], "pinned": [1]},
}

def dump(obj, name):
    # One line per bus/line/load/DG keeps the files diff-friendly.
    parts = []
    for k, v in obj.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            inner = ",\n    ".join(json.dumps(e) for e in v)
            parts.append(f'  "{k}": [\n    {inner}\n  ]')
        else:
            parts.append(f'  "{k}": {json.dumps(v)}')
    with open(os.path.join(out, name), "w") as f:
        f.write("{\n" + ",\n".join(parts) + "\n}\n")

dump(mg38, "mg38.json")
dump(mg38_5, "mg38-5dg.json")
dump(dg4, "dg4.json")
print("wrote", out)
