//! Multirate stepping against what is known: momentum kept by pairs of different
//! classes, and a resting column struck from above against the single-rate answer.

use super::Multirate;
use crate::model::Params;
use crate::world::World;
use glam::DVec3;

fn rates(levels: u32) -> Option<Multirate> {
    Some(Multirate {
        levels,
        steps_per_contact: 40.0,
    })
}

fn momentum(w: &World) -> DVec3 {
    w.velocities().iter().sum::<DVec3>() * w.params().mass
}

/// A chain of touching grains floating without gravity, struck end-on at 3 m/s, and a
/// grain drifting slowly onto its middle from the side.
fn struck_chain(dt: f64) -> World {
    let params = Params {
        gravity: 0.0,
        box_side: 0.3,
        wall_height: 0.3,
        dt,
        ..Params::default()
    };
    let r = params.radius;
    let c = DVec3::splat(0.15);
    let mut pos: Vec<DVec3> = (0..10)
        .map(|k| c + DVec3::X * (2.0 * r * k as f64))
        .collect();
    let mut vel = vec![DVec3::ZERO; 10];
    pos.push(c - DVec3::X * (2.0 * r + 1e-4));
    vel.push(DVec3::X * 3.0);
    pos.push(c + DVec3::new(10.0 * r, 2.0 * r + 1e-6, 0.0));
    vel.push(DVec3::new(0.0, -0.01, 0.0));
    World::new(params, pos, vel).expect("valid parameters")
}

/// (a) Pairs of different classes take equal and opposite impulses, so the total
/// momentum stays what it was to the rounding of the velocity sums: each step rounds
/// each of the 12 velocities at 2^-53 of itself (<= 3 m/s), so over 4,000 steps the
/// sum may wander by about 12 * 4000 * 1.1e-16 * 3 m/s = 1.6e-11 m/s per grain mass;
/// 1e-10 of the incident momentum (3 m/s) is that with room, and a weight applied to
/// one side of a pair only would miss by the pair's whole impulse (~1e-3 of it).
#[test]
fn momentum_is_kept_across_classes() {
    let mut w = struck_chain(5e-7);
    w.set_multirate(rates(3)).unwrap();
    let p0 = momentum(&w);
    let mut mixed_steps = 0;
    for _ in 0..4000 {
        w.step();
        if w.class_counts().iter().filter(|&&n| n > 0).count() > 1 {
            mixed_steps += 1;
        }
        let dp = momentum(&w) - p0;
        assert!(
            dp.length() <= 1e-10 * p0.length(),
            "momentum moved by {dp:?} of {p0:?}"
        );
    }
    assert!(mixed_steps > 1000, "classes mixed in {mixed_steps} steps");
    let gathers = w.multirate_gathers().unwrap();
    assert!(
        gathers < 4000 * 12,
        "some gathers were skipped: {gathers} of {}",
        4000 * 12
    );
    // The wave went through: the last grain of the chain moves.
    assert!(w.velocity(9).x > 1.0);
}

/// A column of `n` grains resting on the floor at its static overlaps and a grain
/// about to strike its top at `v` m/s, stepped at 1/40 of that contact.
fn struck_column(n: usize, v: f64) -> World {
    let p = Params {
        box_side: 0.1,
        ..Params::default()
    };
    let (r, weight) = (p.radius, p.mass * p.gravity);
    let (gg, gw) = (p.grain_grain(), p.grain_wall());
    let mut z = r - gw.static_overlap(n as f64 * weight);
    let mut pos = vec![DVec3::new(0.05, 0.05, z)];
    for k in 1..n {
        z += 2.0 * r - gg.static_overlap((n - k) as f64 * weight);
        pos.push(DVec3::new(0.05, 0.05, z));
    }
    let mut vel = vec![DVec3::ZERO; n];
    pos.push(DVec3::new(0.05, 0.05, z + 2.0 * r + 1e-5));
    vel.push(DVec3::new(0.0, 0.0, -v));
    let dt = gg.hertz_contact_time(v) / 40.0;
    World::new(Params { dt, ..p }, pos, vel).expect("valid parameters")
}

