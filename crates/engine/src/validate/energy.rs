//! The energy budget of an impact on a small settled bed: kinetic + potential + elastic
//! + dissipated energy held to its initial value.

use super::{Case, Check, Size, Stepping};
use crate::bed::{self, PourOptions};
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

/// A 40 m/s head-on impact on a small settled bed stepped at `dt` as `stepping` says:
/// the largest relative drift of kinetic + potential + elastic + dissipated energy from
/// its initial value E0 (potential m g z of the grain centres above the floor). With
/// multirate stepping the energy is taken at synchronisation points (every 2^levels
/// steps: only there are the velocities of every pair those of one instant).
pub fn energy_budget(size: Size, dt: f64, stepping: Stepping) -> (f64, f64) {
    let (grains, side, duration) = match size {
        Size::Quick => (300, 0.06, 0.004),
        Size::Full => (1200, 0.10, 0.02),
    };
    let opts = PourOptions {
        grains,
        params: Params {
            box_side: side,
            ..Params::default()
        },
        seed: 7,
        ..PourOptions::default()
    };
    let prepared = bed::pour_rp(&opts).expect("small bed settles");
    let params = Params {
        dt,
        ..prepared.bed.params.clone()
    };
    let mut w = World::new(
        params.clone(),
        prepared.bed.positions.clone(),
        prepared.bed.velocities.clone(),
    )
    .expect("valid");
    let top = prepared
        .bed
        .positions
        .iter()
        .map(|p| p.z)
        .fold(0.0, f64::max);
    w.add_grain(
        DVec3::new(0.5 * side, 0.5 * side, top + 2.0 * params.radius + 1e-4),
        DVec3::new(0.0, 0.0, -40.0),
    );
    stepping.apply(&mut w);
    w.track_energy(true);
    let e0 = w.energy().total();
    let mut worst = 0.0_f64;
    let block = stepping.multirate.map_or(1, |m| 1u64 << m.levels);
    let every = ((2.5e-5 / dt).round() as u64).div_ceil(block) * block;
    let steps = (duration / dt) as u64;
    for _ in 0..steps / every {
        w.run(every);
        worst = worst.max((w.energy().total() - e0).abs() / e0);
    }
    (worst, e0)
}

/// The budget at the default step and at t_c/100 of a 40 m/s contact. The drift is
/// the O(dt^2) error of velocity Verlet inside damped contacts (measured: 2.5e-4,
/// 5.4e-5, at dt 5e-7, 2.5e-7 on the quick bed), so 1e-4 needs the finer step, and
/// the default step is held to the 1e-3 that impact runs require.
pub fn energy_cases(size: Size) -> Vec<Case> {
    let p = Params::default();
    let fine = p.grain_grain().hertz_contact_time(40.0) / 100.0;
    let mut out = Vec::new();
    for (dt, tol) in [(p.dt, 1e-3), (fine, 1e-4)] {
        let (worst, e0) = energy_budget(size, dt, Stepping::default());
        out.push(Case::new(
            format!("energy budget, 40 m/s impact on a small bed, dt {dt:.2e}: max |E - E0| / E0"),
            worst,
            0.0,
            tol,
            Check::AtMost,
            format!("E0 = {e0:.4e} J (KE + PE + elastic + dissipated)"),
        ));
    }
    out
}
