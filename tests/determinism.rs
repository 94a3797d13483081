//! Same job, same bits: a splash on a bed big enough to use several parallel work
//! items gives bit-identical states on 1 and 2 threads.

use glam::DVec3;
use splash::bed::fcc_positions;
use splash::model::Params;
use splash::world::World;

/// A 25 m/s splash into ~1,300 grains (three parallel chunks of 512), 1 ms.
fn splash_state(threads: usize) -> (Vec<DVec3>, Vec<DVec3>, f64) {
    let params = Params {
        box_side: 0.10,
        ..Params::default()
    };
    let pos = fcc_positions(12, params.box_side, params.radius);
    assert!(pos.len() > 1024, "the bed must exercise the parallel path");
    let top = pos.iter().map(|p| p.z).fold(0.0, f64::max);
    let n = pos.len();
    let mut w = World::new(params.clone(), pos, vec![DVec3::ZERO; n]).unwrap();
    w.add_grain(
        DVec3::new(0.05, 0.05, top + 2.0 * params.radius + 1e-4),
        DVec3::new(5.0, 0.0, -25.0),
    );
    w.track_energy(true);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| w.run(2000));
    (w.positions(), w.velocities(), w.energy().total())
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let (p1, v1, e1) = splash_state(1);
    let (p2, v2, e2) = splash_state(2);
    // Bitwise, not approximate: any reordering of a float sum would show here.
    let bits = |v: &[DVec3]| {
        v.iter()
            .flat_map(|d| d.to_array().map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&p1), bits(&p2));
    assert_eq!(bits(&v1), bits(&v2));
    assert_eq!(e1.to_bits(), e2.to_bits());
    // And the splash did something: the incident grain moved the bed.
    assert!(v1.iter().filter(|v| v.length() > 1e-3).count() > 10);
}
