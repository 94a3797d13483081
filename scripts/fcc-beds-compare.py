#!/usr/bin/env python3
"""Per angle, one FCC run at 25 m/s against the FCC 25 m/s ensembles of another, from their
published CSVs: n, e_R, theta_E (mean +- standard error over impacts) and the peak of P(theta_E).

    python3 scripts/fcc-beds-compare.py A_IMPACTS.csv.zst A_EJECTIONS.csv.zst B_IMPACTS.csv.zst B_EJECTIONS.csv.zst
"""
import csv, io, math, subprocess, sys
def rows(path):
    return list(csv.DictReader(io.StringIO(subprocess.run(["zstdcat", path], capture_output=True, text=True, check=True).stdout)))
def ms(x):
    x = [v for v in x if v is not None]
    n = len(x); m = sum(x) / n
    se = math.sqrt(sum((v - m) ** 2 for v in x) / (n - 1) / n) if n > 1 else float("nan")
    return m, se, n
def peak(th):
    bins = [0] * 18
    for t in th: bins[min(int(t // 5), 17)] += 1
    k = max(range(18), key=lambda i: bins[i]); return 5 * k + 2.5
a_imp, a_ej, b_imp, b_ej = sys.argv[1:5]
A = [r for r in rows(a_imp) if r["bed_kind"] == "fcc" and r["v_i_m_s"] == "25"]
AE = [r for r in rows(a_ej) if r["bed_kind"] == "fcc" and r["v_i_m_s"] == "25"]
B, BE = rows(b_imp), rows(b_ej)
f = lambda v: float(v) if v not in ("", None) else None
print("| theta_I | impacts 24 / 27 | n 24 layers | n 27 layers | e_R 24 | e_R 27 | theta_E 24 (deg) | theta_E 27 (deg) | P(theta_E) peak 24 / 27 (deg) |")
print("|---:|---|---|---|---|---|---|---|---|")
for ang in ("10", "40", "60", "90"):
    a = [r for r in A if r["theta_i_deg"] == ang]; b = [r for r in B if r["theta_i_deg"] == ang]
    ae = [f(r["theta_e_deg"]) for r in AE if r["theta_i_deg"] == ang]; be = [f(r["theta_e_deg"]) for r in BE if r["theta_i_deg"] == ang]
    cell = lambda x, d: "%.*f ± %.*f" % (d, x[0], d, x[1])
    na, nb = ms([f(r["n_ejected"]) for r in a]), ms([f(r["n_ejected"]) for r in b])
    ea, eb = ms([f(r["e_r"]) for r in a]), ms([f(r["e_r"]) for r in b])
    ta, tb = ms([f(r["theta_e_mean_deg"]) for r in a]), ms([f(r["theta_e_mean_deg"]) for r in b])
    print(f"| {ang} | {len(a)} / {len(b)} | {cell(na,1)} | {cell(nb,1)} | {cell(ea,3)} | {cell(eb,3)} | {cell(ta,1)} | {cell(tb,1)} | {peak(ae):.1f} / {peak(be):.1f} |")
print()
print("theta_E: the mean over impacts of each splash's mean ejection angle; P(theta_E): 5-deg bins over every ejectum, the centre of the fullest bin.")
