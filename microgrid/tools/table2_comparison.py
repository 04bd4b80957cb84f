#!/usr/bin/env python3
"""Table II comparison for docs/validation.md: runs `pdma powerflow --case cases/mg38.json --csv` and prints a
Markdown table of pdma's numbers against the paper's Table II (tests/data/microgrid/table2_loadflow.csv), node by
node, with the deviations and the acceptance tolerances of data/mg38/README.md.
Usage: table2_comparison.py PDMA_EXE [REPO_DIR]"""
import csv, io, os, subprocess, sys

exe = sys.argv[1]
repo = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "..")
out = subprocess.run([exe, "powerflow", "--case", os.path.join(repo, "cases", "mg38.json"), "--csv"],
                     check=True, capture_output=True, text=True).stdout
lines = out.splitlines()
status = [l for l in lines if l.startswith("#")]
ours = {int(r["bus"]): r for r in csv.DictReader(l for l in lines if not l.startswith("#"))}
with open(os.path.join(repo, "tests", "data", "microgrid", "table2_loadflow.csv")) as f:
    paper = list(csv.DictReader(l for l in f if not l.startswith("#")))

def num(s):
    return float(s) if s not in ("", None) else None

print("| node | V paper | V pdma | dV | theta paper [deg] | theta pdma | dtheta | P paper | P pdma | Q paper | Q pdma | dQ | V_nl paper | V_nl pdma | dV_nl |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
worst = {"V": 0, "theta": 0, "P": 0, "Q": 0, "Vnl": 0}
wnl = []
for p in paper:
    n = int(p["node"]); o = ours[n]
    V, th = float(o["V"]), float(o["theta_deg"])
    dV, dth = V - float(p["V_pu"]), th - float(p["theta_deg"])
    worst["V"] = max(worst["V"], abs(dV)); worst["theta"] = max(worst["theta"], abs(dth))
    cells = [str(n), p["V_pu"], f"{V:.5f}", f"{dV:+.1e}", p["theta_deg"], f"{th:.4f}", f"{dth:+.4f}"]
    Pp, Qp = num(p["P_pu_gen_neg_load_pos"]), num(p["Q_pu_gen_neg_load_pos"])
    if Pp is not None:
        P, Q = float(o["P"]), float(o["Q"])
        worst["P"] = max(worst["P"], abs(P - Pp)); worst["Q"] = max(worst["Q"], abs(Q - Qp))
        cells += [f"{Pp:.4f}", f"{P:.5f}", f"{Qp:.4f}", f"{Q:.5f}", f"{Q - Qp:+.1e}"]
    else:
        cells += ["", "", "", "", ""]
    Vnl = num(p["Vnl_pu"])
    if Vnl is not None:
        ov = float(o["V_nl"]); worst["Vnl"] = max(worst["Vnl"], abs(ov - Vnl)); wnl.append(float(o["omega_nl"]))
        cells += [f"{Vnl:.4f}", f"{ov:.5f}", f"{ov - Vnl:+.1e}"]
    else:
        cells += ["", "", ""]
    print("| " + " | ".join(cells) + " |")
print()
print(f"Largest deviations: |dV| = {worst['V']:.1e} p.u. (tolerance 1e-4), |dtheta| = {worst['theta']:.4f} deg "
      f"(0.01), |dP| = {worst['P']:.1e} p.u., |dQ| = {worst['Q']:.1e} p.u. (5e-4), |dV_nl| = {worst['Vnl']:.1e} p.u. "
      f"(1e-4); omega_nl = {min(wnl):.7f} .. {max(wnl):.7f} (1.000763 +- 2e-6; the paper prints 1.0008).")
print()
print("Solver status: " + "; ".join(s.lstrip('# ') for s in status[:1]))
