//! Cross-validation against LAMMPS GRANULAR on the same scene, trajectory by trajectory
//! (driven by `tools/crosscheck-lammps.sh`).
//!
//! Both codes start from one exported state and write the same traces, so every
//! observable is computed by one function from either code's output:
//!
//! 1. [`prepare`] places the incident grain by the paper's launch ([`impact::launch`],
//!    or at a given collision point) and writes the exact initial state, bed plus
//!    incident grain with velocities, as a LAMMPS data file (`initial.data`, read back
//!    bit for bit by both codes), with `setup.json` and `setup.env` (the LAMMPS
//!    variables, among them the Tsuji input that gives LAMMPS exactly Splash's alpha).
//! 2. [`run_splash`] integrates every grain at the fixed step (no active set, no early
//!    stop) and writes `splash/`: `incident.txt` (every step: step, x, y, z, vx, vy, vz
//!    of the incident grain), `probe.txt` (every `every` steps: step, total kinetic
//!    energy, bed grains above z_th) and `above.txt` (every `every` steps: the LAMMPS
//!    ids of the bed grains above z_th). `tools/crosscheck-lammps.in` writes the same
//!    into `lammps/` (the last as a LAMMPS dump).
//! 3. [`compare`] prints the two side by side at chosen times and, over several impacts,
//!    the ensemble means with standard errors.
//!
//! Definitions, the same for both codes:
//! - "above the surface": a bed grain whose centre is above z_th
//!   ([`impact::ejection_threshold`] at the collision point);
//! - ejected count: bed grains seen above z_th in at least one sample (every `every`
//!   steps; a grain can be missed only if its whole excursion above z_th is shorter
//!   than a sample interval, i.e. an apex less than g (every dt)^2 / 8 above z_th);
//! - e_R: |v|/V_I at the incident grain's first upward crossing of z_th after its first
//!   contact (the first step whose velocity change is not free fall), solved inside the
//!   step from the step's start state with free-fall acceleration (exact once it flies).
//!   An impact whose incident grain has not crossed by the end of the run has no e_R.

use crate::bed::{lammps, Bed, BedKind};
use crate::impact::{self, ImpactOptions};
use crate::model::Params;
use crate::world::World;
use anyhow::{bail, ensure, Context, Result};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::fmt::Write as _;
use std::fs::{self, File};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Subfolder of an impact folder holding Splash's traces.
pub const SPLASH_DIR: &str = "splash";
/// Subfolder of an impact folder holding LAMMPS's traces.
pub const LAMMPS_DIR: &str = "lammps";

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
/// `dir/setup.env`. Refuses a launch outside the box and a step the engine refuses.
pub fn prepare(bed: &Bed, bed_name: &str, opts: &PrepareOptions, dir: &Path) -> Result<CrossSetup> {
    ensure!(
        opts.speed > 0.0 && opts.speed <= 100.0,
        "--speed {} m/s is outside the allowed range (0, 100] m/s",
        opts.speed
    );
    ensure!(
        opts.angle_deg > 0.0 && opts.angle_deg <= 90.0,
        "--angle {} deg is outside the allowed range (0, 90] deg",
        opts.angle_deg
    );
    ensure!(
        opts.dt > 0.0 && opts.dt.is_finite(),
        "--dt {} s is outside the allowed range (0, inf) s",
        opts.dt
    );
    ensure!(
        opts.t_end > 0.0 && opts.t_end.is_finite(),
        "--t-end {} s is outside the allowed range (0, inf) s",
        opts.t_end
    );
    ensure!(
        opts.every >= 1,
        "--every 0 is outside the allowed range [1, inf)"
    );
    impact::check_launch_fits(&bed.params, opts.speed, opts.angle_deg)
        .map_err(anyhow::Error::msg)?;
    let mut iopts = ImpactOptions::new(opts.speed, opts.angle_deg, opts.seed);
    iopts.bed_name = bed_name.to_string();
    let mut s = impact::launch(bed, &iopts, bed.positions.len() as u32);
    if let Some([xc, yc]) = opts.point {
        let side = bed.params.box_side;
        ensure!(
            (0.0..=side).contains(&xc) && (0.0..=side).contains(&yc),
            "--point {xc},{yc} m is outside the box [0, {side}] m"
        );
        let run_up = s.collision_point[0] - s.start_position[0];
        let (surface, z_th) = impact::ejection_threshold(bed, xc, yc);
        s.collision_point = [xc, yc];
        s.start_position = [xc - run_up, yc, s.start_position[2]];
        s.surface = surface;
        s.z_th = z_th;
        ensure!(
            s.start_position[0] >= bed.params.radius,
            "--point {xc},{yc}: the start x = {} m is outside the box",
            s.start_position[0]
        );
    }
    let params = Params {
        dt: opts.dt,
        ..bed.params.clone()
    };
    let mut positions = bed.positions.clone();
    let mut velocities = bed.velocities.clone();
    positions.push(DVec3::from(s.start_position));
    velocities.push(DVec3::from(s.start_velocity));
    let world = World::new(params.clone(), positions.clone(), velocities.clone())
        .context("the bed's parameters")?;
    world
        .check_step()
        .map_err(|e| anyhow::anyhow!("--dt {}: {e}", opts.dt))?;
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
    fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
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
    };
    lammps::write_lammps_data(&dir.join("initial.data"), &initial)?;
    let json = serde_json::to_string_pretty(&setup)?;
    fs::write(dir.join("setup.json"), json + "\n")?;
    let p = &setup.params;
    let env = format!(
        "# LAMMPS variables of this impact (tools/crosscheck-lammps.in)\n\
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
    fs::write(dir.join("setup.env"), env)?;
    Ok(setup)
}

