//! The job's `[impact]` section and the complete impact settings it resolves to.

use serde::{Deserialize, Serialize};

use super::plan::PlannedImpact;
use super::Job;
use crate::impact::{self, Shortcuts};
use crate::model::contact::{Arithmetic, NormalModel};
use crate::model::friction::FrictionModel;

/// Which settings the impact simulation runs with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImpactMode {
    /// The impact engine's measured speed-ups (its defaults).
    Accelerated,
    /// Every grain integrated at the fixed step, no shortcuts: the reference the
    /// accelerated settings are measured against.
    Reference,
}

/// The `[impact]` section of a job, validated, as the job file states it.
#[derive(Clone, Debug, PartialEq)]
pub struct ImpactSection {
    /// Hard cap on simulated time after launch, in s.
    pub max_time_s: f64,
    /// Stop once the disturbed kinetic energy is below this fraction of E_I (and no
    /// grain can still reach z_th).
    pub ke_stop_fraction: f64,
    pub mode: ImpactMode,
    /// Accelerated mode only: the adaptive step's steps per contact of the fastest live
    /// approach, pinned (None: this splash's default, `Shortcuts::default_mode`).
    pub steps_per_contact: Option<f64>,
    /// Accelerated mode only: the active set's sleep speed in m/s, pinned (None: the
    /// default).
    pub sleep_speed_m_s: Option<f64>,
    /// Accelerated mode only: the arithmetic of grain-grain contacts, pinned (None: the
    /// default, f64).
    pub contact_arithmetic: Option<Arithmetic>,
}

impl ImpactSection {
    /// What the mode (accelerated or reference) with its pins means in this splash: the
    /// model settings every impact of the job runs with (recorded in the run directory
    /// and in each shard log, since the job file names only the mode).
    pub fn shortcuts(&self) -> Shortcuts {
        match self.mode {
            ImpactMode::Accelerated => {
                let mut s = Shortcuts::default_mode();
                if let Some(n) = self.steps_per_contact {
                    s.steps_per_contact = n;
                }
                if let Some(v) = self.sleep_speed_m_s {
                    s.sleep_speed = v;
                }
                if let Some(a) = self.contact_arithmetic {
                    s.contact_arithmetic = a;
                }
                s
            }
            ImpactMode::Reference => Shortcuts::reference(),
        }
    }
}

/// Everything every impact of a job shares, resolved: the sampling, the stop rule and
/// the model settings of the job's mode. With a planned impact's identity and seed it
/// is the whole of that impact's engine options ([`ImpactSettings::options_for`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImpactSettings {
    /// Grains whose centre rises this far above the mean surface are logged, in m.
    pub capture_height_above_surface_m: f64,
    /// Trajectory sampling interval, in s of simulated time.
    pub sample_interval_s: f64,
    /// Hard cap on simulated time after launch, in s.
    pub max_time_s: f64,
    /// Kinetic-energy fraction of E_I below which an impact may stop.
    pub ke_stop_fraction: f64,
    /// The model settings of the job's mode ([`ImpactSection::shortcuts`]).
    pub shortcuts: Shortcuts,
    /// The job's `[model]` section (None: frictionless).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<FrictionModel>,
    /// The normal contact law of the `[model]` section (absent: the paper's).
    #[serde(skip_serializing_if = "NormalModel::is_paper")]
    pub normal: NormalModel,
}

impl ImpactSettings {
    /// The settings `job` resolves to.
    pub fn of(job: &Job) -> ImpactSettings {
        ImpactSettings {
            capture_height_above_surface_m: job.capture_height_above_surface_m,
            sample_interval_s: job.sample_interval_s,
            max_time_s: job.impact.max_time_s,
            ke_stop_fraction: job.impact.ke_stop_fraction,
            shortcuts: job.impact.shortcuts(),
            model: job.model,
            normal: job.normal,
        }
    }

    /// The engine options of one planned impact.
    pub fn options_for(&self, planned: &PlannedImpact) -> impact::ImpactOptions {
        let id = &planned.id;
        let mut o = impact::ImpactOptions::new(id.speed, id.angle_deg, planned.seed);
        o.bed_name = id.bed.clone();
        o.impact_index = id.index;
        o.capture_height_above_surface = self.capture_height_above_surface_m;
        o.sample_interval = self.sample_interval_s;
        o.max_time = self.max_time_s;
        o.ke_stop_fraction = self.ke_stop_fraction;
        o.shortcuts = self.shortcuts.clone();
        o.model = self.model;
        o.normal = self.normal;
        o
    }
}
