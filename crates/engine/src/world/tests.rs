//! The world's own tests: ids across re-sorting, momentum, the step check, the live
//! bound, in-place list patches, and the snapshot round trip.

use super::neighbours::list_cutoff;
use super::*;

fn two_grains(v: f64) -> World {
    let p = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let r = p.radius;
    let c = DVec3::new(0.175, 0.175, 0.1);
    World::new(
        p,
        vec![c - DVec3::X * (r + 1e-4), c + DVec3::X * (r + 1e-4)],
        vec![DVec3::X * v / 2.0, -DVec3::X * v / 2.0],
    )
    .unwrap()
}

#[test]
fn ids_survive_resorting() {
    let mut w = two_grains(2.0);
    let before = w.position(0);
    w.run(10);
    assert!(w.position(0).x > before.x);
    assert!(w.position(0).x < w.position(1).x);
}

#[test]
fn momentum_is_conserved_in_a_pair_collision() {
    let mut w = two_grains(10.0);
    w.run(400);
    let p = w.velocity(0) + w.velocity(1);
    // Pair forces are equal and opposite up to rounding of ~1e-16 relative.
    assert!(p.length() < 1e-12, "{p}");
}

#[test]
fn step_check_names_step_limit_and_speed() {
    let mut w = two_grains(40.0);
    let mut p = w.params().clone();
    p.dt = 5e-6;
    w.set_params(p).unwrap();
    let e = w.check_step().unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("5.000e-6") && msg.contains("m/s"), "{msg}");
    assert!(e.limit < 1e-6 && e.speed >= 40.0);
}

/// A crowded box of grains flying at a few m/s in every direction, some asleep,
/// energy tracked: every code path a snapshot must carry.
fn busy_world() -> World {
    let p = Params {
        box_side: 0.06,
        ..Params::default()
    };
    let pos = crate::bed::random_positions(300, p.box_side, p.radius, 0.35, 7);
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut unit = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let vel = pos
        .iter()
        .map(|_| DVec3::new(unit(), unit(), unit()) * 6.0)
        .collect();
    let mut w = World::new(p, pos, vel).unwrap();
    w.track_energy(true);
    w.track_live_bound(true);
    w.set_statuses(&[
        (3, Status::Asleep),
        (50, Status::Asleep),
        (200, Status::Gone),
    ]);
    w
}

fn bits(w: &World) -> Vec<u64> {
    let mut out: Vec<u64> = (0..w.len())
        .flat_map(|id| {
            let (x, v, a) = (w.position(id), w.velocity(id), w.acceleration(id));
            [x, v, a]
                .into_iter()
                .flat_map(|q| q.to_array().map(f64::to_bits))
        })
        .collect();
    let e = w.energy();
    out.extend([
        w.time().to_bits(),
        e.dissipated.to_bits(),
        e.removed.to_bits(),
    ]);
    out
}

/// Steps `w` up to absolute step `to` with the impact's adaptive step (so the live
/// bound shapes the trajectory), waking grains 3 and 50 (asleep in [`busy_world`]) at
/// steps 400 and 1500 and putting grain 7 to sleep at 900: these patch the lists in
/// place.
fn run_with_wakes(w: &mut World, to: u64) {
    while w.counters().steps < to {
        match w.counters().steps {
            400 => w.set_statuses(&[(3, Status::Active)]),
            900 => w.set_statuses(&[(7, Status::Asleep)]),
            1500 => w.set_statuses(&[(50, Status::Active)]),
            _ => {}
        }
        adaptive_step(w);
    }
}

/// One step at the impact's adaptive step: `MIN_STEPS_PER_CONTACT` steps over the
/// contact time of the fastest live approach, at most 2e-6 s.
fn adaptive_step(w: &mut World) {
    let v = w.live_approach_speed_bound().max(1e-3);
    w.set_dt((w.grain_grain_law().hertz_contact_time(v) / MIN_STEPS_PER_CONTACT).min(2e-6));
    w.step();
}