/// Reads `dir/setup.json`.
pub fn read_setup(dir: &Path) -> Result<CrossSetup> {
    let path = dir.join("setup.json");
    let text = fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// Runs Splash on `dir/initial.data`: every grain integrated at the fixed step, for
/// `setup.steps` steps, writing the traces into `dir/splash/`.
pub fn run_splash(dir: &Path) -> Result<()> {
    let setup = read_setup(dir)?;
    let bed = lammps::read_lammps_data(&dir.join("initial.data"), &setup.params)?;
    let n = bed.positions.len();
    ensure!(
        n == setup.bed_grains + 1,
        "{}: {n} atoms, setup.json says {} bed grains + the incident grain",
        dir.join("initial.data").display(),
        setup.bed_grains
    );
    let mut world = World::new(setup.params.clone(), bed.positions, bed.velocities)?;
    if setup.undamped {
        world.set_damping(false);
    }
    world
        .check_step()
        .map_err(|e| anyhow::anyhow!("dt {}: {e}", setup.dt()))?;
    let out = dir.join(SPLASH_DIR);
    fs::create_dir_all(&out)?;
    let create = |name: &str| -> Result<BufWriter<File>> {
        let p = out.join(name);
        Ok(BufWriter::new(
            File::create(&p).with_context(|| format!("creating {}", p.display()))?,
        ))
    };
    let (mut inc, mut probe, mut above) = (
        create("incident.txt")?,
        create("probe.txt")?,
        create("above.txt")?,
    );
    writeln!(inc, "# step x y z vx vy vz (incident grain)")?;
    writeln!(probe, "# step kinetic_energy n_above_z_th")?;
    writeln!(above, "# step ids (LAMMPS ids of bed grains above z_th)")?;
    let id = setup.bed_grains;
    let m = setup.params.mass;
    for step in 0..=setup.steps {
        if step > 0 {
            world.step();
        }
        let (x, v) = (world.position(id), world.velocity(id));
        writeln!(
            inc,
            "{step} {:e} {:e} {:e} {:e} {:e} {:e}",
            x.x, x.y, x.z, v.x, v.y, v.z
        )?;
        if step % setup.every == 0 {
            let vel = world.velocities();
            let ke: f64 = vel.iter().map(|v| 0.5 * m * v.length_squared()).sum();
            let pos = world.positions();
            let ids: Vec<usize> = (0..setup.bed_grains)
                .filter(|&i| pos[i].z > setup.z_th)
                .collect();
            writeln!(probe, "{step} {ke:e} {}", ids.len())?;
            write!(above, "{step}")?;
            for i in ids {
                write!(above, " {}", i + 1)?;
            }
            writeln!(above)?;
        }
    }
    for mut w in [inc, probe, above] {
        w.flush()?;
    }
    Ok(())
}

/// One code's traces of one impact.
#[derive(Clone, Debug, Default)]
pub struct Traces {
    /// (step, [x, y, z, vx, vy, vz]) of the incident grain, every step.
    pub incident: Vec<(u64, [f64; 6])>,
    /// (step, total kinetic energy (J), bed grains above z_th).
    pub probes: Vec<(u64, f64, u64)>,
    /// (step, LAMMPS ids of the bed grains above z_th).
    pub above: Vec<(u64, Vec<u64>)>,
}

/// Which code wrote an impact folder's traces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Code {
    Splash,
    Lammps,
}

