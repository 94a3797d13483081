#!/usr/bin/env python3
"""The horizontal drift of FCC ejecta at 25 m/s, 90 deg, in two runs from their published
CSVs: per impact the mean horizontal ejection velocity (vx, vy) of its ejecta, then the
mean +- standard error over impacts, its direction (deg from +x, counter-clockwise seen
from above) and, for comparison, n, e_R and theta_E. A drift set by the lattice turns with
it: `jobs/fcc-turned.toml` turns the bed a quarter turn, (x, y) -> (L - y, x), which takes
a drift along +y to -x.

    python3 scripts/fcc-drift-compare.py A_IMPACTS.csv.zst A_EJECTIONS.csv.zst B_IMPACTS.csv.zst B_EJECTIONS.csv.zst
"""
import csv, io, math, subprocess, sys


def rows(path):
    text = subprocess.run(["zstdcat", path], capture_output=True, text=True, check=True).stdout
    return list(csv.DictReader(io.StringIO(text)))


def ms(x):
    x = [v for v in x if v is not None]
    n = len(x)
    m = sum(x) / n
    se = math.sqrt(sum((v - m) ** 2 for v in x) / (n - 1) / n) if n > 1 else float("nan")
    return m, se


def run(imp_path, ej_path):
    keep = lambda r: r["bed_kind"] == "fcc" and r["v_i_m_s"] == "25" and r["theta_i_deg"] == "90"
    imp = [r for r in rows(imp_path) if keep(r)]
    by_impact = {}
    for r in rows(ej_path):
        if keep(r):
            by_impact.setdefault(r["impact_index"], []).append((float(r["vx_m_s"]), float(r["vy_m_s"])))
    mean_v = [(sum(v[0] for v in e) / len(e), sum(v[1] for v in e) / len(e)) for e in by_impact.values()]
    f = lambda v: float(v) if v not in ("", None) else None
    return {
        "impacts": len(imp),
        "with ejecta": len(mean_v),
        "vx": ms([v[0] for v in mean_v]),
        "vy": ms([v[1] for v in mean_v]),
        "n": ms([f(r["n_ejected"]) for r in imp]),
        "e_R": ms([f(r["e_r"]) for r in imp]),
        "theta_E": ms([f(r["theta_e_mean_deg"]) for r in imp]),
    }


a, b = run(sys.argv[1], sys.argv[2]), run(sys.argv[3], sys.argv[4])
cell = lambda x, d: "%.*f ± %.*f" % (d, x[0], d, x[1])
direction = lambda r: math.degrees(math.atan2(r["vy"][0], r["vx"][0])) % 360
print("| run | impacts (with ejecta) | mean v_x (m/s) | mean v_y (m/s) | drift direction (deg) | n | e_R | theta_E (deg) |")
print("|---|---|---|---|---:|---|---|---|")
for name, r in (("A", a), ("B", b)):
    print(f"| {name} | {r['impacts']} ({r['with ejecta']}) | {cell(r['vx'], 3)} | {cell(r['vy'], 3)} | "
          f"{direction(r):.0f} | {cell(r['n'], 1)} | {cell(r['e_R'], 3)} | {cell(r['theta_E'], 1)} |")
