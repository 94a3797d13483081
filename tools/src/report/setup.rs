//! What was run, from the logs' own metadata alone (the job meta every shard carries,
//! the records' heights and, for a run directory, its manifest and bed files): the
//! report's first section, and the block `report.json` and the splash function carry.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;
use serde_json::Value;
use splash_format::meta;

use super::claims::{PaperBed, PaperSetup};
use super::load::{BedHeights, Loaded};

/// The tangential-contact option's coefficients (`[model]`), when the run had it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrictionSetup {
    pub friction: f64,
    pub tangential_stiffness_ratio: Option<f64>,
    pub tangential_damping_ratio: Option<f64>,
    /// Rolling resistance (`[model] rolling_*`), when the run had it.
    pub rolling: Option<RollingSetup>,
}

/// Rolling resistance's coefficients: mu_roll, k_roll (N/m), gamma_roll (N s/m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RollingSetup {
    pub friction: f64,
    pub stiffness_n_m: Option<f64>,
    pub damping_n_s_m: Option<f64>,
}

/// The normal contact law (`[model] normal`): the paper's Hertz + Tsuji, or Hooke's
/// linear spring-dashpot with its spring constant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NormalSetup {
    /// "hertz-tsuji" or "hooke", as the job names it.
    pub law: String,
    /// Hooke's spring constant (N/m).
    pub stiffness_n_m: Option<f64>,
}

impl NormalSetup {
    /// The paper's law (Eqs. 2 and 4).
    pub fn paper() -> NormalSetup {
        NormalSetup {
            law: "hertz-tsuji".into(),
            stiffness_n_m: None,
        }
    }

    pub fn is_paper(&self) -> bool {
        self.law == "hertz-tsuji"
    }

    /// The law in a few words: "Hooke's linear spring-dashpot (k = 200000 N/m)".
    pub fn short(&self) -> String {
        match self.law.as_str() {
            "hertz-tsuji" => "Hertz with Tsuji damping".into(),
            "hooke" => format!(
                "Hooke's linear spring-dashpot (k = {} N/m)",
                opt(self.stiffness_n_m)
            ),
            other => format!("`{other}`"),
        }
    }

    /// The law in words.
    pub fn describe(&self) -> String {
        if self.is_paper() {
            "the Hertz normal law (Eq. 2) with Tsuji damping (Eq. 4)".into()
        } else if self.law == "hooke" {
            format!(
                "the Hooke normal law (linear spring-dashpot, k = {} N/m, its damping set by e)",
                opt(self.stiffness_n_m)
            )
        } else {
            format!("the normal law `{}`", self.law)
        }
    }
}

/// The contact model and its coefficients (the job's `params`).
#[derive(Clone, Debug, Serialize)]
pub struct ModelSetup {
    pub mass_kg: Option<f64>,
    pub radius_m: Option<f64>,
    pub gravity_m_s2: Option<f64>,
    pub k_n: Option<f64>,
    pub restitution: Option<f64>,
    pub dt_s: Option<f64>,
    pub wall_height_m: Option<f64>,
    pub skin_m: Option<f64>,
    pub normal: NormalSetup,
    /// None: no tangential force (the paper's model is frictionless).
    pub friction: Option<FrictionSetup>,
}

/// One bed as the job and its bed file describe it.
#[derive(Clone, Debug, Serialize)]
pub struct BedSetup {
    pub name: String,
    pub kind: String,
    /// From the bed's statistics (run directory) or the job (an RP's `grains`).
    pub grains: Option<u64>,
    pub layers: Option<u64>,
    /// An FCC lattice turned about z by this many quarter turns (`bed[i].quarter_turns`).
    pub quarter_turns: Option<u64>,
    pub box_cm: Option<f64>,
    pub seed: Option<u64>,
    /// A bed read from a file: its path as the job gives it.
    pub path: Option<String>,
    pub volume_fraction: Option<f64>,
    pub surface_height_d: Option<f64>,
    /// Medians over the bed's impacts, from the records (m).
    pub heights: Option<BedHeights>,
}

