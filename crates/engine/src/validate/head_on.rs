//! Head-on collisions against the analytic Hertz results: restitution, contact time,
//! largest overlap and energy of one grain-grain or grain-wall contact, and the order of
//! convergence of the restitution coefficient with the step.

use super::{Case, Check, Stepping};
use crate::model::contact::NormalModel;
use crate::model::{restitution_for_alpha, Params};
use crate::world::World;
use glam::DVec3;

/// Which partner a head-on collision is against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Partner {
    Grain,
    Wall,
}

impl Partner {
    pub(super) fn label(self) -> &'static str {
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
/// grain moving onto the floor. [`HeadOn::new`] gives the paper's model.
#[derive(Clone, Copy, Debug)]
pub struct HeadOn {
    pub partner: Partner,
    /// Approach speed (m/s).
    pub v: f64,
    /// Step (s).
    pub dt: f64,
    /// With the dissipative force of Eq. (4).
    pub damped: bool,
    /// In [0, 1): shifts the start by that fraction of a step's travel, so the contact
    /// begins at another point inside a step.
    pub phase: f64,
    pub normal: NormalModel,
    pub stepping: Stepping,
}

impl HeadOn {
    /// The paper's damped collision against `partner` at `v`, stepped at `dt`.
    pub fn new(partner: Partner, v: f64, dt: f64) -> HeadOn {
        HeadOn {
            partner,
            v,
            dt,
            damped: true,
            phase: 0.0,
            normal: NormalModel::HertzTsuji,
            stepping: Stepping::default(),
        }
    }

    /// The same collision without damping.
    pub fn undamped(self) -> HeadOn {
        HeadOn {
            damped: false,
            ..self
        }
    }

    /// The world at the start: the grains a short approach apart.
    fn start(&self) -> World {
        let HeadOn { v, dt, phase, .. } = *self;
        let params = Params {
            gravity: 0.0,
            dt,
            ..Params::default()
        };
        let r = params.radius;
        let c = DVec3::splat(0.5 * params.box_side);
        // Start 1e-3 of a contact duration's travel apart, so the approach is short.
        let gap = (0.02 * v * 1e-4).max(2.0 * dt * v) + phase * v * dt;
        let (pos, vel) = match self.partner {
            Partner::Grain => (
                vec![
                    c - DVec3::X * (r + gap / 2.0),
                    c + DVec3::X * (r + gap / 2.0),
                ],
                vec![DVec3::X * v / 2.0, -DVec3::X * v / 2.0],
            ),
            Partner::Wall => (vec![DVec3::new(c.x, c.y, r + gap)], vec![-DVec3::Z * v]),
        };
        let mut w = World::new(params, pos, vel).expect("valid parameters");
        w.set_normal_model(self.normal).expect("a valid normal law");
        w.set_damping(self.damped);
        self.stepping.apply(&mut w);
        w
    }

    /// Runs the collision to separation.
    pub fn run(&self) -> Collision {
        let (partner, v, dt) = (self.partner, self.v, self.dt);
        let mut w = self.start();
        let ke0 = w.kinetic_energy();
        let r = w.params().radius;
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
            let damped = HeadOn::new(partner, v, p.dt).run();
            out.push(Case::new(
                format!("restitution {label}"),
                damped.restitution,
                p.restitution,
                0.002,
                Check::Within,
                "e at the default step",
            ));
            let elastic = HeadOn::new(partner, v, p.dt).undamped().run();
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
            let fine = HeadOn::new(partner, v, dt_fine).undamped().run();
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
                    let phase = i as f64 / phases as f64;
                    HeadOn {
                        phase,
                        ..HeadOn::new(Partner::Grain, 40.0, dt)
                    }
                    .run()
                    .restitution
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