impl Code {
    pub fn dir(self) -> &'static str {
        match self {
            Code::Splash => SPLASH_DIR,
            Code::Lammps => LAMMPS_DIR,
        }
    }
}

fn numbers<T: std::str::FromStr>(path: &Path, line_no: usize, line: &str) -> Result<Vec<T>> {
    line.split_ascii_whitespace()
        .map(|t| {
            t.parse::<T>().map_err(|_| {
                anyhow::anyhow!("{}, line {line_no}: bad number `{t}`", path.display())
            })
        })
        .collect()
}

/// Data lines (not blank, not `#` comments) with their 1-based numbers.
fn data_lines(path: &Path) -> Result<Vec<(usize, String)>> {
    let f = File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        let t = line.trim();
        if !t.is_empty() && !t.starts_with('#') {
            out.push((i + 1, t.to_string()));
        }
    }
    Ok(out)
}

/// Reads the ids of a LAMMPS dump holding one `id` column per atom.
fn read_dump(path: &Path) -> Result<Vec<(u64, Vec<u64>)>> {
    let lines = data_lines(path)?;
    let mut out: Vec<(u64, Vec<u64>)> = Vec::new();
    let mut it = lines.iter().peekable();
    while let Some((n, line)) = it.next() {
        match line.as_str() {
            "ITEM: TIMESTEP" => {
                let (n2, s) = it
                    .next()
                    .with_context(|| format!("{}, line {n}: no step", path.display()))?;
                out.push((numbers::<u64>(path, *n2, s)?[0], Vec::new()));
            }
            "ITEM: NUMBER OF ATOMS" => {
                it.next();
            }
            l if l.starts_with("ITEM: BOX BOUNDS") => {
                for _ in 0..3 {
                    it.next();
                }
            }
            l if l.starts_with("ITEM: ATOMS") => {
                while let Some((n2, s)) = it.peek() {
                    if s.starts_with("ITEM:") {
                        break;
                    }
                    let ids = numbers::<u64>(path, *n2, s)?;
                    out.last_mut()
                        .with_context(|| {
                            format!("{}, line {n2}: atoms before a step", path.display())
                        })?
                        .1
                        .extend(ids);
                    it.next();
                }
            }
            _ => bail!("{}, line {n}: unexpected `{line}`", path.display()),
        }
    }
    Ok(out)
}

/// Reads one code's traces from an impact folder.
pub fn read_traces(dir: &Path, code: Code) -> Result<Traces> {
    let d = dir.join(code.dir());
    let mut t = Traces::default();
    let p = d.join("incident.txt");
    for (n, line) in data_lines(&p)? {
        let f = numbers::<f64>(&p, n, &line)?;
        ensure!(
            f.len() == 7,
            "{}, line {n}: expected 7 numbers",
            p.display()
        );
        t.incident
            .push((f[0] as u64, [f[1], f[2], f[3], f[4], f[5], f[6]]));
    }
    let p = d.join("probe.txt");
    for (n, line) in data_lines(&p)? {
        let f = numbers::<f64>(&p, n, &line)?;
        ensure!(
            f.len() == 3,
            "{}, line {n}: expected 3 numbers",
            p.display()
        );
        t.probes.push((f[0] as u64, f[1], f[2] as u64));
    }
    t.above = match code {
        Code::Splash => {
            let p = d.join("above.txt");
            data_lines(&p)?
                .into_iter()
                .map(|(n, line)| {
                    let v = numbers::<u64>(&p, n, &line)?;
                    Ok((v[0], v[1..].to_vec()))
                })
                .collect::<Result<_>>()?
        }
        Code::Lammps => read_dump(&d.join("above.dump"))?,
    };
    Ok(t)
}