impl BedSetup {
    /// "poured at random (seed 1)", "24 close-packed layers", "read from FILE".
    pub fn how_made(&self) -> String {
        match self.kind.as_str() {
            "rp" => format!(
                "poured at random under gravity (seed {})",
                self.seed.map_or("?".into(), |s| s.to_string())
            ),
            "fcc" => format!(
                "{} close-packed (111) layers, ABC stacked{}, relaxed under gravity",
                self.layers.map_or("?".into(), |l| l.to_string()),
                match self.quarter_turns {
                    Some(q) if q > 0 => format!(", turned {} deg about z", 90 * q),
                    _ => String::new(),
                }
            ),
            _ => format!("read from {}", self.path.as_deref().unwrap_or("a bed file")),
        }
    }
}

/// Everything the report states about the run before any result.
#[derive(Clone, Debug, Serialize)]
pub struct Setup {
    pub job: Option<String>,
    pub fingerprint: Option<String>,
    pub splash_version: Option<String>,
    /// The commit of splash that ran it, where the logs record one.
    pub splash_commit: Option<String>,
    /// Every build that wrote some of the logs, where more than one did (`Loaded::builds`).
    pub builds: Vec<String>,
    pub model: ModelSetup,
    pub beds: Vec<BedSetup>,
    pub speeds_m_s: Vec<f64>,
    pub angles_deg: Vec<f64>,
    pub impacts_per_ensemble: Option<u64>,
    pub mode: Option<String>,
    /// The settings the mode resolves to (the job meta's `acceleration`).
    pub mode_pins: Value,
    pub max_time_s: Option<f64>,
    pub sample_interval_s: Option<f64>,
    pub capture_height_above_surface_m: Option<f64>,
}

fn f(v: &Value, k: &str) -> Option<f64> {
    v.get(k).and_then(Value::as_f64)
}

fn u(v: &Value, k: &str) -> Option<u64> {
    v.get(k).and_then(Value::as_u64)
}

impl Setup {
    /// The set-up of the loaded run.
    pub fn of(l: &Loaded) -> Setup {
        let meta = l.job_meta.clone().unwrap_or_default();
        let job = &meta.job;
        let params = &job.params;
        let section = job.model.clone().unwrap_or_default();
        let rolling = section.rolling_friction.map(|friction| RollingSetup {
            friction,
            stiffness_n_m: section.rolling_stiffness,
            damping_n_s_m: section.rolling_damping,
        });
        // The meta's tangential-contact option, or the job's `[model]` in logs without it.
        let friction = meta.model.as_ref().or(job.model.as_ref()).and_then(|m| {
            Some(FrictionSetup {
                friction: m.friction?,
                tangential_stiffness_ratio: m.tangential_stiffness_ratio,
                tangential_damping_ratio: m.tangential_damping_ratio,
                rolling: rolling.clone(),
            })
        });
        let normal = NormalSetup {
            law: section.normal.unwrap_or_else(|| "hertz-tsuji".into()),
            stiffness_n_m: section.normal_stiffness,
        };
        let stats = bed_stats(l.run_dir.as_deref());
        let beds = job
            .bed
            .iter()
            .map(|b| bed_setup(job, b, &stats, l))
            .collect();
        Setup {
            job: job.name.clone(),
            fingerprint: l.job_fingerprint.clone(),
            splash_version: meta.splash_version.clone(),
            splash_commit: meta.splash_commit.clone().or(meta.early_commit.clone()),
            builds: if l.builds.len() > 1 {
                l.builds.clone()
            } else {
                Vec::new()
            },
            model: ModelSetup {
                mass_kg: params.mass,
                radius_m: params.radius,
                gravity_m_s2: params.gravity,
                k_n: params.k_n,
                restitution: params.restitution,
                dt_s: params.dt,
                wall_height_m: params.wall_height,
                skin_m: params.skin,
                normal,
                friction,
            },
            beds,
            speeds_m_s: job.speeds_m_s.clone(),
            angles_deg: job.angles_deg.clone(),
            impacts_per_ensemble: job.impacts_per_ensemble,
            mode: job.impact.mode.clone(),
            mode_pins: meta.acceleration.clone().unwrap_or(Value::Null),
            max_time_s: job.impact.max_time_s,
            sample_interval_s: job.sample_interval_s,
            capture_height_above_surface_m: job.capture_height_above_surface_m,
        }
    }

