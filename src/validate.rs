//! Hard-case physics checks of the engine against analytic Hertz results.
//!
//! `splash validate` runs [`run_all`] at full size; `cargo test` runs the same cases at
//! [`Size::Quick`]. Each case reports measured, expected, tolerance and pass.

pub mod friction;
pub mod hooke;
pub mod mixed;
pub mod rolling;

use crate::bed::{self, PourOptions};
use crate::model::contact::{Arithmetic, NormalModel};
use crate::model::{restitution_for_alpha, Params};
use crate::world::{World, MIN_STEPS_PER_CONTACT};
use glam::DVec3;
use serde::Serialize;

/// How a case compares its measurement with the expected value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Check {
    /// |measured - expected| <= tolerance.
    Within,
    /// |measured - expected| <= tolerance * |expected|.
    WithinRelative,
    /// measured <= expected + tolerance.
    AtMost,
    /// measured >= expected - tolerance.
    AtLeast,
}

/// One validated case.
#[derive(Clone, Debug, Serialize)]
pub struct Case {
    pub name: String,
    pub measured: f64,
    pub expected: f64,
    pub tolerance: f64,
    pub check: Check,
    pub pass: bool,
    /// Unit or remark, for the table.
    pub note: String,
}

impl Case {
    pub fn new(
        name: impl Into<String>,
        measured: f64,
        expected: f64,
        tolerance: f64,
        check: Check,
        note: impl Into<String>,
    ) -> Case {
        let pass = measured.is_finite()
            && match check {
                Check::Within => (measured - expected).abs() <= tolerance,
                Check::WithinRelative => (measured - expected).abs() <= tolerance * expected.abs(),
                Check::AtMost => measured <= expected + tolerance,
                Check::AtLeast => measured >= expected - tolerance,
            };
        Case {
            name: name.into(),
            measured,
            expected,
            tolerance,
            check,
            pass,
            note: note.into(),
        }
    }
}

/// Problem sizes: `Full` for `splash validate`, `Quick` for `cargo test`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    Quick,
    Full,
}

/// Which partner a head-on collision is against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Partner {
    Grain,
    Wall,
}

impl Partner {
    fn label(self) -> &'static str {
        match self {
            Partner::Grain => "grain-grain",
            Partner::Wall => "grain-wall",
        }
    }
}

/// What one head-on collision produced.
#[derive(Clone, Copy, Debug)]
pub struct Collision {
    /// Separation speed / approach speed.
    pub restitution: f64,
    /// Time between the interpolated contact and separation crossings (s).
    pub contact_time: f64,
    /// Largest overlap seen at a step (m).
    pub max_overlap: f64,
    /// Kinetic energy after / before.
    pub energy_ratio: f64,
}

/// A head-on collision at approach speed `v`, without gravity, with or without the
/// damping of Eq. (4). Grain-grain: two free grains meeting at +-v/2; grain-wall: one
/// grain moving onto the floor.
/// `phase` in [0, 1) shifts the start by that fraction of a step's travel, so the
/// contact begins at another point inside a step.
pub fn head_on(partner: Partner, v: f64, dt: f64, damped: bool, phase: f64) -> Collision {
    head_on_law(NormalModel::HertzTsuji, partner, v, dt, damped, phase)
}

/// [`head_on`] under the normal law `normal`.
pub fn head_on_law(
    normal: NormalModel,
    partner: Partner,
    v: f64,
    dt: f64,
    damped: bool,
    phase: f64,
) -> Collision {
    head_on_in(Arithmetic::F64, normal, partner, v, dt, damped, phase)
}

