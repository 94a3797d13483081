#!/usr/bin/env bash
# One impact timed with two splash binaries, alternated A B A B, so that the machine's
# drift falls on both alike; prints each run's wall and CPU seconds, then the medians
# and the ratios A / B.
#
#   benches/impact-ab.sh A_BIN B_BIN BED SPEED ANGLE [ROUNDS] [THREADS]
#
# ROUNDS defaults to 3, THREADS to 1. The two binaries must give the same impact
# (checked: the summaries of every run, but for their wall time and peak memory, must
# be identical), so the ratio is a speed-up of the same work, not of other physics.
set -euo pipefail
[ $# -ge 5 ] || { sed -n 2,10p "$0" >&2; exit 2; }
a=$1 b=$2 bed=$3 speed=$4 angle=$5 rounds=${6:-3} threads=${7:-1}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run() { # label binary round
  /usr/bin/time -f "%e %U %S" -o "$work/time" \
    "$2" impact --bed "$bed" --speed "$speed" --angle "$angle" --threads "$threads" \
    2>/dev/null | grep -v -E '^(wall time|peak memory)' > "$work/summary-$1-$3"
  read -r wall user sys < "$work/time"
  echo "$1 $3 $wall $(echo "$user + $sys" | bc)" >> "$work/rows"
}

for r in $(seq "$rounds"); do
  run A "$a" "$r"
  run B "$b" "$r"
done
first="$work/summary-A-1"
for f in "$work"/summary-*; do
  cmp -s "$first" "$f" || { echo "impact-ab.sh: $f differs from the first run's summary" >&2; exit 1; }
done

python3 - "$work/rows" "$speed" "$angle" "$threads" <<'EOF'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
print(f"one impact at {sys.argv[2]} m/s, {sys.argv[3]} deg, {sys.argv[4]} thread(s); summaries identical")
print("| binary | round | wall s | CPU s |")
print("|---|---:|---:|---:|")
for label, r, wall, cpu in rows:
    print(f"| {label} | {r} | {float(wall):.2f} | {float(cpu):.2f} |")
med = {}
for label in ("A", "B"):
    mine = [r for r in rows if r[0] == label]
    med[label] = (statistics.median(float(r[2]) for r in mine), statistics.median(float(r[3]) for r in mine))
    print(f"{label}: median wall {med[label][0]:.2f} s, CPU {med[label][1]:.2f} s")
print(f"A / B: wall {med['A'][0] / med['B'][0]:.3f}, CPU {med['A'][1] / med['B'][1]:.3f}")
EOF
