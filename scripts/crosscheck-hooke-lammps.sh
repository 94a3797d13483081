#!/usr/bin/env bash
# Cross-checks the Hooke normal law (crates/engine/src/model/contact/hooke.rs) against LAMMPS's
# `pair granular ... hooke k eta damping velocity` on the scene of `splash validate`'s
# Hooke cases: two grains (r = 5 mm, m = 0.1 g) meeting head on at V m/s, k = 1e6 N/m,
# eta = 2 zeta sqrt(m* k) with zeta from e = 0.9, dt = t_c / 200, no tangential force.
# Prints LAMMPS's restitution and contact time next to the analytic e and pi / omega_d;
# Splash's are the `restitution Hooke grain-grain` and `contact time Hooke grain-grain`
# rows of `splash validate`.
#
# Usage: scripts/crosscheck-hooke-lammps.sh [V ...]   (default: 1 40)
# Needs: lmp (Debian: apt-get install lammps).
set -euo pipefail
command -v lmp > /dev/null || { echo "crosscheck-hooke-lammps: lmp not found" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
speeds=${*:-1 40}
python3 - "$work" $speeds <<'PY'
import math, subprocess, sys
work, speeds = sys.argv[1], [float(v) for v in sys.argv[2:]]
m, r, k, e = 1e-4, 0.005, 1e6, 0.9
l = math.log(e)
zeta = -l / math.sqrt(math.pi**2 + l * l)
mstar = m / 2
eta = 2 * zeta * math.sqrt(mstar * k)
tc = math.pi / (math.sqrt(k / mstar) * math.sqrt(1 - zeta * zeta))
dt = tc / 200
rho = m / (4 / 3 * math.pi * r**3)
print(f"{'V m/s':>6} {'e LAMMPS':>12} {'e exact':>9} {'t_c LAMMPS s':>14} {'pi/omega_d s':>14}")
for v in speeds:
    gap = max(0.02 * v * 1e-4, 2 * dt * v)
    x0, x1 = 0.175 - (r + gap / 2), 0.175 + (r + gap / 2)
    trace = f"{work}/trace-{v}.txt"
    script = f"""units si
atom_style sphere
atom_modify map array
boundary f f f
region box block 0 0.35 0 0.35 0 0.35
create_box 1 box
create_atoms 1 single {x0!r} 0.175 0.175
create_atoms 1 single {x1!r} 0.175 0.175
set type 1 diameter {2 * r!r}
set type 1 density {rho!r}
group a id 1
group b id 2
velocity a set {v / 2!r} 0 0
velocity b set {-v / 2!r} 0 0
pair_style granular
pair_coeff * * hooke {k!r} {eta!r} tangential linear_nohistory 0 0 damping velocity
comm_modify vel yes
neighbor 0.001 bin
fix 1 all nve/sphere
timestep {dt!r}
variable d equal x[2]-x[1]
variable vr equal vx[2]-vx[1]
fix p all print 1 "$(step) ${{d}} ${{vr}}" file {trace} screen no
thermo 1000000
run {int((gap / v + 3 * tc) / dt)}
"""
    subprocess.run(["lmp", "-log", "none", "-screen", "none"], input=script, text=True, check=True)
    rows = [list(map(float, line.split())) for line in open(trace) if not line.startswith("#")]
    t_in = t_out = None
    for (s0, d0, _), (s1, d1, _) in zip(rows, rows[1:]):
        o0, o1 = 2 * r - d0, 2 * r - d1
        # Crossings of zero overlap, interpolated linearly inside the step.
        t = (s1 - o1 / (o1 - o0)) * dt if o1 != o0 else s1 * dt
        if o0 <= 0 < o1 and t_in is None:
            t_in = t
        if o0 > 0 >= o1 and t_in is not None:
            t_out = t
            break
    print(f"{v:>6g} {rows[-1][2] / v:>12.6f} {e:>9.6f} {t_out - t_in:>14.6e} {tc:>14.6e}")
PY