    pub fn bed(&self, name: &str) -> Option<&BedSetup> {
        self.beds.iter().find(|b| b.name == name)
    }

    /// Why this run's model is not the paper's, or None when it is.
    pub fn model_differs(&self, paper: &PaperSetup) -> Option<String> {
        let m = &self.model;
        if !m.normal.is_paper() {
            return Some(format!(
                "this run's normal law is {}; the paper's is Hertz with Tsuji damping (Eqs. 2, 4)",
                m.normal.short()
            ));
        }
        if let Some(fr) = &m.friction {
            return Some(format!(
                "this run is frictional, mu = {}; the paper's model is frictionless",
                fr.friction
            ));
        }
        let same = |a: Option<f64>, b: f64| a.is_some_and(|a| (a - b).abs() <= 1e-9 * b.abs());
        for (name, ours, theirs) in [
            ("grain mass (kg)", m.mass_kg, paper.mass_kg),
            ("grain radius (m)", m.radius_m, paper.radius_m),
            ("gravity (m/s^2)", m.gravity_m_s2, paper.gravity_m_s2),
            ("k_n (kg/(m s^2))", m.k_n, paper.k_n),
            ("restitution e", m.restitution, paper.restitution),
        ] {
            if !same(ours, theirs) {
                return Some(format!(
                    "this run's {name} is {}; the paper's (Table 1, Sect. 2.2) is {theirs}",
                    ours.map_or("not recorded".into(), |v| v.to_string())
                ));
            }
        }
        None
    }
}

/// The paper's bed this bed matches, or why it matches none of them.
pub fn paper_bed<'p>(b: &BedSetup, paper: &'p PaperSetup) -> Result<&'p PaperBed, String> {
    let Some(pb) = paper.bed.iter().find(|p| p.kind == b.kind) else {
        return Err(format!(
            "bed `{}` is of kind {}; the paper's beds are RP and FCC",
            b.name, b.kind
        ));
    };
    if b.box_cm.is_none_or(|x| (x - paper.box_cm).abs() > 1e-9) {
        return Err(format!(
            "bed `{}` sits in a {} cm box; the paper's is {} cm (Table 1)",
            b.name,
            b.box_cm.map_or("?".into(), |x| x.to_string()),
            paper.box_cm
        ));
    }
    let grains_match = b.grains.is_some_and(|g| pb.grains.contains(&g));
    let layers_match = b.layers.is_some_and(|l| pb.layers.contains(&l));
    if grains_match || layers_match {
        return Ok(pb);
    }
    let want: Vec<String> = pb
        .grains
        .iter()
        .map(|g| format!("{g} grains"))
        .chain(pb.layers.iter().map(|l| format!("{l} layers")))
        .collect();
    Err(format!(
        "bed `{}` holds {} grains{}; the paper's {} bed has {} ({})",
        b.name,
        b.grains.map_or("?".into(), |g| g.to_string()),
        b.layers
            .map_or(String::new(), |l| format!(" in {l} layers")),
        pb.kind.to_uppercase(),
        want.join(" or "),
        pb.where_
    ))
}