/// The same bound from the step's end velocities (what the bound was before the
/// force pass took it on the way).
fn end_velocity_bound(w: &World) -> f64 {
    let (r, near, side) = (
        w.params.radius,
        w.params.radius + w.params.skin,
        w.params.box_side,
    );
    let mut m2 = 0.0_f64;
    for s in 0..w.grains.n_active {
        let (x, v) = (w.grains.pos[s], w.grains.vel[s]);
        if x.z < near
            || (x.z < w.params.wall_height + r
                && (x.x < near || x.y < near || side - x.x < near || side - x.y < near))
        {
            m2 = m2.max(v.length_squared());
        }
        for &t in &w.lists.list[s * w.lists.stride..s * w.lists.stride + w.lists.count[s] as usize]
        {
            m2 = m2.max((v - w.grains.vel[t as usize]).length_squared());
        }
    }
    m2.sqrt()
}

#[test]
fn the_force_pass_takes_the_live_bound_a_pass_of_its_own_gives() {
    let mut w = busy_world();
    let mut worst = 0.0_f64;
    for step in 0..1200 {
        if step == 400 {
            w.set_statuses(&[(3, Status::Active)]);
        }
        run_with_wakes(&mut w, step + 1);
        // Bit for bit: the max is exact in any order.
        assert_eq!(
            w.bound.bound2.to_bits(),
            w.bound2_pass().to_bits(),
            "step {step}"
        );
        let end = end_velocity_bound(&w);
        worst = worst.max((w.live_approach_speed_bound() - end).abs() / end);
    }
    // v_pred and the end velocity differ by dt/2 times the change in acceleration
    // over a step; with at least 30 steps per contact a step changes a contact's
    // relative velocity by at most about pi/30 of it (a half period of a stiff
    // spring over 30 steps), so the two bounds differ by less than pi/60 = 5.2 %.
    assert!(
        worst < 0.053,
        "predicted and end-velocity bounds differ by {worst}"
    );
    assert!(worst > 0.0, "the two bounds cannot be the same number");
}

/// The force passes' two compilations (`cpu::Isa`) give the same bits, frictionless
/// and frictional, over 1,500 steps of a busy world with wakes and sleeps.
/// It needs a CPU with x86-64-v3, which a test cannot ask for at compile time, so it is
/// ignored; `.ci/run` runs it where `/proc/cpuinfo` lists the features.
#[test]
#[ignore = "needs an x86-64-v3 CPU (avx2, fma, bmi1, bmi2, lzcnt, popcnt); run with --ignored on one"]
fn both_compilations_of_the_force_passes_give_the_same_bits() {
    assert_eq!(
        Isa::detect(),
        Isa::V3,
        "this CPU has no x86-64-v3: only one compilation can run"
    );
    for friction in [None, Some(FrictionModel::with_friction(0.5))] {
        let [baseline, v3] = [Isa::Baseline, Isa::V3].map(|isa| {
            let mut w = busy_world();
            w.isa = isa;
            w.set_friction(friction).unwrap();
            run_with_wakes(&mut w, 1500);
            bits(&w)
        });
        assert!(
            baseline == v3,
            "friction {friction:?}: the compilations differ"
        );
    }
}

/// Every active row names exactly the live grains within the cutoff of the row's
/// grain at the build positions, every sleeper is within half the skin of its build
/// position, and every contact of an active grain is in its row.
fn assert_lists_are_a_build(w: &World) {
    let cutoff = list_cutoff(&w.params);
    let built = |t: usize| w.lists.anchor[t];
    for t in w.grains.n_active..w.lists.members.len() {
        assert_eq!(w.grains.status[t], Status::Asleep);
        assert!((w.grains.pos[t] - built(t)).length() <= 0.5 * w.params.skin);
    }
    for s in 0..w.grains.n_active {
        let row = &w.lists.list[s * w.lists.stride..s * w.lists.stride + w.lists.count[s] as usize];
        let mut got: Vec<u32> = row.iter().map(|&t| w.grains.ids[t as usize]).collect();
        got.sort_unstable();
        let want: Vec<u32> = (0..w.len())
            .filter(|&t| {
                t != s
                    && w.grains.status[t] != Status::Gone
                    && (built(t) - built(s)).length_squared() < cutoff * cutoff
            })
            .map(|t| w.grains.ids[t])
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        assert_eq!(got, want, "row of grain {}", w.grains.ids[s]);
        let asleep = row
            .iter()
            .filter(|&&t| w.grains.status[t as usize] == Status::Asleep);
        assert_eq!(
            w.lists.sleepers[s] as usize,
            asleep.count(),
            "sleepers of {}",
            w.grains.ids[s]
        );
    }
    for c in w.contacts() {
        let Some(b) = c.partner else { continue };
        for (a, b) in [(c.grain, b), (b, c.grain)] {
            let s = w.slot(a);
            if s < w.grains.n_active {
                let row = &w.lists.list[s * w.lists.stride..][..w.lists.count[s] as usize];
                assert!(
                    row.contains(&(w.slot(b) as u32)),
                    "contact {a}-{b} not listed"
                );
            }
        }
    }
}