/// [`head_on_law`] with grain-grain contacts in `arithmetic`.
pub fn head_on_in(
    arithmetic: Arithmetic,
    normal: NormalModel,
    partner: Partner,
    v: f64,
    dt: f64,
    damped: bool,
    phase: f64,
) -> Collision {
    let params = Params {
        gravity: 0.0,
        dt,
        ..Params::default()
    };
    let r = params.radius;
    let c = DVec3::splat(0.5 * params.box_side);
    // Start 1e-3 of a contact duration's travel apart, so the approach is short.
    let gap = (0.02 * v * 1e-4).max(2.0 * dt * v) + phase * v * dt;
    let (pos, vel) = match partner {
        Partner::Grain => (
            vec![
                c - DVec3::X * (r + gap / 2.0),
                c + DVec3::X * (r + gap / 2.0),
            ],
            vec![DVec3::X * v / 2.0, -DVec3::X * v / 2.0],
        ),
        Partner::Wall => (vec![DVec3::new(c.x, c.y, r + gap)], vec![-DVec3::Z * v]),
    };
    let ke0 = 0.5 * params.mass * vel.iter().map(|v| v.length_squared()).sum::<f64>();
    let mut w = World::new(params.clone(), pos, vel).expect("valid parameters");
    w.set_normal_model(normal).expect("a valid normal law");
    w.set_damping(damped);
    w.set_contact_arithmetic(arithmetic);
    let overlap = |w: &World| match partner {
        Partner::Grain => 2.0 * r - (w.position(1) - w.position(0)).length(),
        Partner::Wall => r - w.position(0).z,
    };
    let mut prev = overlap(&w);
    let (mut t_in, mut t_out) = (None, None);
    let mut max_overlap = 0.0_f64;
    // The grain-grain contact is the shorter; 20 of them cover the wall's too.
    let limit = (40.0 * w.contact_time(v) / dt) as u64 + 1000;
    for _ in 0..limit {
        w.step();
        let now = overlap(&w);
        max_overlap = max_overlap.max(now);
        // Crossings of zero overlap, interpolated linearly inside the step.
        let t_cross = w.time() - dt * now / (now - prev);
        if prev <= 0.0 && now > 0.0 && t_in.is_none() {
            t_in = Some(t_cross);
        }
        if prev > 0.0 && now <= 0.0 && t_in.is_some() {
            t_out = Some(t_cross);
            break;
        }
        prev = now;
    }
    let rel = match partner {
        Partner::Grain => (w.velocity(1) - w.velocity(0)).x,
        Partner::Wall => w.velocity(0).z,
    };
    Collision {
        restitution: rel / v,
        contact_time: match (t_in, t_out) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        },
        max_overlap,
        energy_ratio: w.kinetic_energy() / ke0,
    }
}

/// Steps per contact at which the undamped energy check runs (see `head_on_cases`).
pub const ENERGY_STEPS_PER_CONTACT: f64 = 128.0;

/// Head-on cases at 0.1, 1, 10 and 40 m/s for both partners.
pub fn head_on_cases() -> Vec<Case> {
    let p = Params::default();
    let mut out = Vec::new();
    for partner in [Partner::Grain, Partner::Wall] {
        let law = match partner {
            Partner::Grain => p.grain_grain(),
            Partner::Wall => p.grain_wall(),
        };
        for v in [0.1, 1.0, 10.0, 40.0] {
            let label = format!("{} {v} m/s", partner.label());
            let damped = head_on(partner, v, p.dt, true, 0.0);
            out.push(Case::new(
                format!("restitution {label}"),
                damped.restitution,
                p.restitution,
                0.002,
                Check::Within,
                "e at the default step",
            ));
            let elastic = head_on(partner, v, p.dt, false, 0.0);
            out.push(Case::new(
                format!("contact time {label} (undamped)"),
                elastic.contact_time,
                law.hertz_contact_time(v),
                0.01,
                Check::WithinRelative,
                "s",
            ));
            out.push(Case::new(
                format!("max overlap {label} (undamped)"),
                elastic.max_overlap,
                law.hertz_max_overlap(v),
                0.01,
                Check::WithinRelative,
                "m",
            ));
            // Energy after an undamped Hertz collision: velocity Verlet's error comes
            // from the force's onset inside a step and scales as (dt/t_c)^2.5 with a
            // phase-dependent sign (measured 1.0e-4 at 40 m/s, 49 steps per contact),
            // so 1e-5 needs about 128 steps per contact: the case runs there.
            let dt_fine =
                p.dt.min(law.hertz_contact_time(v) / ENERGY_STEPS_PER_CONTACT);
            let fine = head_on(partner, v, dt_fine, false, 0.0);
            out.push(Case::new(
                format!("kinetic energy after/before {label} (undamped, dt {dt_fine:.2e})"),
                fine.energy_ratio,
                1.0,
                1e-5,
                Check::Within,
                "ratio",
            ));
        }
    }
    out
}

