#!/usr/bin/env bash
# The impact-phase benchmark in Splash and, right after, the same scene in LAMMPS
# GRANULAR (scripts/lammps/in.impact: the bed LAMMPS settled, tests/data/, a grain at
# 25 m/s straight down over the centre, dt 5e-7 s, skin 1 mm), on the same number of
# cores. The last line is the ratio of grain-steps per second, Splash / LAMMPS.
#
# Usage: scripts/bench-vs-lammps.sh [BED] [STEPS] [CORES]
#   BED    8k or 32k (default 32k), STEPS timed steps (default 4000), CORES (default 2)
# Needs: lmp and mpirun (Debian: apt-get install lammps), zstd, python3.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# The LAMMPS input (scripts/lammps/in.impact) and the beds LAMMPS settled (tests/data/).
lammps_in=$root/scripts/lammps
beds=$root/tests/data
bed=${1:-32k}
steps=${2:-4000}
cores=${3:-2}
work=$root/target/bench-vs-lammps
mkdir -p "$work"
for tool in lmp mpirun zstd python3; do
  command -v $tool >/dev/null || { echo "bench-vs-lammps: $tool not found (apt-get install lammps zstd)" >&2; exit 2; }
done
[ -f "$beds/bed${bed}_settled.data.zst" ] || { echo "bench-vs-lammps: no $beds/bed${bed}_settled.data.zst" >&2; exit 2; }

data=$work/bed${bed}.data
[ -f "$data" ] || zstd -q -dc "$beds/bed${bed}_settled.data.zst" > "$data"
(cd "$root" && cargo build --release --quiet)
splash=$root/target/release/splash
"$splash" bed import-lammps "$data" --out "$work/bed${bed}.bed" > /dev/null

echo "== Splash ($cores threads, $steps steps, median of 3)"
"$splash" bench --bed "$work/bed${bed}.bed" --threads "$cores" --steps "$steps" --json > "$work/splash.json"
splash_rate=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['rows'][0]['grain_steps_per_s'])" "$work/splash.json")
echo "splash grain-steps/s: $splash_rate"

echo "== LAMMPS ($cores MPI ranks, newton off, $steps steps)"
log=$work/lammps.log
(cd "$lammps_in" && mpirun --allow-run-as-root --bind-to core -np "$cores" lmp -in in.impact \
   -var bed "$data" -var nrun "$steps" -log "$log" -screen none)
lammps_rate=$(python3 - "$log" <<'PY'
import re, sys
last = open(sys.argv[1]).read().split("Loop time of ")[-1]
m = re.match(r"([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", last)
print(int(m.group(4)) * int(m.group(3)) / float(m.group(1)))
PY
)
echo "lammps grain-steps/s: $lammps_rate"
python3 -c "import sys; print(f'ratio splash/lammps = {float(sys.argv[1]) / float(sys.argv[2]):.2f}')" "$splash_rate" "$lammps_rate"
