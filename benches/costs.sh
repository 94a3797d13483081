#!/usr/bin/env bash
# The 24-case cost table: impact #0 of every (bed, V_I, theta_I) case of jobs/paper.toml,
# default mode, one thread per impact, CPU seconds; then the table and its sum.
#
#   benches/costs.sh RP_BED FCC_BED OUT_DIR [JOBS]
#
# JOBS (default 2) processes run side by side, one (bed, V_I) row each, each a job of
# one impact per angle run by `splash run --threads 1`, its CPU seconds read from the
# shards' checkpoints; SPLASH_BIN names another splash binary (to time two engines on
# the same day). OUT_DIR must not exist: its rows are the measurement
# (OUT_DIR/{rp,fcc}-v{10,25,40}.jsonl). Impact #0 of a case is the paper sweep's (its
# seed and bed names); the rows of 2026-12-24 and before, made by the retired
# `splash speed-vs-error`, timed other impacts (its own seeds).
# `benches/costs.sh --table OUT_DIR` prints the table of rows already measured.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"

table() {
  python3 - "$1" <<'EOF'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
total, cells = 0.0, 0
print("| bed | V_I | 10 | 40 | 60 | 90 | row |")
print("|---|---:|---:|---:|---:|---:|---:|")
for bed in ("rp", "fcc"):
    for v in (10, 25, 40):
        f = out / f"{bed}-v{v}.jsonl"
        rows = [json.loads(l) for l in f.read_text().splitlines() if l.strip()] if f.exists() else []
        by_angle = {round(r["angle_deg"]): r["cpu_seconds"] for r in rows}
        cols = [by_angle.get(a) for a in (10, 40, 60, 90)]
        have = [c for c in cols if c is not None]
        total += sum(have)
        cells += len(have)
        fmt = lambda c: "-" if c is None else f"{c:.1f}"
        print(f"| {bed.upper()} | {v} | " + " | ".join(map(fmt, cols)) + f" | {sum(have):.1f} |")
print(f"\n{cells} cases, {total:.1f} CPU s, {total / max(cells, 1):.1f} s per impact")
EOF
}

if [ "${1:-}" = "--table" ]; then
  table "$2"
  exit 0
fi
[ $# -ge 3 ] || { sed -n 2,14p "$0" >&2; exit 2; }
rp=$1 fcc=$2 out=$3 jobs=${4:-2}
[ ! -e "$out" ] || { echo "costs.sh: $out exists; its rows are a measurement (choose a new OUT_DIR)" >&2; exit 2; }
mkdir -p "$out"
splash=${SPLASH_BIN:-$root/target/release/splash}
[ -x "$splash" ] || { echo "costs.sh: build first: cargo build --release" >&2; exit 2; }

one() { # bed-name bed-file speed
  local work="$out/work-$1-v$3" bed
  bed="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"
  mkdir -p "$work"
  printf '%s\n' "name = \"costs-$1-v$3\"" "seed = 20240601" "impacts_per_ensemble = 1" \
    "shard_size = 1" "speeds_m_s = [$3]" "angles_deg = [10, 40, 60, 90]" "[[bed]]" \
    "name = \"$1\"" "kind = \"file\"" "path = \"$bed\"" > "$work/job.toml"
  "$splash" run "$work/job.toml" --dir "$work/run" --threads 1 > "$work.log" 2>&1
  python3 - "$work/run" "$out/$1-v$3.jsonl" <<'PY'
import json, pathlib, sys
rows = []
for ckpt in sorted(pathlib.Path(sys.argv[1]).glob("*/shard-000.ckpt")):
    body = json.loads(ckpt.read_bytes().split(b"\n", 2)[2])
    angle = float(ckpt.parent.name.rsplit("_a", 1)[1])
    rows.append({"angle_deg": angle, "cpu_seconds": body["done"][0]["cpu_seconds"]})
pathlib.Path(sys.argv[2]).write_text("".join(json.dumps(r) + "\n" for r in rows))
PY
  rm -rf "$work" "$work.log"
}
export -f one
export out splash
for v in 10 25 40; do printf 'rp %s %s\nfcc %s %s\n' "$rp" "$v" "$fcc" "$v"; done |
  xargs -P "$jobs" -L 1 bash -c 'one "$0" "$1" "$2"'
table "$out"