/// Error of the restitution coefficient at a 40 m/s grain-grain collision at dt, dt/2,
/// dt/4 of a coarse step; the observed order is log2 of successive error ratios.
/// A single collision's error carries a phase-dependent part from the force's onset
/// inside a step (the delta^{1/4} damping switches on sharply); averaged over contact
/// phases spread evenly over a step, that part cancels and the systematic error of the
/// scheme remains.
pub fn convergence_cases() -> Vec<Case> {
    let exact = restitution_for_alpha(Params::default().alpha());
    let coarse = 2.0e-6; // t_c / 12 at 40 m/s: errors well above the ODE's 1e-9
    let phases = 16;
    let errs: Vec<f64> = (0..3)
        .map(|k| {
            let dt = coarse / f64::powi(2.0, k);
            let mean = (0..phases)
                .map(|i| {
                    head_on(Partner::Grain, 40.0, dt, true, i as f64 / phases as f64).restitution
                })
                .sum::<f64>()
                / phases as f64;
            (mean - exact).abs()
        })
        .collect();
    let mut out = Vec::new();
    for k in 0..2 {
        let order = (errs[k] / errs[k + 1]).log2();
        out.push(Case::new(
            format!(
                "restitution convergence order, dt {:.1e} -> {:.1e} (errors {:.2e} -> {:.2e})",
                coarse / f64::powi(2.0, k as i32),
                coarse / f64::powi(2.0, k as i32 + 1),
                errs[k],
                errs[k + 1]
            ),
            order,
            2.0,
            0.3,
            Check::Within,
            "observed order, mean of 16 contact phases",
        ));
    }
    out
}

/// A grain at 40 m/s, 10 degrees below horizontal, grazing a row of fixed grains.
/// Returns (lowest centre height above the row's centres in r, KE after / before,
/// largest overlap in r).
pub fn grazing(damped: bool) -> (f64, f64, f64) {
    let params = Params {
        gravity: 0.0,
        ..Params::default()
    };
    let r = params.radius;
    let d = 2.0 * r;
    let z_row = 0.1;
    let n_row = 20;
    let x0 = 0.10;
    let mut pos: Vec<DVec3> = (0..n_row)
        .map(|k| DVec3::new(x0 + k as f64 * d, 0.175, z_row))
        .collect();
    let mut vel = vec![DVec3::ZERO; n_row];
    let theta = 10f64.to_radians();
    let v = 40.0;
    // Aim so first contact comes a few grains into the row.
    let x_hit = x0 + 4.0 * d;
    let rise = 2.0 * r + 0.002;
    pos.push(DVec3::new(x_hit - rise / theta.tan(), 0.175, z_row + rise));
    vel.push(DVec3::new(v * theta.cos(), 0.0, -v * theta.sin()));
    let ke0 = 0.5 * params.mass * v * v;
    let me = n_row;
    let mut w = World::new(params.clone(), pos, vel).expect("valid parameters");
    for k in 0..n_row {
        w.set_frozen(k, true);
    }
    w.set_damping(damped);
    let mut lowest = f64::INFINITY;
    let mut max_overlap = 0.0_f64;
    // Fly the length of the row and beyond.
    let steps = ((n_row as f64 * d + 0.06) / v / params.dt) as u64;
    for _ in 0..steps {
        w.step();
        let p = w.position(me);
        lowest = lowest.min(p.z - z_row);
        let k = (((p.x - x0) / d).round() as isize).clamp(0, n_row as isize - 1) as usize;
        for j in k.saturating_sub(1)..(k + 2).min(n_row) {
            max_overlap = max_overlap.max(2.0 * r - (p - w.position(j)).length());
        }
    }
    (lowest / r, w.kinetic_energy() / ke0, max_overlap / r)
}