/// The observables of one impact from one code's traces (definitions in the module docs).
#[derive(Clone, Debug, Serialize)]
pub struct ImpactMetrics {
    pub first_contact_time: Option<f64>,
    pub rebound_time: Option<f64>,
    pub e_r: Option<f64>,
    /// Bed grains seen above z_th in at least one sample.
    pub n_ejected: usize,
    /// (time (s), total kinetic energy (J)) at every probe.
    pub ke: Vec<(f64, f64)>,
}

/// Computes [`ImpactMetrics`] from traces; the same function for both codes.
pub fn metrics(setup: &CrossSetup, t: &Traces) -> ImpactMetrics {
    let dt = setup.dt();
    let g = setup.params.gravity;
    let z_th = setup.z_th;
    let mut first_contact = None;
    let mut rebound = None;
    for w in t.incident.windows(2) {
        let ((s0, a), (s1, b)) = (w[0], w[1]);
        if s1 != s0 + 1 {
            continue;
        }
        let dv = DVec3::new(b[3] - a[3], b[4] - a[4], b[5] - a[5] + g * dt);
        if first_contact.is_none() && dv.length() > 1e-9 {
            first_contact = Some(s1);
        }
        if first_contact.is_some() && a[2] < z_th && b[2] >= z_th {
            // Free flight from the step's start: z0 + vz t - g t^2 / 2 = z_th.
            let (c, bb, aa) = (a[2] - z_th, a[5], -0.5 * g);
            let disc = (bb * bb - 4.0 * aa * c).max(0.0);
            let q = -0.5 * (bb + bb.signum() * disc.sqrt());
            let tc = [q / aa, c / q]
                .into_iter()
                .filter(|x| x.is_finite() && *x >= 0.0 && *x <= dt * (1.0 + 1e-9))
                .fold(f64::INFINITY, f64::min);
            let tc = if tc.is_finite() { tc } else { dt };
            let v = DVec3::new(a[3], a[4], a[5] - g * tc);
            rebound = Some(((s0 as f64) * dt + tc, v.length() / setup.speed));
            break;
        }
    }
    let ejected: HashSet<u64> = t
        .above
        .iter()
        .flat_map(|(_, ids)| ids.iter().copied())
        .collect();
    ImpactMetrics {
        first_contact_time: first_contact.map(|s| s as f64 * dt),
        rebound_time: rebound.map(|r| r.0),
        e_r: rebound.map(|r| r.1),
        n_ejected: ejected.len(),
        ke: t
            .probes
            .iter()
            .map(|&(s, ke, _)| (s as f64 * dt, ke))
            .collect(),
    }
}

/// One row of the side-by-side table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub time: f64,
    pub quantity: String,
    pub splash: f64,
    pub lammps: f64,
    pub abs_diff: f64,
    /// The difference over the row's scale (see `scale`).
    pub rel_diff: f64,
    /// V_I for velocities, r for positions, the value for energies and counts.
    pub scale: f64,
}

fn digits(rel: f64) -> String {
    if rel == 0.0 {
        "exact".into()
    } else {
        format!("{:.1}", -rel.log10())
    }
}