#[test]
fn wakes_patch_the_lists_in_place_into_what_a_build_gives() {
    let mut w = busy_world();
    let sleepers: Vec<(usize, Status)> = (0..300)
        .filter(|&i| i % 3 == 0 && i != 200)
        .map(|i| (i, Status::Asleep))
        .collect();
    w.set_statuses(&sleepers);
    w.run(40);
    let builds = w.counters().list_builds;
    // One at a time, then a batch; a wake can swap with a sleeper in its own row.
    w.set_statuses(&[(3, Status::Active)]);
    assert_lists_are_a_build(&w);
    w.set_statuses(&[
        (30, Status::Active),
        (60, Status::Active),
        (93, Status::Active),
    ]);
    assert_lists_are_a_build(&w);
    // The woken grain's slot partner (the first sleeper) is in its own row.
    let q = w.grains.n_active;
    let cutoff = list_cutoff(&w.params);
    let beside = (q + 1..w.len())
        .find(|&t| {
            w.grains.status[t] == Status::Asleep
                && (w.grains.pos[t] - w.grains.pos[q]).length() < cutoff
        })
        .expect("a sleeper beside the first sleeper");
    w.set_statuses(&[(w.grains.ids[beside] as usize, Status::Active)]);
    assert_lists_are_a_build(&w);
    assert_eq!(w.counters().list_builds, builds, "a wake must not rebuild");
    for id in [3, 30, 60, 93] {
        assert_eq!(w.status(id), Status::Active);
    }
    // Sleeps: the last active grain, one in the middle, a batch mixing both kinds.
    let last = w.grains.ids[w.grains.n_active - 1] as usize;
    w.set_statuses(&[(last, Status::Asleep)]);
    assert_lists_are_a_build(&w);
    let mid = w.grains.ids[w.grains.n_active / 2] as usize;
    w.set_statuses(&[(mid, Status::Asleep)]);
    assert_lists_are_a_build(&w);
    w.set_statuses(&[
        (1, Status::Asleep),
        (3, Status::Asleep),
        (9, Status::Active),
    ]);
    assert_lists_are_a_build(&w);
    assert_eq!(w.counters().list_builds, builds, "a sleep must not rebuild");
    // The skin criterion still holds: keep stepping, waking and putting to sleep,
    // sleepers waking again from where they fell asleep.
    for k in 0..20 {
        w.run(25);
        w.set_statuses(&[(6 + 9 * k, Status::Active), (2 + 3 * k, Status::Asleep)]);
        assert_lists_are_a_build(&w);
        w.run(5);
        w.set_statuses(&[(2 + 3 * k, Status::Active)]);
        assert_lists_are_a_build(&w);
    }
}

#[test]
fn a_restored_snapshot_continues_bit_for_bit() {
    let total = 3000;
    let mut straight = busy_world();
    run_with_wakes(&mut straight, total);
    let builds = straight.counters().list_builds;
    assert!(builds > 5, "the scene must rebuild its lists ({builds})");
    // Cut at the start, mid-way between list builds, after a wake or a sleep, late.
    for cut in [0, 401, 777, 901, 2001] {
        let mut w = busy_world();
        run_with_wakes(&mut w, cut);
        let mut e = crate::store::Encoder::default();
        w.snapshot().encode(&mut e);
        drop(w);
        let mut d = crate::store::Decoder::new(&e.buf);
        let snap = WorldSnapshot::decode(&mut d).unwrap();
        d.finish().unwrap();
        let mut resumed = World::restore(snap).unwrap();
        run_with_wakes(&mut resumed, total);
        assert_eq!(bits(&resumed), bits(&straight), "cut at step {cut}");
        assert_eq!(resumed.counters(), straight.counters(), "cut at step {cut}");
    }
}