pub fn grazing_cases() -> Vec<Case> {
    let (low_d, ke_d, ov_d) = grazing(true);
    let (low_u, ke_u, _) = grazing(false);
    vec![
        Case::new(
            "grazing 40 m/s 10 deg: lowest centre above row (damped)",
            low_d,
            0.0,
            0.0,
            Check::AtLeast,
            "r above the row's centres (< 0 would be tunnelling)",
        ),
        Case::new(
            "grazing 40 m/s 10 deg: largest overlap (damped)",
            ov_d,
            0.1,
            0.0,
            Check::AtMost,
            "r",
        ),
        Case::new(
            "grazing 40 m/s 10 deg: KE after/before (damped)",
            ke_d,
            1.0,
            0.0,
            Check::AtMost,
            "ratio, no energy gain",
        ),
        Case::new(
            "grazing 40 m/s 10 deg: lowest centre above row (undamped)",
            low_u,
            0.0,
            0.0,
            Check::AtLeast,
            "r",
        ),
        // Undamped, the ratio carries velocity Verlet's onset error of each contact
        // (~1e-5 to 1e-4 at 49 steps per contact, see `head_on_cases`), either sign.
        Case::new(
            "grazing 40 m/s 10 deg: KE after/before (undamped)",
            ke_u,
            1.0,
            2e-4,
            Check::AtMost,
            "ratio, no energy gain beyond the integrator's error",
        ),
    ]
}

/// A column of `n` grains on the floor, settled; returns the worst relative deviation
/// of any contact's overlap from the static Hertz value for the weight above it, and
/// the largest grain speed over `hold` seconds after settling (drag off).
pub fn resting_column(n: usize, hold: f64) -> (f64, f64) {
    let params = Params::default();
    let r = params.radius;
    let c = 0.5 * params.box_side;
    let pos: Vec<DVec3> = (0..n)
        .map(|k| DVec3::new(c, c, r + k as f64 * 2.0 * r))
        .collect();
    let mut w = World::new(params.clone(), pos, vec![DVec3::ZERO; n]).expect("valid");
    // Settle with a preparation drag until the column's kinetic energy is negligible.
    w.set_drag(200.0);
    let ke_stop = 1e-20;
    let mut steps = 0u64;
    while steps < 4_000_000 {
        w.run(2000);
        steps += 2000;
        if w.kinetic_energy() < ke_stop {
            break;
        }
    }
    w.set_drag(0.0);
    let weight = params.mass * params.gravity;
    let gg = params.grain_grain();
    let gw = params.grain_wall();
    let mut worst = 0.0_f64;
    for contact in w.contacts() {
        // Ids count up from the floor: a grain-grain contact carries the grains from
        // its upper grain up; the floor carries all n.
        let load = match contact.partner {
            Some(j) => (n - contact.grain.max(j)) as f64 * weight,
            None => n as f64 * weight,
        };
        let expected = match contact.partner {
            Some(_) => gg.static_overlap(load),
            None => gw.static_overlap(load),
        };
        worst = worst.max((contact.overlap - expected).abs() / expected);
    }
    let mut vmax = 0.0_f64;
    let hold_steps = (hold / params.dt) as u64;
    for _ in 0..hold_steps / 100 {
        w.run(100);
        vmax = vmax.max(w.max_speed());
    }
    (worst, vmax)
}