/// The side-by-side rows at `times` (s), which must be probe steps.
pub fn side_by_side(setup: &CrossSetup, s: &Traces, l: &Traces, times: &[f64]) -> Result<Vec<Row>> {
    let dt = setup.dt();
    let r = setup.params.radius;
    let mut rows = Vec::new();
    for &time in times {
        let step = (time / dt).round() as u64;
        let inc = |t: &Traces, code: &str| {
            t.incident
                .iter()
                .find(|e| e.0 == step)
                .map(|e| e.1)
                .with_context(|| format!("{code} trace has no step {step} (t = {time} s)"))
        };
        let probe = |t: &Traces, code: &str| {
            t.probes
                .iter()
                .find(|e| e.0 == step)
                .copied()
                .with_context(|| {
                    format!(
                        "{code} has no probe at step {step} (t = {time} s): probes are every {} steps",
                        setup.every
                    )
                })
        };
        let (a, b) = (inc(s, "splash")?, inc(l, "lammps")?);
        let (pa, pb) = (probe(s, "splash")?, probe(l, "lammps")?);
        let names = [
            "x (m)", "y (m)", "z (m)", "vx (m/s)", "vy (m/s)", "vz (m/s)",
        ];
        for k in 0..6 {
            let scale = if k < 3 { r } else { setup.speed };
            rows.push(Row {
                time,
                quantity: format!("incident {}", names[k]),
                splash: a[k],
                lammps: b[k],
                abs_diff: (a[k] - b[k]).abs(),
                rel_diff: (a[k] - b[k]).abs() / scale,
                scale,
            });
        }
        let sa = DVec3::new(a[3], a[4], a[5]).length();
        let sb = DVec3::new(b[3], b[4], b[5]).length();
        rows.push(Row {
            time,
            quantity: "incident |v| (m/s)".into(),
            splash: sa,
            lammps: sb,
            abs_diff: (sa - sb).abs(),
            rel_diff: (sa - sb).abs() / sa.abs().max(sb.abs()).max(f64::MIN_POSITIVE),
            scale: sa.abs().max(sb.abs()),
        });
        let scale = pa.1.abs().max(pb.1.abs()).max(f64::MIN_POSITIVE);
        rows.push(Row {
            time,
            quantity: "kinetic energy (J)".into(),
            splash: pa.1,
            lammps: pb.1,
            abs_diff: (pa.1 - pb.1).abs(),
            rel_diff: (pa.1 - pb.1).abs() / scale,
            scale,
        });
        let (na, nb) = (pa.2 as f64, pb.2 as f64);
        rows.push(Row {
            time,
            quantity: "bed grains above z_th".into(),
            splash: na,
            lammps: nb,
            abs_diff: (na - nb).abs(),
            rel_diff: (na - nb).abs() / na.max(nb).max(1.0),
            scale: na.max(nb).max(1.0),
        });
    }
    Ok(rows)
}

/// The side-by-side table as text.
pub fn format_rows(rows: &[Row]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>8}  {:<24} {:>24} {:>24} {:>10} {:>10} {:>7}",
        "t (ms)", "quantity", "splash", "lammps", "|diff|", "diff/scale", "digits"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:>8.3}  {:<24} {:>24.16e} {:>24.16e} {:>10.2e} {:>10.2e} {:>7}",
            r.time * 1e3,
            r.quantity,
            r.splash,
            r.lammps,
            r.abs_diff,
            r.rel_diff,
            digits(r.rel_diff)
        );
    }
    out
}

/// Mean and standard error of the mean of a sample.
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// One observable compared over an ensemble of impacts.
#[derive(Clone, Debug, Serialize)]
pub struct EnsembleRow {
    pub quantity: String,
    /// Impacts entering the row.
    pub n: usize,
    pub splash_mean: f64,
    pub splash_se: f64,
    pub lammps_mean: f64,
    pub lammps_se: f64,
    /// splash - lammps.
    pub diff: f64,
    /// sqrt(se_splash^2 + se_lammps^2): the two ensembles taken as independent.
    pub se_combined: f64,
    /// Standard error of the per-impact differences (the impacts are paired).
    pub se_paired: f64,
    /// |diff| <= 2 se_combined.
    pub within_2se: bool,
}

fn ensemble_row(quantity: String, pairs: &[(f64, f64)]) -> EnsembleRow {
    let a: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let b: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    let d: Vec<f64> = pairs.iter().map(|p| p.0 - p.1).collect();
    let (ma, sa) = mean_se(&a);
    let (mb, sb) = mean_se(&b);
    let (_, sd) = mean_se(&d);
    let sc = (sa * sa + sb * sb).sqrt();
    EnsembleRow {
        quantity,
        n: pairs.len(),
        splash_mean: ma,
        splash_se: sa,
        lammps_mean: mb,
        lammps_se: sb,
        diff: ma - mb,
        se_combined: sc,
        se_paired: sd,
        within_2se: (ma - mb).abs() <= 2.0 * sc || ma == mb,
    }
}

