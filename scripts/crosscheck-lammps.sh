#!/usr/bin/env bash
# Cross-validates Splash against LAMMPS GRANULAR on the same scene, trajectory by
# trajectory. For each impact: `splash crosscheck prepare` places the incident grain (the
# paper's launch, or --point) and exports the exact initial state, bed plus incident grain
# with velocities, as a LAMMPS data file; Splash (`splash crosscheck run`: every grain,
# fixed step) and LAMMPS (scripts/crosscheck-lammps.in, the model of
# scripts/lammps/in.impact, Tsuji input solved to give Splash's alpha) both run it and write
# the same traces; `splash crosscheck compare` prints them side by side at --times
# (incident grain's position and velocity, total kinetic energy, bed grains above z_th)
# and, over several impacts, the ensemble means with standard errors (e_R, ejected count,
# kinetic energy curve). Exits 1 if a difference is outside --tolerance/--count-tolerance.
#
# Usage: scripts/crosscheck-lammps.sh [options]
#   --bed 8k|32k|FILE   a bed LAMMPS settled (tests/data/; default 8k), a .bed or a .data file
#   --speed V           V_I in m/s (default 25)
#   --angle DEG         theta_I in degrees (default 90)
#   --seed S            launch seed of the first impact (default 1); impact i uses S + i
#   --point X,Y         collision point in m instead of the drawn one (one impact)
#   --impacts N         impacts (default 1)
#   --t-end T           simulated time in s (default 2e-3)
#   --times T1,T2,...   side-by-side times in s (default 5e-4,1e-3,2e-3)
#   --dt DT             the fixed step of both codes in s (default 5e-7)
#   --every K           probe interval in steps (default 20)
#   --threads N         Splash threads (default 1)
#   --np N              LAMMPS MPI ranks (default 1: plain lmp)
#   --tolerance R       largest relative difference allowed (default: none)
#   --count-tolerance C largest difference in grains above z_th (default: none)
#   --dir DIR           work folder (default target/crosscheck)
#   --keep              reuse impact folders already run (same options)
#   --undamped          switch the damping off in both codes (a diagnostic: the two
#                       integrators then differ only in the order of force sums)
# Needs: lmp (Debian: apt-get install lammps), zstd for the LAMMPS-settled beds; mpirun if --np > 1.
# SPLASH_BIN=path uses that splash binary instead of building target/release/splash.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# The beds LAMMPS settled itself (tests/data/).
beds=$root/tests/data
bed=8k speed=25 angle=90 seed=1 point='' impacts=1 t_end=2e-3 times=5e-4,1e-3,2e-3
dt=5e-7 every=20 threads=1 np=1 tol=inf ctol=inf work=$root/target/crosscheck keep=0 undamped=
die() { echo "crosscheck-lammps: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case $1 in
    --bed) bed=$2 ;; --speed) speed=$2 ;; --angle) angle=$2 ;; --seed) seed=$2 ;;
    --point) point=$2 ;; --impacts) impacts=$2 ;; --t-end) t_end=$2 ;; --times) times=$2 ;;
    --dt) dt=$2 ;; --every) every=$2 ;; --threads) threads=$2 ;; --np) np=$2 ;;
    --tolerance) tol=$2 ;; --count-tolerance) ctol=$2 ;; --dir) work=$2 ;;
    --keep) keep=1; shift; continue ;;
    --undamped) undamped=--undamped; shift; continue ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option $1 (see --help)" ;;
  esac
  [ $# -ge 2 ] || die "$1 needs a value"
  shift 2
done
[[ $impacts =~ ^[1-9][0-9]*$ ]] || die "--impacts $impacts is outside the allowed range [1, inf)"
[ -z "$point" ] || [ "$impacts" = 1 ] || die "--point fixes one collision point: use --impacts 1"
command -v lmp >/dev/null || die "lmp not found (apt-get install lammps)"
[ "$np" = 1 ] || command -v mpirun >/dev/null || die "mpirun not found (apt-get install lammps)"
mkdir -p "$work"
work=$(cd "$work" && pwd)

case $bed in
  8k|32k)
    command -v zstd >/dev/null || die "zstd not found (apt-get install zstd)"
    src=$beds/bed${bed}_settled.data.zst
    [ -f "$src" ] || die "no $src"
    data=$work/bed${bed}.data
    [ -f "$data" ] || { zstd -q -dc "$src" > "$data.tmp" && mv "$data.tmp" "$data"; }
    bed=$data ;;
  *) [ -f "$bed" ] || die "no bed file $bed" ;;
esac

if [ -n "${SPLASH_BIN:-}" ]; then
  splash=$SPLASH_BIN
else
  (cd "$root" && cargo build --release --quiet --bin splash)
  splash=$root/target/release/splash
fi

dirs=()
for ((i = 0; i < impacts; i++)); do
  s=$((seed + i))
  d=$work/impact-$s
  dirs+=("$d")
  args=(--bed "$bed" --out "$d" --speed "$speed" --angle "$angle" --seed "$s" --dt "$dt"
        --t-end "$t_end" --every "$every")
  [ -z "$point" ] || args+=(--point "$point")
  [ -z "$undamped" ] || args+=("$undamped")
  stamp="${args[*]} np=$np"
  if [ "$keep" = 1 ] && [ -f "$d/done" ] && [ "$(cat "$d/done")" = "$stamp" ]; then
    echo "== impact $((i + 1))/$impacts (seed $s): kept $d"
    continue
  fi
  rm -rf "$d"
  echo "== impact $((i + 1))/$impacts (seed $s)"
  "$splash" crosscheck prepare "${args[@]}"
  "$splash" crosscheck run "$d" --threads "$threads"
  mkdir -p "$d/lammps"
  lmp_cmd=(lmp)
  [ "$np" = 1 ] || lmp_cmd=(mpirun --allow-run-as-root --bind-to core -np "$np" lmp)
  t0=$(date +%s.%N)
  # shellcheck disable=SC1091,SC2154 # the LAMMPS variables come from setup.env
  (cd "$d" && . "$d/setup.env" && "${lmp_cmd[@]}" -in "$root/scripts/crosscheck-lammps.in" \
     -var data "$d/initial.data" -var out "$d/lammps" -var inc "$inc" -var zth "$zth" \
     -var nsteps "$nsteps" -var every "$every" -var dt "$dt" -var kn "$kn" \
     -var damp_model "$damp_model" -var damp_coeff "$damp_coeff" -var g "$g" -var L "$L" \
     -var skin "$skin" -log "$d/lammps/log.lammps" -screen none) \
    || { tail -20 "$d/lammps/log.lammps" >&2; echo "crosscheck-lammps: LAMMPS failed on $d" >&2; exit 1; }
  echo "lammps ran $d in $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s"
  echo "$stamp" > "$d/done"
done

"$splash" crosscheck compare "${dirs[@]}" --times "$times" --tolerance "$tol" --count-tolerance "$ctol"
