#!/usr/bin/env bash
# Noise-free cost of the force passes: `splash bench` under valgrind's cachegrind, which
# counts instructions and simulates the caches, so two engines compare to a fraction
# of a per cent on a machine whose timings drift by a tenth between runs.
#
#   benches/cachegrind.sh BED STEPS BIN... [-- BENCH_ARGS...]
#
# Runs `BIN bench --bed BED --threads 1 --steps STEPS --repeats 1 BENCH_ARGS` under
# cachegrind for each binary and prints one row per binary: instructions, data
# references, D1 misses and last-level data misses (the whole process: bed loading and
# every row the bench measures). Example, the frictional kernel of two builds:
#
#   benches/cachegrind.sh BED.bed 100 old/splash target/release/splash -- --friction 0.5
set -euo pipefail
[ $# -ge 3 ] || { sed -n 2,13p "$0" >&2; exit 2; }
command -v valgrind >/dev/null || { echo "cachegrind.sh: needs valgrind (apt-get install valgrind)" >&2; exit 2; }
bed=$1 steps=$2; shift 2
bins=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do bins+=("$1"); shift; done
[ "${1:-}" = "--" ] && shift
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
printf '| binary | instructions | data refs | D1 misses | LL data misses |\n|---|---:|---:|---:|---:|\n'
for b in "${bins[@]}"; do
  valgrind --tool=cachegrind --cache-sim=yes --cachegrind-out-file="$work/out" \
    "$b" bench --bed "$bed" --threads 1 --steps "$steps" --repeats 1 "$@" >"$work/log" 2>&1
  num() { grep -E "$1" "$work/log" | head -1 | sed -E 's/.*: *([0-9,]+).*/\1/'; }
  printf '| %s | %s | %s | %s | %s |\n' "$b" "$(num 'I +refs')" "$(num 'D +refs')" \
    "$(num 'D1 +misses')" "$(num 'LLd +misses')"
done