/// Ensemble rows over impacts `(splash, lammps)` metrics: e_R (impacts where both codes'
/// incident grains crossed), rebound count, ejected count, kinetic energy at `ke_times`.
pub fn ensemble(
    impacts: &[(ImpactMetrics, ImpactMetrics)],
    ke_times: &[f64],
    dt: f64,
) -> Vec<EnsembleRow> {
    let mut rows = Vec::new();
    let both: Vec<(f64, f64)> = impacts
        .iter()
        .filter_map(|(s, l)| Some((s.e_r?, l.e_r?)))
        .collect();
    rows.push(ensemble_row("e_R (both rebounded)".into(), &both));
    let crossed: Vec<(f64, f64)> = impacts
        .iter()
        .map(|(s, l)| (s.e_r.is_some() as u8 as f64, l.e_r.is_some() as u8 as f64))
        .collect();
    rows.push(ensemble_row("rebounded (fraction)".into(), &crossed));
    let ej: Vec<(f64, f64)> = impacts
        .iter()
        .map(|(s, l)| (s.n_ejected as f64, l.n_ejected as f64))
        .collect();
    rows.push(ensemble_row("ejected count".into(), &ej));
    for &t in ke_times {
        let at = |m: &ImpactMetrics| {
            m.ke.iter()
                .find(|(tt, _)| (tt - t).abs() < 0.5 * dt)
                .map(|p| p.1)
        };
        let ke: Vec<(f64, f64)> = impacts
            .iter()
            .filter_map(|(s, l)| Some((at(s)?, at(l)?)))
            .collect();
        if ke.len() == impacts.len() {
            rows.push(ensemble_row(format!("KE at {:.1} ms (J)", t * 1e3), &ke));
        }
    }
    rows
}

/// The ensemble table as text.
pub fn format_ensemble(rows: &[EnsembleRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<24} {:>3} {:>24} {:>24} {:>11} {:>10} {:>10} {:>9}",
        "quantity",
        "n",
        "splash mean +- se",
        "lammps mean +- se",
        "diff",
        "se(comb)",
        "se(pair)",
        "verdict"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<24} {:>3} {:>12.5e} +- {:<8.2e} {:>12.5e} +- {:<8.2e} {:>11.3e} {:>10.2e} {:>10.2e} {:>9}",
            r.quantity,
            r.n,
            r.splash_mean,
            r.splash_se,
            r.lammps_mean,
            r.lammps_se,
            r.diff,
            r.se_combined,
            r.se_paired,
            if r.within_2se { "<2 se" } else { "OUTSIDE" }
        );
    }
    out
}

/// What `splash crosscheck compare` reports.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub impacts: Vec<ImpactReport>,
    pub ensemble: Vec<EnsembleRow>,
    /// The largest row `rel_diff` of the incident grain's state and the kinetic energy
    /// over every impact and probe time, and whether it is within the tolerance.
    pub max_rel_diff: f64,
    pub max_count_diff: f64,
    pub pass: bool,
}

/// One impact of a [`Report`].
#[derive(Clone, Debug, Serialize)]
pub struct ImpactReport {
    pub dir: PathBuf,
    pub setup: CrossSetup,
    pub rows: Vec<Row>,
    pub splash: ImpactMetrics,
    pub lammps: ImpactMetrics,
}

