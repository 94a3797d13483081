//! One impact on a small bed: launch geometry, detection and the record's invariants.

use crate::common::{run_with_resumes, small_bed, temp_dir};
use glam::DVec3;

use splash::impact::{self, ImpactOptions, Shortcuts};

#[test]
fn launch_follows_the_paper() {
    let b = small_bed();
    let opts = ImpactOptions::new(25.0, 40.0, 9);
    let s = impact::launch(&b, &opts, b.positions.len() as u32);
    let r = b.params.radius;
    let c = 0.5 * b.params.box_side;
    // Collision point inside the incident circle (3 d).
    assert!((s.collision_point[0] - c).hypot(s.collision_point[1] - c) <= 6.0 * r);
    // A ballistic flight from the start drops 2r over t_c (paper's formula), to z_b at x_c.
    let g = b.params.gravity;
    let v0 = DVec3::from(s.start_velocity);
    let x0 = DVec3::from(s.start_position);
    let x = x0 + v0 * s.t_c + 0.5 * DVec3::new(0.0, 0.0, -g) * s.t_c * s.t_c;
    // The launch is solved backwards from these formulas: positions of 0.1 m agree to
    // rounding (an ulp is 1.4e-17 m), and 1e-12 m leaves the solver's steps room.
    assert!((x.x - s.collision_point[0]).abs() < 1e-12);
    assert!((x.z - s.z_b).abs() < 1e-12, "{} vs {}", x.z, s.z_b);
    assert!((s.z_th - s.surface - 2.0 * r).abs() < 1e-15);
    // The same seed gives the same launch; another seed another point.
    assert_eq!(impact::launch(&b, &opts, 0), impact::launch(&b, &opts, 0));
    let other = ImpactOptions::new(25.0, 40.0, 10);
    assert_ne!(
        impact::launch(&b, &other, 0).collision_point,
        s.collision_point
    );
}

#[test]
fn a_head_on_impact_ejects_and_records_consistently() {
    let b = small_bed();
    let mut opts = ImpactOptions::new(25.0, 90.0, 2);
    opts.max_time = 0.02;
    for shortcuts in [Shortcuts::default_mode(), Shortcuts::reference()] {
        opts.shortcuts = shortcuts;
        let (rec, frames, _) = impact::run_impact(&b, &opts);
        assert!(
            rec.impact_time.is_some(),
            "the incident grain must hit the bed"
        );
        assert!(!rec.ejections.is_empty(), "a 25 m/s impact ejects grains");
        // Every ejection crosses z_th upward at its recorded time.
        for e in &rec.ejections {
            assert!((e.position[2] - rec.setup.z_th).abs() < 1e-9);
            assert!(e.velocity[2] > 0.0);
            assert!(e.time >= rec.impact_time.unwrap());
        }
        // Ejected grains are ejected once and are bed grains.
        let mut ids: Vec<u32> = rec.ejections.iter().map(|e| e.grain).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), rec.ejections.len());
        assert!(ids.iter().all(|&i| i != rec.setup.incident_grain));
        // Frames every sample interval (0.5 ms over 20 ms), from launch, holding the
        // incident grain until it leaves the small box over a wall.
        assert!(frames.len() >= 40);
        assert!(frames[0].grains.contains(&rec.setup.incident_grain));
        let last_with = frames
            .iter()
            .rposition(|f| f.grains.contains(&rec.setup.incident_grain));
        assert!(frames[..=last_with.unwrap()]
            .iter()
            .all(|f| f.grains.contains(&rec.setup.incident_grain)));
    }
}

/// An impact saved at any step (through a state file) and resumed, once or many
/// times, gives exactly the record and frames of an uninterrupted run.
#[test]
fn an_impact_saved_and_resumed_anywhere_is_bit_identical() {
    use splash::impact::ImpactRun;
    let b = small_bed();
    let mut opts = ImpactOptions::new(25.0, 40.0, 3);
    opts.max_time = 0.02;
    let (want, want_frames, _) = impact::run_impact(&b, &opts);
    assert!(
        want.ejections.len() > 2 && want.steps > 2000,
        "a busy impact: {want:?}"
    );
    let path = temp_dir("impact-state").join("impact.state");
    // Cut early (before the hit), mid-splash, and every 997 steps in one run.
    for cuts in [
        vec![40],
        vec![want.steps / 2],
        (1..want.steps / 997).map(|k| k * 997).collect(),
    ] {
        let (got, got_frames) = run_with_resumes(&b, &opts, &cuts, &path);
        assert_eq!(got, want, "cuts {cuts:?}");
        assert!(got_frames == want_frames, "frames differ, cuts {cuts:?}");
    }
    // A state saved for other options is refused, naming the options.
    let run = ImpactRun::new(&b, &opts);
    let other = ImpactOptions::new(25.0, 40.0, 4);
    let err = ImpactRun::resume(&b, &other, &run.save())
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("other options"), "{err}");
}