/// A loose heap of 200 slow grains and two grains in flight well above it: one
/// rising at 10 m/s (a rebound), one falling at 3 m/s onto the heap.
fn heap_and_flyers(clearance: bool) -> World {
    let p = Params {
        box_side: 0.06,
        ..Params::default()
    };
    let mut pos = crate::bed::random_positions(200, p.box_side, p.radius, 0.35, 11);
    let top = pos.iter().map(|x| x.z).fold(0.0, f64::max);
    let mut vel: Vec<DVec3> = pos
        .iter()
        .enumerate()
        .map(|(i, _)| DVec3::new(0.1, -0.2, 0.1) * ((i % 5) as f64 - 2.0))
        .collect();
    pos.extend([
        DVec3::new(0.015, 0.015, top + 0.06),
        DVec3::new(0.045, 0.045, top + 0.02),
    ]);
    vel.extend([DVec3::new(0.0, 0.0, 10.0), DVec3::new(0.5, 0.0, -3.0)]);
    let mut w = World::new(p, pos, vel).unwrap();
    w.track_live_bound(true);
    w.set_clearance_budgets(clearance);
    w
}

/// Steps `w` to absolute step `to` at the impact's adaptive step.
fn run_adaptive(w: &mut World, to: u64, mut after_step: impl FnMut(&World)) {
    while w.counters().steps < to {
        adaptive_step(w);
        after_step(w);
    }
}

/// With clearance budgets a grain far from the others rebuilds the lists only after
/// half its clearance, and still every contact is listed at every step, the falling
/// grain's landing on the heap included.
#[test]
fn clearance_budgets_spare_rebuilds_and_keep_every_contact_listed() {
    let mut on = heap_and_flyers(true);
    let rising = on.slot(200);
    assert!(
        on.lists.drift_scale[rising] < 0.01,
        "the flyer's budget is {} of half the skin",
        on.lists.drift_scale[rising].sqrt().recip()
    );
    let steps = 12_000;
    run_adaptive(&mut on, steps, assert_lists_are_a_build);
    let mut off = heap_and_flyers(false);
    run_adaptive(&mut off, steps, |_| {});
    let (b_on, b_off) = (on.counters().list_builds, off.counters().list_builds);
    // The rising grain alone moves half the skin every 50 us at 10 m/s: about 400
    // rebuilds over the 19 ms these steps cover (367 here); with its budget of up to
    // 1.8 cm the heap's own motion sets most of the rest (79 here).
    assert!(b_off > 200, "half-skin rebuilds: {b_off}");
    assert!(
        b_on * 4 < b_off,
        "rebuilds {b_on} with budgets, {b_off} without"
    );
    // The falling grain has landed (the test covered its arrival).
    assert!(on.velocity(201).z > -2.9, "{}", on.velocity(201));
}

/// A world on clearance budgets, restored from its snapshot (which does not hold them)
/// and given them again, continues bit for bit.
#[test]
fn a_restored_world_on_clearance_budgets_continues_bit_for_bit() {
    let total = 4000;
    let mut straight = heap_and_flyers(true);
    run_adaptive(&mut straight, total, |_| {});
    for cut in [0, 1001, 2500] {
        let mut w = heap_and_flyers(true);
        run_adaptive(&mut w, cut, |_| {});
        let mut e = crate::store::Encoder::default();
        w.snapshot().encode(&mut e);
        let mut d = crate::store::Decoder::new(&e.buf);
        let mut resumed = World::restore(WorldSnapshot::decode(&mut d).unwrap()).unwrap();
        resumed.set_clearance_budgets(true);
        run_adaptive(&mut resumed, total, |_| {});
        assert_eq!(bits(&resumed), bits(&straight), "cut at step {cut}");
        assert_eq!(resumed.counters(), straight.counters(), "cut at step {cut}");
    }
}

/// Grains meeting on clearance budgets are listed before they touch: one falling at 3
/// m/s onto one resting on the floor, and two flying head-on at 3 m/s each. Budgets
/// of 1.5 times half the clearance let the head-on pair meet unlisted, and so does a
/// cell of one grain taken for empty (the cell bound on the clearance is loose by up
/// to an edge, so a factor of 2 is not caught here).
#[test]
fn grains_meeting_on_clearance_budgets_are_listed_before_they_touch() {
    let p = Params {
        box_side: 0.1,
        ..Params::default()
    };
    let r = p.radius;
    let falling = (
        [DVec3::new(0.05, 0.05, r), DVec3::new(0.05, 0.05, r + 0.03)],
        [DVec3::ZERO, -3.0 * DVec3::Z],
    );
    let head_on = (
        [DVec3::new(0.036, 0.05, 0.08), DVec3::new(0.064, 0.05, 0.08)],
        [3.0 * DVec3::X, -3.0 * DVec3::X],
    );
    for (name, (pos, vel)) in [("falling", falling), ("head-on", head_on)] {
        let mut w = World::new(p.clone(), pos.to_vec(), vel.to_vec()).unwrap();
        w.track_live_bound(true);
        w.set_clearance_budgets(true);
        assert!(
            w.lists.drift_scale[0].max(w.lists.drift_scale[1]) < 1.0,
            "{name}"
        );
        let mut touched = false;
        run_adaptive(&mut w, 8_000, |w| {
            touched |= w.contacts().iter().any(|c| c.partner.is_some());
            assert_lists_are_a_build(w);
        });
        assert!(touched, "{name}: the grains must meet");
    }
}