/// Compares both codes over impact folders. `tolerance` bounds every row's relative
/// difference (incident grain state over r and V_I, kinetic energy over its value) and
/// `count_tolerance` the difference in grains above z_th, at `times`.
pub fn compare(
    dirs: &[PathBuf],
    times: &[f64],
    ke_times: &[f64],
    tolerance: f64,
    count_tolerance: f64,
) -> Result<Report> {
    ensure!(!dirs.is_empty(), "no impact folders given");
    let mut impacts = Vec::new();
    let (mut max_rel, mut max_count) = (0.0f64, 0.0f64);
    let mut dt = 0.0;
    for dir in dirs {
        let setup = read_setup(dir)?;
        dt = setup.dt();
        let s = read_traces(dir, Code::Splash)?;
        let l = read_traces(dir, Code::Lammps)?;
        let end = setup.steps as f64 * setup.dt();
        let ts: Vec<f64> = times
            .iter()
            .copied()
            .filter(|&t| t <= end * (1.0 + 1e-12))
            .collect();
        let rows = side_by_side(&setup, &s, &l, &ts)?;
        for r in &rows {
            if r.quantity.starts_with("bed grains") {
                max_count = max_count.max(r.abs_diff);
            } else {
                max_rel = max_rel.max(r.rel_diff);
            }
        }
        impacts.push(ImpactReport {
            dir: dir.clone(),
            splash: metrics(&setup, &s),
            lammps: metrics(&setup, &l),
            setup,
            rows,
        });
    }
    let pairs: Vec<(ImpactMetrics, ImpactMetrics)> = impacts
        .iter()
        .map(|i| (i.splash.clone(), i.lammps.clone()))
        .collect();
    let ensemble = if impacts.len() > 1 {
        ensemble(&pairs, ke_times, dt)
    } else {
        Vec::new()
    };
    Ok(Report {
        pass: max_rel <= tolerance && max_count <= count_tolerance,
        impacts,
        ensemble,
        max_rel_diff: max_rel,
        max_count_diff: max_count,
    })
}

/// The report as text: each impact's side-by-side table and metrics, then the ensemble.
pub fn format_report(r: &Report, tolerance: f64, count_tolerance: f64) -> String {
    let mut out = String::new();
    let opt = |x: Option<f64>, scale: f64| {
        x.map(|v| format!("{:.6}", v * scale))
            .unwrap_or_else(|| "-".into())
    };
    for i in &r.impacts {
        let s = &i.setup;
        let _ = writeln!(
            out,
            "== {}: V_I {} m/s, theta_I {} deg, seed {}, collision point ({:.5}, {:.5}) m, z_th {:.5} m, \
             {} bed grains, dt {:e} s, {} steps",
            i.dir.display(),
            s.speed,
            s.angle_deg,
            s.seed,
            s.collision_point[0],
            s.collision_point[1],
            s.z_th,
            s.bed_grains,
            s.dt(),
            s.steps
        );
        out += &format_rows(&i.rows);
        for (name, m) in [("splash", &i.splash), ("lammps", &i.lammps)] {
            let _ = writeln!(
                out,
                "{name}: first contact {} ms, rebound {} ms, e_R {}, ejected {}",
                opt(m.first_contact_time, 1e3),
                opt(m.rebound_time, 1e3),
                opt(m.e_r, 1.0),
                m.n_ejected
            );
        }
    }
    if !r.ensemble.is_empty() {
        let _ = writeln!(out, "== ensemble of {} impacts", r.impacts.len());
        out += &format_ensemble(&r.ensemble);
    }
    let _ = writeln!(
        out,
        "largest relative difference {:.2e} (tolerance {tolerance:.1e}), largest count difference {} \
         (tolerance {count_tolerance}): {}",
        r.max_rel_diff,
        r.max_count_diff,
        if r.pass { "PASS" } else { "FAIL" }
    );
    out
}