/// Runs `w` for `t` seconds; the velocities and heights of every grain then.
fn run_for(mut w: World, t: f64) -> (Vec<DVec3>, Vec<f64>) {
    let steps = (t / w.params().dt).round() as u64;
    w.run(steps);
    (w.velocities(), w.positions().iter().map(|p| p.z).collect())
}

/// (b) The struck column: its lower grains rest (a slow class) beside the fast
/// collision on top. After 2 ms (the strike and the wave down the column) the grains'
/// velocities and heights under rates match the single-rate run's. The scale of what
/// either may be off by is the single-rate step's own error, the difference between
/// dt and dt/2 (measured below); multirate steps its slow contacts at up to 8 dt, at
/// 80 steps of their own per contact or more, so its departure is held to that scale
/// (3 times the dt-to-dt/2 difference, plus 1e-6 m/s and 1e-9 m for the rounding of a
/// column whose top velocity is itself of order 1e-5 m/s while it rests). Measured on
/// 2026-12-24: dt to dt/2 2.4e-3 m/s and 2.9e-6 m, single-rate to multirate 9.0e-4 m/s
/// and 7.5e-7 m.
#[test]
fn a_struck_column_matches_the_single_rate_run() {
    let (n, v, t) = (8, 4.0, 2e-3);
    let single = run_for(struck_column(n, v), t);
    let mut fine = struck_column(n, v);
    let dt = fine.params().dt;
    fine.set_dt(dt / 2.0);
    let fine = run_for(fine, t);
    let mut multi = struck_column(n, v);
    multi.set_multirate(rates(3)).unwrap();
    // Measured: [2, 6, 1, 0] grains in classes 0-3 at the start.
    let classes = multi.class_counts();
    assert!(classes[0] < n + 1, "some grains start slow: {classes:?}");
    let multi = run_for(multi, t);
    let worst = |a: &(Vec<DVec3>, Vec<f64>), b: &(Vec<DVec3>, Vec<f64>)| {
        let dv = a.0.iter().zip(&b.0).map(|(x, y)| (*x - *y).length());
        let dz = a.1.iter().zip(&b.1).map(|(x, y)| (x - y).abs());
        (dv.fold(0.0, f64::max), dz.fold(0.0, f64::max))
    };
    let (dv_step, dz_step) = worst(&single, &fine);
    let (dv, dz) = worst(&single, &multi);
    assert!(dv <= 3.0 * dv_step + 1e-6, "velocities off by {dv:.3e} m/s");
    assert!(dz <= 3.0 * dz_step + 1e-9, "heights off by {dz:.3e} m");
    // The incident grain has rebounded (its velocity is within the bound above, as
    // every grain's).
    assert!(multi.0[n].z > 0.0);
}

/// A world with rates saved and restored steps on bit for bit.
#[test]
fn a_snapshot_with_rates_resumes_exactly() {
    let mut w = struck_chain(5e-7);
    w.set_multirate(rates(3)).unwrap();
    w.run(1003);
    let mut e = crate::store::Encoder::default();
    w.snapshot().encode(&mut e);
    let bytes = e.buf;
    let mut d = crate::store::Decoder::new(&bytes);
    let mut snap = crate::world::WorldSnapshot::decode(&mut d).unwrap();
    snap.decode_multirate(&mut d).unwrap();
    let mut back = World::restore(snap).unwrap();
    w.run(500);
    back.run(500);
    assert_eq!(w.snapshot(), back.snapshot());
}

/// The friction option and rates refuse each other.
#[test]
fn friction_and_rates_refuse_each_other() {
    use crate::model::friction::FrictionModel;
    let mut w = struck_chain(5e-7);
    w.set_friction(Some(FrictionModel::with_friction(0.3)))
        .unwrap();
    assert!(w.set_multirate(rates(2)).is_err());
    let mut w = struck_chain(5e-7);
    w.set_multirate(rates(2)).unwrap();
    assert!(w
        .set_friction(Some(FrictionModel::with_friction(0.3)))
        .is_err());
}
