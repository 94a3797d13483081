#!/usr/bin/env python3
"""Ejections far from the collision, from the exported tables alone: per ensemble, how many
ejected grains cross z_th more than R metres (horizontally) from the collision point, and
G1's share of the ejected energy (the paper's E_E, Fig. 10) with and without them, the
timing groups recomputed as thirds of the period from first contact to the last ejection
kept.

    python3 tools/edge-ejecta.py RESULTS_DIR [R]      R defaults to 0.125 m

RESULTS_DIR holds `impacts.csv.zst` and `ejections.csv.zst` (`splash-tools export`).
Needs the `zstd` command, nothing else.
"""
import csv
import math
import subprocess
import sys
from collections import defaultdict


def table(path):
    text = subprocess.run(["zstd", "-dc", path], capture_output=True, text=True, check=True)
    return csv.DictReader(text.stdout.splitlines())


def g1_share(groups):
    """E^alpha = m mean(n^alpha) mean(|V^alpha|)^2 / 2 = m S^2 / (2 N N_impacts) for a
    group of N ejecta with speed sum S; m and N_impacts cancel in the share."""
    energy = [s * s / n if n else 0.0 for n, s in groups]
    total = sum(energy)
    return energy[0] / total if total > 0 else float("nan")


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    out, cut = sys.argv[1], float(sys.argv[2]) if len(sys.argv) == 3 else 0.125
    impacts = {}
    for r in table(f"{out}/impacts.csv.zst"):
        first = float(r["first_contact_s"]) if r["first_contact_s"] else None
        impacts[(r["ensemble"], r["impact_index"])] = (
            first,
            float(r["collision_x_m"]),
            float(r["collision_y_m"]),
        )
    ejecta = defaultdict(list)
    for r in table(f"{out}/ejections.csv.zst"):
        v = [float(r[k]) for k in ("vx_m_s", "vy_m_s", "vz_m_s")]
        ejecta[(r["ensemble"], r["impact_index"])].append(
            (float(r["time_s"]), float(r["x_m"]), float(r["y_m"]), math.hypot(*v), int(r["group"][1]))
        )
    ensembles = defaultdict(list)
    for key in impacts:
        ensembles[key[0]].append(key)
    print(f"ensemble        ejecta  beyond {cut} m   G1 share (all)  G1 share (near only)")
    for name in sorted(ensembles):
        logged = [[0, 0.0] for _ in range(3)]
        near = [[0, 0.0] for _ in range(3)]
        total = far = 0
        for key in ensembles[name]:
            first, cx, cy = impacts[key]
            mine = ejecta.get(key, [])
            total += len(mine)
            for t, x, y, speed, g in mine:
                logged[g - 1][0] += 1
                logged[g - 1][1] += speed
            kept = [e for e in mine if math.hypot(e[1] - cx, e[2] - cy) <= cut]
            far += len(mine) - len(kept)
            if not kept or first is None:
                continue
            period = max(e[0] for e in kept) - first
            for t, x, y, speed, g in kept:
                g = min(int(3 * (t - first) / period), 2) if period > 0 else 2
                near[g][0] += 1
                near[g][1] += speed
        frac = far / total if total else 0.0
        print(f"{name:14s} {total:7d} {far:6d} ({frac:5.3f})   {g1_share(logged):14.3f}  {g1_share(near):20.3f}")


if __name__ == "__main__":
    main()