/// `splash crosscheck`: the Splash half of `tools/crosscheck-lammps.sh`.
#[derive(clap::Subcommand, Debug)]
pub enum CrossCommand {
    /// Place the incident grain and write the exact initial state (LAMMPS data file),
    /// setup.json and setup.env into an impact folder.
    Prepare {
        /// Bed file, or a LAMMPS data file (`.data`) of this model's grains.
        #[arg(long)]
        bed: PathBuf,
        /// Impact folder to write.
        #[arg(long)]
        out: PathBuf,
        /// V_I (m/s).
        #[arg(long, default_value_t = 25.0)]
        speed: f64,
        /// theta_I (deg) above the horizontal.
        #[arg(long, default_value_t = 90.0)]
        angle: f64,
        /// Seed of the paper's launch (draws the collision point).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Collision point `X,Y` (m) instead of the drawn one.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        point: Option<Vec<f64>>,
        /// Fixed time step (s) of both codes.
        #[arg(long, default_value_t = 5e-7)]
        dt: f64,
        /// Simulated time (s).
        #[arg(long, default_value_t = 2e-3)]
        t_end: f64,
        /// Probe interval (steps): kinetic energy and grains above z_th.
        #[arg(long, default_value_t = 20)]
        every: u64,
        /// Box side in cm (for a `.data` bed).
        #[arg(long = "box", default_value_t = 35.0)]
        box_cm: f64,
        /// Switch the damping off in both codes (a diagnostic).
        #[arg(long)]
        undamped: bool,
    },
    /// Run Splash (every grain, fixed step) on a prepared impact folder.
    Run {
        dir: PathBuf,
        /// Threads (default: every core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Compare both codes' traces in impact folders; exits 1 outside the tolerances.
    Compare {
        dirs: Vec<PathBuf>,
        /// Times (s) of the side-by-side tables.
        #[arg(long, value_delimiter = ',', default_value = "5e-4,1e-3,2e-3")]
        times: Vec<f64>,
        /// Times (s) of the ensemble's kinetic-energy rows.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "5e-4,1e-3,2e-3,5e-3,1e-2,2e-2"
        )]
        ke_times: Vec<f64>,
        /// Largest relative difference allowed in the side-by-side rows.
        #[arg(long, default_value_t = f64::INFINITY)]
        tolerance: f64,
        /// Largest difference allowed in the number of grains above z_th.
        #[arg(long, default_value_t = f64::INFINITY)]
        count_tolerance: f64,
        #[arg(long)]
        json: bool,
    },
}

/// Runs a `splash crosscheck` command.
pub fn cli(cmd: CrossCommand) -> Result<std::process::ExitCode> {
    use std::process::ExitCode;
    match cmd {
        CrossCommand::Prepare {
            bed,
            out,
            speed,
            angle,
            seed,
            point,
            dt,
            t_end,
            every,
            box_cm,
            undamped,
        } => {
            let b = if bed.extension().is_some_and(|e| e == "data") {
                ensure!(
                    box_cm.is_finite() && box_cm > 2.0,
                    "--box {box_cm} cm is outside the allowed range (2, inf) cm"
                );
                let params = Params {
                    box_side: box_cm / 100.0,
                    ..Params::default()
                };
                lammps::read_lammps_data(&bed, &params)?
            } else {
                crate::bed::file::read_bed(&bed)?
            };
            if let Some(p) = &point {
                ensure!(
                    p.len() == 2,
                    "--point takes X,Y (two numbers, m), got {p:?}"
                );
            }
            let opts = PrepareOptions {
                speed,
                angle_deg: angle,
                seed,
                point: point.map(|p| [p[0], p[1]]),
                dt,
                t_end,
                every,
                undamped,
            };
            let s = prepare(&b, &bed.display().to_string(), &opts, &out)?;
            println!(
                "prepared {}: {} bed grains + incident grain (id {}) at ({:.6}, {:.6}, {:.6}) m, \
                 collision point ({:.6}, {:.6}) m, z_th {:.6} m, {} steps of {:e} s, \
                 LAMMPS tsuji input {:e} (alpha {:e})",
                out.display(),
                s.bed_grains,
                s.incident_id(),
                s.start_position[0],
                s.start_position[1],
                s.start_position[2],
                s.collision_point[0],
                s.collision_point[1],
                s.z_th,
                s.steps,
                s.dt(),
                s.lammps_tsuji_input,
                s.alpha
            );
            Ok(ExitCode::SUCCESS)
        }
        CrossCommand::Run { dir, threads } => {
            let started = std::time::Instant::now();
            match threads {
                Some(0) => bail!("--threads 0 is outside the allowed range [1, inf)"),
                Some(n) => rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()?
                    .install(|| run_splash(&dir))?,
                None => run_splash(&dir)?,
            }
            println!(
                "splash ran {} in {:.1} s",
                dir.display(),
                started.elapsed().as_secs_f64()
            );
            Ok(ExitCode::SUCCESS)
        }
        CrossCommand::Compare {
            dirs,
            times,
            ke_times,
            tolerance,
            count_tolerance,
            json,
        } => {
            let r = compare(&dirs, &times, &ke_times, tolerance, count_tolerance)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                print!("{}", format_report(&r, tolerance, count_tolerance));
            }
            Ok(if r.pass {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
    }
}
