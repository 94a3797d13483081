#!/usr/bin/env bash
# The fast cross-check CI runs (.ci/run, when `lmp` is installed): a 300-grain RP bed in
# an 8 cm box, one grain at 25 m/s straight down, 0.5 ms (first contact at 0.40 ms),
# Splash against LAMMPS on the same exported initial state, twice:
#   1. undamped (plain Hertz, walls, gravity, velocity Verlet): the codes differ only in
#      the order of force sums, so they must agree to 1e-9 (measured: ~1e-13);
#   2. the real model at dt = 6.25e-8 s: the damping is evaluated at Splash's predicted
#      velocity and LAMMPS's half-step velocity, an O(dt) difference (measured: 5.8e-5 of
#      V_I, r or the kinetic energy); the tolerance 1.5e-4 fails a change of alpha of
#      0.1 % (measured 1.7e-4; 1 % gives 1.3e-3; the 4/3 of hertz/material in k_n gives
#      1.9e-2 at dt = 1.25e-7 s).
# Takes a few seconds after the build. Usage: scripts/crosscheck-ci.sh [WORK_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/target/crosscheck-ci}
rm -rf "$work"
mkdir -p "$work"
if [ -z "${SPLASH_BIN:-}" ]; then
  (cd "$root" && cargo build --release --quiet --bin splash)
  export SPLASH_BIN=$root/target/release/splash
fi
"$SPLASH_BIN" bed rp --grains 300 --box 8 --seed 1 --out "$work/bed.bed" > /dev/null
# shellcheck disable=SC2054 # --times takes a comma-separated list
common=(--bed "$work/bed.bed" --speed 25 --angle 90 --seed 1 --t-end 5e-4 --times 4.5e-4,5e-4 --every 20)
check() { # NAME ARGS...: runs one cross-check; the full tables only if it fails
  local name=$1; shift
  if "$root/scripts/crosscheck-lammps.sh" "${common[@]}" --dir "$work/$name" "$@" > "$work/$name.log" 2>&1; then
    tail -1 "$work/$name.log"
  else
    cat "$work/$name.log"
    echo "crosscheck-ci: $name: Splash and LAMMPS disagree (tables above)" >&2
    exit 1
  fi
}
echo "== crosscheck vs LAMMPS (undamped, dt 5e-7 s): tolerance 1e-9"
check undamped --undamped --dt 5e-7 --tolerance 1e-9 --count-tolerance 0
echo "== crosscheck vs LAMMPS (the model, dt 6.25e-8 s): tolerance 1.5e-4"
check damped --dt 6.25e-8 --tolerance 1.5e-4 --count-tolerance 0
