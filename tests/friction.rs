//! The tangential-contact option on a small bed: an impact with it saved and resumed
//! mid-splash is bit-identical to one never stopped, on any thread count, and it is a
//! different impact from the frictionless one on the same seed.

use crate::common::{run_with_resumes, small_bed, small_bed_with, temp_dir};

use glam::DVec3;
use splash::impact::{self, ImpactOptions, ImpactRun};
use splash::model::friction::FrictionModel;
use splash::world::{in_pool, World};

fn frictional_options() -> ImpactOptions {
    let mut opts = ImpactOptions::new(25.0, 40.0, 3);
    opts.max_time = 0.02;
    opts.model = Some(FrictionModel::with_friction(0.5));
    opts
}

#[test]
fn a_frictional_impact_resumes_bit_for_bit_on_any_thread_count() {
    let b = small_bed();
    let opts = frictional_options();
    let (want, want_frames, _) = impact::run_impact(&b, &opts);
    assert!(want.steps > 2000, "a busy impact: {want:?}");
    let (two, _, _) = in_pool(2, || impact::run_impact(&b, &opts)).unwrap();
    assert_eq!(two, want, "two threads");
    let dir = temp_dir("friction-state");
    let path = dir.join("impact.state");
    let cuts = [want.steps / 3, want.steps / 2, 2 * want.steps / 3];
    let (got, got_frames) = run_with_resumes(&b, &opts, &cuts, &path);
    assert_eq!(got, want);
    assert!(got_frames == want_frames, "frames differ");
    // A frictionless state is not a frictional impact's, and the reverse.
    let frictionless = ImpactOptions {
        model: None,
        ..opts.clone()
    };
    let err = ImpactRun::resume(&b, &frictionless, &ImpactRun::new(&b, &opts).save())
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("other options"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn friction_changes_the_impact() {
    let b = small_bed();
    let opts = frictional_options();
    let (with, _, _) = impact::run_impact(&b, &opts);
    let without = ImpactOptions {
        model: None,
        ..opts.clone()
    };
    let (plain, _, _) = impact::run_impact(&b, &without);
    assert!(with.impact_time.is_some());
    assert_ne!(with.ejections, plain.ejections);
}

#[test]
fn the_frictional_pass_keeps_the_live_bound_the_adaptive_step_reads() {
    use glam::DVec3;
    use splash::world::World;
    // Two grains closing at 3 m/s, the option on, the bound tracked: after their
    // collision (about 100 steps) the tracked bound is the one a pass of its own takes,
    // the relative speed after the rebound, e = 0.9 of 3 m/s.
    let p = splash::model::Params {
        gravity: 0.0,
        ..Default::default()
    };
    let c = DVec3::splat(0.1);
    let pos = vec![c, c + DVec3::X * (2.0 * p.radius + 2e-4)];
    let vel = vec![DVec3::X * 1.5, -DVec3::X * 1.5];
    let mut w = World::new(p, pos, vel).unwrap();
    w.set_friction(Some(FrictionModel::with_friction(0.5)))
        .unwrap();
    w.track_live_bound(true);
    w.run(400);
    let tracked = w.live_approach_speed_bound();
    w.track_live_bound(false);
    assert_eq!(tracked, w.live_approach_speed_bound());
    // e = 0.9 to the step's accuracy (1e-3, as the head-on cases).
    assert!((tracked - 2.7).abs() < 3e-3, "{tracked}");
}

#[test]
fn the_frictional_pass_is_bit_identical_on_any_thread_count() {
    use glam::DVec3;
    use splash::world::World;
    // 1600 grains (above the serial threshold of 1024 active grains, so the pass runs
    // in parallel chunks), a loose sheared lattice dropping onto the floor: contacts
    // with the floor and between grains, sliding and sticking.
    let p = splash::model::Params::default();
    let d = 2.0 * p.radius;
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    for k in 0..1600 {
        let (i, j, l) = (k % 20, (k / 20) % 20, k / 400);
        pos.push(DVec3::new(
            0.05 + i as f64 * 1.02 * d + 0.3 * d * l as f64,
            0.05 + j as f64 * 1.02 * d,
            p.radius * 1.01 + l as f64 * 0.99 * d,
        ));
        vel.push(DVec3::new(0.5 * (j as f64 - 10.0) / 10.0, 0.0, -0.5));
    }
    let run = |threads: usize| {
        in_pool(threads, || {
            let mut w = World::new(p.clone(), pos.clone(), vel.clone()).unwrap();
            w.set_friction(Some(FrictionModel::with_friction(0.5)))
                .unwrap();
            w.run(300);
            let bits = |v: Vec<DVec3>| -> Vec<[u64; 3]> {
                v.iter().map(|x| x.to_array().map(f64::to_bits)).collect()
            };
            let spins: Vec<DVec3> = (0..w.len()).map(|id| w.angular_velocity(id)).collect();
            (bits(w.positions()), bits(w.velocities()), bits(spins))
        })
        .unwrap()
    };
    let one = run(1);
    assert!(one
        .2
        .iter()
        .any(|w| w.iter().any(|&b| f64::from_bits(b) != 0.0)));
    assert!(one == run(2), "two threads differ from one");
}

/// The largest net force on a grain of `world` over its weight.
fn worst_imbalance(world: &World) -> f64 {
    let g = world.params().gravity;
    let mut worst: f64 = 0.0;
    world.for_each_active(|_, _, _, a| {
        worst = worst.max((a + DVec3::new(0.0, 0.0, g)).length() / g - 1.0)
    });
    worst
}

#[test]
fn a_bed_poured_with_friction_starts_held_by_its_springs() {
    let model = FrictionModel::with_friction(0.5);
    let bed = small_bed_with(Some(model));
    let state = bed
        .friction
        .as_ref()
        .expect("a frictional pour keeps its springs");
    let springs_per_grain = state.springs.len() as f64 / bed.positions.len() as f64;
    let start = |springs: bool| {
        let mut w = World::new(
            bed.params.clone(),
            bed.positions.clone(),
            bed.velocities.clone(),
        )
        .unwrap();
        if springs {
            w.set_friction_state(model, state).unwrap();
        } else {
            w.set_friction(Some(model)).unwrap();
        }
        worst_imbalance(&w)
    };
    let (held, dropped) = (start(true), start(false));
    // Every grain rests on the floor or on neighbours: about 4 springs a grain
    // (3.9 measured on 2026-12-18), not a few stray contacts.
    assert!(springs_per_grain > 2.0, "{springs_per_grain}");
    // Loaded with its springs, no grain feels a net force above its weight (0.47 of
    // it measured: the ringing the settling criterion leaves); started without them,
    // the packing is far from equilibrium (35.6 weights measured) and would slide.
    assert!(held < 1.0, "{held}");
    assert!(dropped > 10.0 * held, "held {held}, dropped {dropped}");
}
