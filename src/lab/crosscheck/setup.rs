//! The impact folder's set-up: the incident grain placed on the bed, the exact initial
//! state as a LAMMPS data file, `setup.json` and `setup.env`.

use super::{CrossError, Result};
use crate::bed::{lammps, Bed, BedKind};
use crate::impact::record::ImpactSetup;
use crate::impact::{self, ImpactOptions};
use crate::job::ranges::{ANGLE_DEG, SPEED_M_S};
use crate::model::Params;
use crate::world::World;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::Path;

/// Everything both codes need to run one impact, and the definitions to compare it by
/// (`setup.json` of an impact folder).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CrossSetup {
    /// The model; `dt` is the fixed step both codes use.
    pub params: Params,
    pub bed: String,
    /// V_I (m/s).
    pub speed: f64,
    /// theta_I (deg).
    pub angle_deg: f64,
    pub seed: u64,
    /// (x_c, y_c) (m).
    pub collision_point: [f64; 2],
    pub start_position: [f64; 3],
    pub start_velocity: [f64; 3],
    /// Mean surface height s around the collision point (m).
    pub surface: f64,
    /// z_th = s + 2r (m).
    pub z_th: f64,
    /// Bed grains; the incident grain is the last atom (LAMMPS id `bed_grains + 1`).
    pub bed_grains: usize,
    /// Steps to run.
    pub steps: u64,
    /// Probe interval (steps).
    pub every: u64,
    /// alpha of Eq. (4) Splash uses.
    pub alpha: f64,
    /// The restitution input LAMMPS's Tsuji fit turns into exactly `alpha`.
    pub lammps_tsuji_input: f64,
    /// Damping of Eq. (4)/(5) switched off in both codes (plain Hertz): a diagnostic that
    /// leaves the two integrators nothing to differ in but the order of force sums.
    #[serde(default)]
    pub undamped: bool,
}

impl CrossSetup {
    /// LAMMPS atom id of the incident grain.
    pub fn incident_id(&self) -> u64 {
        self.bed_grains as u64 + 1
    }
    pub fn dt(&self) -> f64 {
        self.params.dt
    }
}

/// LAMMPS's conversion of the `damping tsuji` coefficient (a restitution coefficient)
/// into alpha (pair_granular.cpp; a polynomial fit).
pub fn lammps_tsuji_alpha(e: f64) -> f64 {
    let c = [1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218];
    c.iter().rev().fold(0.0, |acc, &k| acc * e + k)
}

/// The Tsuji input for which LAMMPS's fit gives `alpha` (Newton from 0.86, where the
/// fit is decreasing; the README's 0.8621219 is this for alpha = 0.07495).
pub fn lammps_tsuji_input(alpha: f64) -> f64 {
    let c = [1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218];
    let slope = |e: f64| {
        (1..c.len())
            .rev()
            .fold(0.0, |acc, k| acc * e + k as f64 * c[k])
    };
    let mut e: f64 = 0.86;
    for _ in 0..50 {
        e -= (lammps_tsuji_alpha(e) - alpha) / slope(e);
    }
    e
}

/// What to prepare.
#[derive(Clone, Debug)]
pub struct PrepareOptions {
    pub speed: f64,
    pub angle_deg: f64,
    /// Seed of the paper's launch (draws the collision point).
    pub seed: u64,
    /// A collision point (m) instead of the drawn one.
    pub point: Option<[f64; 2]>,
    /// Fixed step (s).
    pub dt: f64,
    /// Simulated time (s).
    pub t_end: f64,
    /// Probe interval (steps).
    pub every: u64,
    /// Switch the damping off in both codes (see [`CrossSetup::undamped`]).
    pub undamped: bool,
}

/// Places the incident grain and writes `dir/initial.data`, `dir/setup.json` and
/// `dir/setup.env` ([`place`], then [`write_impact_folder`]).
pub fn prepare(bed: &Bed, bed_name: &str, opts: &PrepareOptions, dir: &Path) -> Result<CrossSetup> {
    let (setup, initial) = place(bed, bed_name, opts)?;
    write_impact_folder(dir, &setup, &initial)?;
    Ok(setup)
}

/// Refuses options out of range (the speed and the angle as the job files' ranges).
fn check_options(opts: &PrepareOptions) -> Result<()> {
    let refuse = |message: String| Err(CrossError::Refused(message));
    if !SPEED_M_S.contains(opts.speed) {
        return refuse(format!(
            "--speed {} m/s is outside the allowed range {}",
            opts.speed,
            SPEED_M_S.allowed()
        ));
    }
    if !ANGLE_DEG.contains(opts.angle_deg) {
        return refuse(format!(
            "--angle {} deg is outside the allowed range {}",
            opts.angle_deg,
            ANGLE_DEG.allowed()
        ));
    }
    if !(opts.dt > 0.0 && opts.dt.is_finite()) {
        return refuse(format!(
            "--dt {} s is outside the allowed range (0, inf) s",
            opts.dt
        ));
    }
    if !(opts.t_end > 0.0 && opts.t_end.is_finite()) {
        return refuse(format!(
            "--t-end {} s is outside the allowed range (0, inf) s",
            opts.t_end
        ));
    }
    if opts.every < 1 {
        return refuse("--every 0 is outside the allowed range [1, inf)".into());
    }
    Ok(())
}