/// The hard case on a small bed: 40 m/s head-on in the default (accelerated) mode
/// closes its energy budget, keeps overlaps small and loses no grain through the floor
/// or a wall.
#[test]
fn a_40_m_s_head_on_impact_passes_its_audit() {
    let b = small_bed();
    let mut opts = ImpactOptions::new(40.0, 90.0, 1);
    opts.max_time = 0.02;
    let mut run = impact::ImpactRun::new(&b, &opts);
    run.enable_audit();
    let rule = run.run_to_end();
    let a = run.audit().unwrap().clone();
    let (rec, _, _) = run.finish(rule);
    assert!(rec.impact_time.is_some() && a.checks > 100, "{a:?}");
    // The bounds: budget within 1e-3 of E_I (the integrator's error at the
    // default's 40 steps per live contact is ~1.7e-4 a contact, see `validate`; the
    // paper-size hard cases close to 6.6e-4 at most), overlaps under 10 % of r
    // (a 40 m/s Hertz contact peaks near 6 %), nothing through the floor or a wall.
    assert!(a.energy_error_max < 1e-3, "{a:?}");
    assert!(a.max_overlap_over_r < 0.1, "{a:?}");
    assert_eq!(a.tunnelled, 0, "{a:?}");
}

/// The reach rule ends an impact once no grain can still reach z_th. Run on to the cap
/// past it (`Shortcuts::run_on`), the record notes when the rule found the impact spent,
/// and no ejection comes after. The watch survives a save and resume.
#[test]
fn the_reach_rule_ends_an_impact_once_no_grain_can_reach_z_th() {
    use splash::impact::record::{ImpactRecord, StopRule};
    use splash::impact::StopRuleKind;
    let b = small_bed();
    // 5 m/s head-on: in the small box, faster ejecta bounce between the walls to the
    // cap, and so do some of these (a grain in flight may still land and splash): the
    // first seed whose impact the rule ends before the cap.
    let (mut opts, reach) = (3..9)
        .find_map(|seed| {
            let mut opts = ImpactOptions::new(5.0, 90.0, seed);
            opts.max_time = 0.2;
            let (reach, _, _) = impact::run_impact(&b, &opts);
            (reach.end_time < opts.max_time).then_some((opts, reach))
        })
        .expect("the reach rule ends one of six impacts before the cap");
    assert_eq!(opts.shortcuts.stop_rule, StopRuleKind::Reach);
    assert_eq!(reach.stop_rule, StopRule::Settled);
    assert_eq!(reach.run_on, None, "only a run-on impact records the watch");

    opts.shortcuts.run_on = true;
    let (on, _, _) = impact::run_impact(&b, &opts);
    assert_eq!(on.stop_rule, StopRule::TimeCap);
    // The cap is found at the first check past it: checks come every 5e-5 s.
    assert!(
        on.end_time >= opts.max_time && on.end_time < opts.max_time + 1e-4,
        "{}",
        on.end_time
    );
    let watch = on.run_on.expect("a run-on impact records the watch");
    let spent = watch
        .spent_s
        .expect("the reach rule finds the impact spent");
    assert!(spent < on.end_time);
    assert!(on.ejections.iter().all(|e| e.time <= spent), "{on:?}");
    // Until the reach rule first finds the bed quiet (and starts to put it to sleep),
    // both runs are one run.
    let quiet = watch.bed_quiet_s.unwrap();
    assert!(quiet <= spent);
    assert_eq!(reach.impact_time, on.impact_time);
    let before = |r: &ImpactRecord| -> Vec<_> {
        r.ejections
            .iter()
            .filter(|e| e.time <= quiet)
            .copied()
            .collect()
    };
    assert_eq!(before(&reach), before(&on));
    // Saved before and after the watch found the impact spent, and resumed: the same
    // record, watch included.
    let path = temp_dir("run-on-state").join("impact.state");
    let cuts = [on.steps / 5, on.steps - 100];
    let (again, _) = run_with_resumes(&b, &opts, &cuts, &path);
    assert_eq!(again, on);

    // On the richest neighbour's energy the bed can rise on no more than on the
    // pooled energy, and both runs are one run until the first finds it quiet: the
    // richest finds it quiet no later.
    opts.shortcuts.reach_energy = splash::impact::ReachEnergy::Richest;
    let (richest, _, _) = impact::run_impact(&b, &opts);
    let richest = richest.run_on.unwrap().bed_quiet_s.unwrap();
    assert!(richest <= quiet, "richest {richest} pooled {quiet}");
}