pub fn column_cases(size: Size) -> Vec<Case> {
    let hold = if size == Size::Full { 0.5 } else { 0.1 };
    let (worst, vmax) = resting_column(22, hold);
    vec![
        Case::new(
            "resting column of 22: worst overlap vs static Hertz",
            worst,
            0.0,
            0.01,
            Check::AtMost,
            "relative deviation",
        ),
        Case::new(
            format!("resting column of 22: max speed over {hold} s"),
            vmax,
            0.0,
            1e-5,
            Check::AtMost,
            "m/s",
        ),
    ]
}

/// A 40 m/s head-on impact on a small settled bed stepped at `dt`: the largest
/// relative drift of kinetic + potential + elastic + dissipated energy from its
/// initial value E0 (potential m g z of the grain centres above the floor).
pub fn energy_budget(size: Size, dt: f64) -> (f64, f64) {
    energy_budget_in(Arithmetic::F64, size, dt)
}

/// [`energy_budget`] with grain-grain contacts in `arithmetic`.
pub fn energy_budget_in(arithmetic: Arithmetic, size: Size, dt: f64) -> (f64, f64) {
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
    w.set_contact_arithmetic(arithmetic);
    w.track_energy(true);
    let e0 = w.energy().total();
    let mut worst = 0.0_f64;
    let every = (2.5e-5 / dt).round() as u64;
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
        let (worst, e0) = energy_budget(size, dt);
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

/// A 40 m/s grain in a scene stepped at 5e-6 s must be refused before it runs.
pub fn step_refusal_cases() -> Vec<Case> {
    let params = Params {
        dt: 5e-6,
        ..Params::default()
    };
    let w = World::new(
        params,
        vec![DVec3::new(0.1, 0.1, 0.1), DVec3::new(0.2, 0.1, 0.1)],
        vec![DVec3::new(40.0, 0.0, 0.0), DVec3::ZERO],
    )
    .expect("valid");
    let (refused, limit) = match w.check_step() {
        Err(e) => {
            let msg = e.to_string();
            let names_all = msg.contains("dt = 5.000e-6") && msg.contains("m/s");
            (names_all, e.limit)
        }
        Ok(()) => (false, f64::NAN),
    };
    let mut c = Case::new(
        "step 5e-6 s refused for a 40 m/s scene (limit found)",
        limit,
        Params::default().grain_grain().hertz_contact_time(40.0) / MIN_STEPS_PER_CONTACT,
        0.2,
        Check::WithinRelative,
        "s; message names step, limit and speed",
    );
    c.pass &= refused;
    vec![c]
}

/// Every case at the given size.
pub fn run_all(size: Size) -> Vec<Case> {
    let mut cases = head_on_cases();
    cases.extend(convergence_cases());
    cases.extend(grazing_cases());
    cases.extend(column_cases(size));
    cases.extend(energy_cases(size));
    cases.extend(step_refusal_cases());
    cases.extend(friction::cases(size));
    cases.extend(hooke::cases());
    cases.extend(mixed::cases(size));
    cases.extend(rolling::cases(size));
    cases
}

/// The human table.
pub fn table(cases: &[Case]) -> String {
    let mut s = format!(
        "{:<78} {:>13} {:>13} {:>10} {:>5}\n",
        "case", "measured", "expected", "tolerance", "pass"
    );
    for c in cases {
        let tol = match c.check {
            Check::Within => format!("±{:.1e}", c.tolerance),
            Check::WithinRelative => format!("±{:.1}%", 100.0 * c.tolerance),
            Check::AtMost => format!("<= +{:.0e}", c.tolerance),
            Check::AtLeast => format!(">= -{:.0e}", c.tolerance),
        };
        s += &format!(
            "{:<78} {:>13.6e} {:>13.6e} {:>10} {:>5}\n",
            c.name,
            c.measured,
            c.expected,
            tol,
            if c.pass { "ok" } else { "FAIL" }
        );
    }
    s
}