/// Each bed's statistics file (`beds/KEY.json`) of a run directory, by bed name.
fn bed_stats(run_dir: Option<&Path>) -> Vec<(String, Value)> {
    let Some(dir) = run_dir else {
        return Vec::new();
    };
    let Ok(m) = splash_format::rundir::Manifest::read(&splash_format::rundir::RunDir::new(dir))
    else {
        return Vec::new();
    };
    m.beds
        .iter()
        .filter_map(|(name, key)| {
            let p = dir.join("beds").join(format!("{key}.json"));
            let v: Value = serde_json::from_slice(&std::fs::read(p).ok()?).ok()?;
            Some((name.clone(), v.get("stats")?.clone()))
        })
        .collect()
}

fn bed_setup(job: &meta::Job, b: &meta::Bed, stats: &[(String, Value)], l: &Loaded) -> BedSetup {
    let name = b.name.clone().unwrap_or_default();
    let st = stats.iter().find(|(n, _)| *n == name).map(|(_, v)| v);
    BedSetup {
        kind: crate::read::job::bed_kind(job, &name),
        grains: st.and_then(|v| u(v, "grains")).or(b.grains),
        layers: b.layers,
        quarter_turns: b.quarter_turns,
        box_cm: b.box_cm,
        seed: b.seed,
        path: b.path.clone(),
        volume_fraction: st.and_then(|v| f(v, "volume_fraction")),
        surface_height_d: st.and_then(|v| f(v, "surface_height_d")),
        heights: l.bed_heights.iter().find(|h| h.bed == name).cloned(),
        name,
    }
}

/// A recorded number as it reads best: 1e9, 5e-7, 0.35.
fn opt(x: Option<f64>) -> String {
    match x {
        None => "not recorded".into(),
        Some(v) if v != 0.0 && !(1e-3..1e5).contains(&v.abs()) => format!("{v:e}"),
        // Four decimals at most, trailing zeros dropped: 2/7 reads 0.2857, 0.35 as 0.35.
        Some(v) => {
            let t = format!("{v:.4}");
            let t = t.trim_end_matches('0').trim_end_matches('.');
            t.to_string()
        }
    }
}

/// The report's first section.
pub fn markdown(s: &mut String, st: &Setup) {
    let _ = writeln!(s, "\n## Set-up\n");
    let _ = writeln!(
        s,
        "From the logs' own metadata (the job every shard log carries{}).\n",
        if st.beds.iter().any(|b| b.volume_fraction.is_some()) {
            ", the run directory's manifest and bed files, and the records' heights"
        } else {
            " and the records' heights"
        }
    );
    let _ = writeln!(
        s,
        "- Job: `{}`, fingerprint {}; splash {}{}.",
        st.job.as_deref().unwrap_or("?"),
        st.fingerprint.as_deref().unwrap_or("?"),
        st.splash_version.as_deref().unwrap_or("?"),
        match (&st.splash_commit, st.builds.len()) {
            (_, n) if n > 1 => format!(
                " (the sweep was resumed across {n} builds: {})",
                st.builds.join("; ")
            ),
            (Some(c), _) => format!(", commit {c}"),
            (None, _) => ", commit not recorded in the logs".to_string(),
        }
    );
    let m = &st.model;
    let law = match &m.friction {
        None if m.normal.is_paper() => "the paper's frictionless law: Hertz repulsion (Eq. 2) with Tsuji damping (Eq. 4), no tangential force, no rotation".to_string(),
        None => format!(
            "frictionless, with {}, no tangential force, no rotation (not the paper's normal law, which is Hertz with Tsuji damping)",
            m.normal.describe()
        ),
        Some(fr) => format!(
            "frictional: {} and a Coulomb tangential force with mu = {}, k_t/k_n = {}, eta_t/eta_n = {}{}; grains rotate (not the paper's model, which is frictionless)",
            m.normal.describe(),
            fr.friction,
            opt(fr.tangential_stiffness_ratio),
            opt(fr.tangential_damping_ratio),
            fr.rolling.as_ref().map_or(String::new(), |r| format!(
                ", and rolling resistance (spring-dashpot-slider) with mu_roll = {}, k_roll = {} N/m, gamma_roll = {} N s/m",
                r.friction,
                opt(r.stiffness_n_m),
                opt(r.damping_n_s_m)
            ))
        ),
    };
    let _ = writeln!(s, "- Model: {law}.");
    let _ = writeln!(
        s,
        "- Coefficients: m = {} kg, r = {} m, g = {} m/s^2, k_n = {} kg/(m s^2), e = {}, dt = {} s, wall height {} m, Verlet skin {} m.",
        opt(m.mass_kg), opt(m.radius_m), opt(m.gravity_m_s2), opt(m.k_n), opt(m.restitution),
        opt(m.dt_s), opt(m.wall_height_m), opt(m.skin_m)
    );
    for b in &st.beds {
        bed_line(s, b);
    }
    let _ = writeln!(
        s,
        "- Incident speeds {:?} m/s, angles {:?} deg, {} impacts per ensemble.",
        st.speeds_m_s,
        st.angles_deg,
        st.impacts_per_ensemble
            .map_or("?".into(), |n| n.to_string())
    );
    let _ = writeln!(
        s,
        "- Mode `{}`, its pins: {}; at most {} s per impact, trajectories sampled every {} s.",
        st.mode.as_deref().unwrap_or("?"),
        pins_text(&st.mode_pins),
        opt(st.max_time_s),
        opt(st.sample_interval_s)
    );
    let _ = writeln!(
        s,
        "- Grains are logged {} m above the surface and over (the capture height).",
        opt(st.capture_height_above_surface_m)
    );
}

