#!/usr/bin/env bash
# Publishes a sweep's run directory into a results folder, from the logs alone: the
# report (report.md, report.json, the figures as PNG and SVG, one picture of a typical
# splash per ensemble) and the tables (ejections.csv.zst, impacts.csv.zst). The
# pictures' SVGs are removed (11 MB for 24 ensembles; their PNGs stay). The report is
# also written with the threshold 1.5 and 2 cm above the surface (threshold/), which
# measures how much of each disagreement the threshold's reading can explain. The
# report's summary of the paper's claims (summary.md) opens OUT/README.md, between two
# marker lines that a later publication replaces; the rest of the README stays below.
#
# Usage: scripts/publish-results.sh RUN_DIR [OUT [REPORT_ARG...]]   OUT defaults to results/
# Each REPORT_ARG goes to every `splash-tools report`, for example
# `--related results/fcc-paper-grains/report.json` (a published run that measures a cause).
# Uses target/release/splash and splash-tools (built if missing); prints the run's status.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
run=${1:?usage: scripts/publish-results.sh RUN_DIR [OUT [REPORT_ARG...]]}
out=${2:-$root/results}
shift $(( $# < 2 ? $# : 2 ))
[ -f "$run/manifest.json" ] || { echo "publish-results: $run is not a run directory (no manifest.json)" >&2; exit 2; }
bin=$root/target/release
[ -x "$bin/splash" ] && [ -x "$bin/splash-tools" ] || (cd "$root" && cargo build --release --quiet --workspace)
tools=$bin/splash-tools
mkdir -p "$out/threshold"
# Each command reads the logs on one core; run side by side, they use the machine's.
# The threshold reports go to .part files, moved in place once every command succeeded.
part() { echo "$out/threshold/report-z-th-${1}m.md.part"; }
pids=()
"$tools" report "$run" --out "$out" "$@" > /dev/null & pids+=($!)
"$tools" export "$run" --out "$out" & pids+=($!)
for h in 0.015 0.02; do
  "$tools" report "$run" --z-th-above-surface "$h" "$@" > "$(part "$h")" & pids+=($!)
done
trap 'kill "${pids[@]}" 2> /dev/null; rm -f "$out"/threshold/*.part' EXIT
for p in "${pids[@]}"; do wait "$p"; done
trap - EXIT
for h in 0.015 0.02; do mv "$(part "$h")" "$out/threshold/report-z-th-${h}m.md"; done
rm -f "$out"/splash_*.svg
# The summary at the top of the README, written whole or not at all.
begin='<!-- summary: written by scripts/publish-results.sh from summary.md; do not edit -->'
end='<!-- end of summary -->'
readme=$out/README.md
{
  echo "$begin"
  cat "$out/summary.md"
  echo "$end"
  echo
  if [ -f "$readme" ]; then awk -v b="$begin" -v e="$end" '
    $0 == b { skip = 1; next }
    skip && $0 == e { skip = 0; drop_blank = 1; next }
    skip { next }
    drop_blank && $0 == "" { drop_blank = 0; next }
    { drop_blank = 0; print }' "$readme"; fi
} > "$readme.part"
mv "$readme.part" "$readme"
"$bin/splash" status "$run"