/// Moves the launch `s` to the collision point `[xc, yc]` (m), keeping its run-up, and
/// takes the surface and z_th there.
fn move_to_point(bed: &Bed, s: &mut ImpactSetup, [xc, yc]: [f64; 2]) -> Result<()> {
    let side = bed.params.box_side;
    if !((0.0..=side).contains(&xc) && (0.0..=side).contains(&yc)) {
        return Err(CrossError::Refused(format!(
            "--point {xc},{yc} m is outside the box [0, {side}] m"
        )));
    }
    let run_up = s.collision_point[0] - s.start_position[0];
    let (surface, z_th) = impact::ejection_threshold(bed, xc, yc);
    s.collision_point = [xc, yc];
    s.start_position = [xc - run_up, yc, s.start_position[2]];
    s.surface = surface;
    s.z_th = z_th;
    if !(bed.params.radius..).contains(&s.start_position[0]) {
        return Err(CrossError::Refused(format!(
            "--point {xc},{yc}: the start x = {} m is outside the box",
            s.start_position[0]
        )));
    }
    Ok(())
}

/// Places the incident grain on `bed`: the set-up and the exact initial state, bed plus
/// incident grain with velocities. Refuses options out of range, a launch outside the
/// box and a step the engine refuses; writes nothing.
pub fn place(bed: &Bed, bed_name: &str, opts: &PrepareOptions) -> Result<(CrossSetup, Bed)> {
    check_options(opts)?;
    impact::check_launch_fits(&bed.params, opts.speed, opts.angle_deg)
        .map_err(|e| CrossError::Refused(e.to_string()))?;
    let mut iopts = ImpactOptions::new(opts.speed, opts.angle_deg, opts.seed);
    iopts.bed_name = bed_name.to_string();
    let mut s = impact::launch(bed, &iopts, bed.positions.len() as u32);
    if let Some(point) = opts.point {
        move_to_point(bed, &mut s, point)?;
    }
    let params = Params {
        dt: opts.dt,
        ..bed.params.clone()
    };
    let mut positions = bed.positions.clone();
    let mut velocities = bed.velocities.clone();
    positions.push(DVec3::from(s.start_position));
    velocities.push(DVec3::from(s.start_velocity));
    let world =
        World::new(params.clone(), positions.clone(), velocities.clone()).map_err(|source| {
            CrossError::Params {
                what: "the bed's parameters",
                source,
            }
        })?;
    world
        .check_step()
        .map_err(|e| CrossError::Refused(format!("--dt {}: {e}", opts.dt)))?;
    let alpha = params.alpha();
    let setup = CrossSetup {
        params: params.clone(),
        bed: bed_name.to_string(),
        speed: opts.speed,
        angle_deg: opts.angle_deg,
        seed: opts.seed,
        collision_point: s.collision_point,
        start_position: s.start_position,
        start_velocity: s.start_velocity,
        surface: s.surface,
        z_th: s.z_th,
        bed_grains: bed.positions.len(),
        steps: (opts.t_end / opts.dt).round() as u64,
        every: opts.every,
        alpha,
        lammps_tsuji_input: lammps_tsuji_input(alpha),
        undamped: opts.undamped,
    };
    let initial = Bed {
        kind: BedKind::Imported,
        params,
        seed: opts.seed,
        positions,
        velocities,
        notes: format!(
            "crosscheck initial state: {} + incident grain (id {})",
            bed_name,
            setup.incident_id()
        ),
        friction: None,
    };
    Ok((setup, initial))
}

/// Writes the impact folder `dir`: `initial.data` (the state `initial`), `setup.json`
/// and `setup.env` (the LAMMPS variables of `setup`).
pub fn write_impact_folder(dir: &Path, setup: &CrossSetup, initial: &Bed) -> Result<()> {
    fs::create_dir_all(dir).map_err(CrossError::io("creating", dir))?;
    lammps::write_lammps_data(&dir.join("initial.data"), initial)?;
    let json_path = dir.join("setup.json");
    let json = serde_json::to_string_pretty(setup).map_err(|source| CrossError::Json {
        op: "writing",
        path: json_path.clone(),
        source,
    })?;
    fs::write(&json_path, json + "\n").map_err(CrossError::io("writing", &json_path))?;
    let p = &setup.params;
    let env = format!(
        "# LAMMPS variables of this impact (scripts/crosscheck-lammps.in)\n\
         inc={}\nzth={:e}\nnsteps={}\nevery={}\ndt={:e}\nkn={:e}\ndamp_model={}\ndamp_coeff={:e}\ng={:e}\nL={:e}\nskin={:e}\n",
        setup.incident_id(),
        setup.z_th,
        setup.steps,
        setup.every,
        p.dt,
        p.k_n,
        if setup.undamped { "velocity" } else { "tsuji" },
        if setup.undamped {
            0.0
        } else {
            setup.lammps_tsuji_input
        },
        p.gravity,
        p.box_side,
        p.skin
    );
    let env_path = dir.join("setup.env");
    fs::write(&env_path, env).map_err(CrossError::io("writing", &env_path))?;
    Ok(())
}

/// Reads `dir/setup.json`.
pub fn read_setup(dir: &Path) -> Result<CrossSetup> {
    let path = dir.join("setup.json");
    let text = fs::read_to_string(&path).map_err(CrossError::io("reading", &path))?;
    serde_json::from_str(&text).map_err(|source| CrossError::Json {
        op: "parsing",
        path,
        source,
    })
}