fn bed_line(s: &mut String, b: &BedSetup) {
    let heights = match &b.heights {
        Some(h) => format!(
            "over its impacts the surface around the collision is at {:.4} m (median), the ejection threshold z_th {:.4} m above it, the capture height {:.4} m above it",
            h.surface_m, h.threshold_above_surface_m, h.capture_above_surface_m
        ),
        None => "no impact of it read, so no surface, threshold or capture height measured".into(),
    };
    let _ = writeln!(
        s,
        "- Bed `{}` ({}): {} grains, {} box, {}; packing fraction {}, surface {} grain diameters above the floor; {heights}.",
        b.name,
        b.kind.to_uppercase(),
        b.grains.map_or("?".into(), |g| g.to_string()),
        b.box_cm.map_or("? cm".into(), |x| format!("{x} cm")),
        b.how_made(),
        b.volume_fraction.map_or("not recorded".into(), |v| format!("{v:.3}")),
        b.surface_height_d.map_or("not recorded".into(), |v| format!("{v:.2}")),
    );
}

fn pins_text(v: &Value) -> String {
    match v.as_object() {
        None => "not recorded".into(),
        Some(o) => o
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", "),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bed(heights: Option<BedHeights>) -> BedSetup {
        BedSetup {
            name: "fcc".into(),
            kind: "fcc".into(),
            grains: Some(32568),
            layers: Some(24),
            quarter_turns: None,
            box_cm: Some(35.0),
            seed: None,
            path: None,
            volume_fraction: Some(0.75),
            surface_height_d: Some(19.72),
            heights,
        }
    }

    /// A bed none of whose impacts has been read yet (a partial run) says so, where a
    /// bed with impacts gives the median heights.
    #[test]
    fn a_bed_line_says_when_no_impact_of_the_bed_was_read() {
        let mut s = String::new();
        bed_line(&mut s, &bed(None));
        assert!(
            s.contains(
                "; no impact of it read, so no surface, threshold or capture height measured."
            ) && !s.contains('?'),
            "{s}"
        );
        let h = BedHeights {
            bed: "fcc".into(),
            surface_m: 0.19687,
            threshold_above_surface_m: 0.01,
            capture_above_surface_m: 0.005,
        };
        let mut s = String::new();
        bed_line(&mut s, &bed(Some(h)));
        assert!(
            s.contains("the surface around the collision is at 0.1969 m (median), the ejection threshold z_th 0.0100 m above it, the capture height 0.0050 m above it."),
            "{s}"
        );
    }
}
