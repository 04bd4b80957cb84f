#!/usr/bin/env python3
"""How far the dynamic model's own steady state sits from the paper's Table II, node by node (docs/validation.md):
runs `pdma modes --case cases/mg38.json --mode secondary --inverter INV --steady-state FILE` for INV = pogaku and
bus-regulated, and prints a Markdown table of |V|, theta (deg, relative to DG1's bus) and the DGs' P_G, Q_G, V_nl
against tests/data/microgrid/table2_loadflow.csv (generation positive here; Table II prints it negative).
Usage: pogaku_vs_table2.py PDMA_EXE [REPO_DIR]"""
import csv, os, subprocess, sys, tempfile

exe = sys.argv[1]
repo = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "..")
with open(os.path.join(repo, "tests", "data", "microgrid", "table2_loadflow.csv")) as f:
    paper = {int(r["node"]): r for r in csv.DictReader(l for l in f if not l.startswith("#"))}

def steady(inv):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "ss.csv")
        subprocess.run([exe, "modes", "--case", os.path.join(repo, "cases", "mg38.json"), "--mode", "secondary",
                        "--inverter", inv, "--steady-state", path, "--rows", "1"], check=True, capture_output=True)
        with open(path) as f:
            return {int(r["node"]): r for r in csv.DictReader(f)}

pg, br = steady("pogaku"), steady("bus-regulated")
print("| node | V paper | V pogaku | dV | theta paper | theta pogaku | dtheta | P_G paper | P_G pogaku | Q_G paper | Q_G pogaku | V_nl paper | V_nl pogaku |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
worst = {"V": (0, 0), "th": (0, 0), "P": (0, 0), "Q": (0, 0), "Vnl": (0, 0), "brV": (0, 0)}
def upd(key, val, node):
    if abs(val) > abs(worst[key][0]): worst[key] = (val, node)
for n in sorted(paper):
    p, o, b = paper[n], pg[n], br[n]
    V, th = float(o["V_pu"]), float(o["theta_deg"])
    dV, dth = V - float(p["V_pu"]), th - float(p["theta_deg"])
    upd("V", dV, n); upd("th", dth, n); upd("brV", float(b["V_pu"]) - float(p["V_pu"]), n)
    cells = [str(n), p["V_pu"], f"{V:.5f}", f"{dV:+.1e}", p["theta_deg"], f"{th:.3f}", f"{dth:+.3f}"]
    if p["Vnl_pu"]:
        P, Q, Vnl = float(o["P_G_pu"]), float(o["Q_G_pu"]), float(o["V_nl_pu"])
        Pp, Qp = -float(p["P_pu_gen_neg_load_pos"]), -float(p["Q_pu_gen_neg_load_pos"])
        upd("P", P - Pp, n); upd("Q", Q - Qp, n); upd("Vnl", Vnl - float(p["Vnl_pu"]), n)
        cells += [f"{Pp:.4f}", f"{P:.4f}", f"{Qp:.4f}", f"{Q:.4f}", p["Vnl_pu"], f"{Vnl:.4f}"]
    else:
        cells += [""] * 6
    print("| " + " | ".join(cells) + " |")
print()
print("Largest deviations of the pogaku steady state from Table II: "
      f"dV = {worst['V'][0]:+.2e} p.u. (node {worst['V'][1]}), dtheta = {worst['th'][0]:+.3f} deg (node {worst['th'][1]}), "
      f"dP_G = {worst['P'][0]:+.4f} p.u. (node {worst['P'][1]}), dQ_G = {worst['Q'][0]:+.4f} p.u. (node {worst['Q'][1]}), "
      f"dV_nl = {worst['Vnl'][0]:+.4f} p.u. (node {worst['Vnl'][1]}); the bus-regulated steady state: "
      f"dV = {worst['brV'][0]:+.1e} p.u. (node {worst['brV'][1]}).")