/// A world of another normal law names it in its snapshot and resumes under it bit for
/// bit; the paper's snapshot bytes do not change with the seam (the law is named only
/// when it is not the paper's).
#[test]
fn a_hooke_snapshot_names_its_law_and_resumes_bit_for_bit() {
    use crate::model::contact::NormalModel;
    use crate::store::{Decoder, Encoder};
    let hooke = NormalModel::Hooke { stiffness: 1e6 };
    let mut w = busy_world();
    let paper = {
        let mut e = Encoder::default();
        w.snapshot().encode(&mut e);
        e.buf
    };
    w.set_normal_model(hooke).unwrap();
    w.run(200);
    let mut e = Encoder::default();
    w.snapshot().encode(&mut e);
    // The tag and the stiffness follow the paper's layout.
    assert!(e.buf.len() > paper.len());
    let mut d = Decoder::new(&e.buf);
    let mut resumed =
        World::restore(WorldSnapshot::decode_with(&mut d, false, true).unwrap()).unwrap();
    d.finish().unwrap();
    assert_eq!(resumed.normal_model(), hooke);
    w.run(300);
    resumed.run(300);
    assert!(
        bits(&w) == bits(&resumed),
        "the resumed Hooke world drifted"
    );
}

/// The grains `for_each_active_reaching(z_min)` visits, by id.
fn reaching(w: &World, z_min: f64) -> Vec<usize> {
    let mut seen = Vec::new();
    w.for_each_active_reaching(z_min, |id, _, _, _| seen.push(id));
    seen
}

/// The active grains in chunks of slots that hold one at or above `z_min`.
fn chunks_reaching(w: &World, z_min: f64) -> usize {
    let (g, na) = (&w.grains, w.grains.n_active);
    (0..na.div_ceil(CHUNK))
        .map(|c| c * CHUNK..((c + 1) * CHUNK).min(na))
        .filter(|slots| slots.clone().any(|s| g.pos[s].z >= z_min))
        .map(|slots| slots.len())
        .sum()
}

/// Over a falling column of 2,000 grains, with sleeps between steps (patches that
/// move slots), the visit passes over exactly the chunks wholly below z_min; right
/// after a status change it visits every active grain.
#[test]
fn the_reaching_visit_skips_only_chunks_below_its_height() {
    let p = Params {
        box_side: 0.1,
        ..Params::default()
    };
    // A loose fill: random placement jams well below close packing.
    let pos = crate::bed::random_positions(2000, p.box_side, p.radius, 0.2, 11);
    let z_min = 0.8 * pos.iter().fold(0.0_f64, |m, x| m.max(x.z));
    let vel = vec![DVec3::ZERO; pos.len()];
    let mut w = World::new(p, pos, vel).unwrap();
    let mut skipped = 0;
    for step in 0..300 {
        w.step();
        let seen = reaching(&w, z_min);
        let mut high = Vec::new();
        w.for_each_active(|id, x, _, _| {
            if x.z >= z_min {
                high.push(id);
            }
        });
        assert!(high.iter().all(|id| seen.contains(id)), "step {step}");
        assert_eq!(seen.len(), chunks_reaching(&w, z_min), "step {step}");
        skipped += w.active_len() - seen.len();
        if step % 50 == 25 {
            w.set_statuses(&[(step, Status::Asleep)]);
            assert_eq!(reaching(&w, z_min).len(), w.active_len(), "step {step}");
        }
    }
    // Four chunks of 512 slots sorted by cell (z slowest): the lowest lie wholly below
    // until sleeps swap high slots into them.
    assert!(skipped > 300 * CHUNK / 2, "only {skipped} visits skipped");
}
