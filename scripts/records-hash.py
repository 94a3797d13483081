#!/usr/bin/env python3
"""One hash over every impact record of a run directory, to check that a change keeps the
records bit-identical: every shard's `splash-tools replay --json --frames`, less the keys
that name files, byte counts or the commit that wrote them, hashed with SHA-256. Of each impact's analysis only the
fields the replay gave on 2026-12-21 (commit 8d3c752) are hashed: a field the tools add
later is derived from the same record, and hashing it would change the hash of
unchanged records.

    python3 scripts/records-hash.py target/release/splash-tools RUN_DIR [OUT.json]

Run the same job (for example `splash run jobs/quick.toml --dir D`) before and after a
change and compare the printed hashes; OUT.json keeps the normalised records for a diff.
"""
import glob
import hashlib
import json
import os
import subprocess
import sys

# Keys that name files, byte counts or the build (the version and commit a log was written
# by differ between the two runs a hash compares).
DROPPED = ("file", "bytes", "splash_version", "splash_commit")
ANALYSIS_KEYS = (
    "angle_deg", "bed", "e_r", "ejecta", "ejection_period_s", "end_time_s",
    "energy_exact_j", "energy_paper_j", "grains_left", "groups", "impact_index",
    "impact_time_s", "rebound", "seed", "speed_m_s", "steps", "stop_rule", "surface_m",
    "theta_e_mean_deg", "z_th_m",
)
EJECTA_KEYS = (
    "grain", "group", "position_m", "speed_m_s", "theta_e_deg", "time_s", "velocity_m_s",
)


def strip(o):
    if isinstance(o, dict):
        return {k: strip(v) for k, v in o.items() if k not in DROPPED}
    if isinstance(o, list):
        return [strip(v) for v in o]
    return o


def hashed_analysis(a):
    kept = {k: v for k, v in a.items() if k in ANALYSIS_KEYS}
    kept["ejecta"] = [{k: v for k, v in e.items() if k in EJECTA_KEYS} for e in a["ejecta"]]
    return kept


def hashed(replay):
    for impact in replay["impacts"]:
        impact["analysis"] = hashed_analysis(impact["analysis"])
    return strip(replay)


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__)
    tools, rundir = sys.argv[1], sys.argv[2]
    records = {}
    for f in sorted(glob.glob(os.path.join(rundir, "*", "shard-*.mcap"))):
        out = subprocess.run([tools, "replay", "--json", "--frames", f],
                             capture_output=True, check=True).stdout
        records[os.path.relpath(f, rundir)] = hashed(json.loads(out))
    if not records:
        sys.exit(f"{rundir}: no finished shard logs (*/shard-*.mcap)")
    text = json.dumps(records, sort_keys=True)
    print(hashlib.sha256(text.encode()).hexdigest(), len(records), "shards")
    if len(sys.argv) == 4:
        with open(sys.argv[3], "w") as out:
            out.write(text)


if __name__ == "__main__":
    main()
