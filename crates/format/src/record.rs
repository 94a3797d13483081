//! What one impact produces: the record the detector fills in, and the trajectory
//! frames the recorder samples. These are the types the log writes and the tools read;
//! they hold only values that depend on the job (no wall-clock times, no host names),
//! except `ImpactCost`, which the log keeps out of message payloads.

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Which rule ended an impact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopRule {
    /// The mode's stop rule ended it (the engine's `StopRuleKind`): no grain could
    /// still reach z_th (the reach rule; the kinetic-energy rule also asks the
    /// disturbed region's kinetic energy to fall below its fraction of E_I).
    Settled,
    /// The hard time cap was reached first.
    TimeCap,
}

/// A grain's centre rising through a threshold height, interpolated inside the step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// Grain id (index in the bed; the incident grain is the last id).
    pub grain: u32,
    /// Simulated time since launch (s).
    pub time: f64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
}

/// The identity and set-up of one impact: everything needed to re-run it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactSetup {
    /// Name of the bed spec in the job (for example "rp").
    pub bed: String,
    /// Incident speed V_I (m/s).
    pub speed: f64,
    /// Incident angle theta_I (deg) above the horizontal.
    pub angle_deg: f64,
    /// Index of the impact inside its ensemble.
    pub impact_index: u32,
    /// Seed of the impact's random stream.
    pub seed: u64,
    /// Collision point (x_c, y_c) (m).
    pub collision_point: [f64; 2],
    /// Highest grain top inside the incident circle (m).
    pub z_b: f64,
    /// Ejection threshold height (m) (mean surface around the contact point + 2r).
    pub z_th: f64,
    /// Mean surface height around the contact point (m).
    pub surface: f64,
    /// Height above which grains are logged (m).
    pub capture_height: f64,
    /// Flight time t_c from the start position to the collision point (s).
    pub t_c: f64,
    pub start_position: [f64; 3],
    pub start_velocity: [f64; 3],
    /// Id of the incident grain.
    pub incident_grain: u32,
}

/// Result of one impact.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImpactRecord {
    pub setup: ImpactSetup,
    /// First contact of the incident grain [s since launch]; None if it never touched.
    pub impact_time: Option<f64>,
    /// The incident grain's crossing of z_th on the way up; None if it stayed trapped.
    pub rebound: Option<Crossing>,
    /// Bed grains whose centres first rose through z_th, in time order.
    pub ejections: Vec<Crossing>,
    pub stop_rule: StopRule,
    /// Simulated time at the end [s since launch].
    pub end_time: f64,
    pub steps: u64,
    /// Mean number of grains integrated per step.
    pub mean_active_grains: f64,
    /// Grains that left the container over a wall's top (removed from the scene).
    pub grains_left: u32,
    /// In an impact run on to the cap past its stop rule (a `run_on` setting), when the
    /// reach rule would have acted; absent otherwise (and in records made before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_on: Option<ReachWatch>,
}

/// When the reach rule, taken at every check of an impact that runs on past it, first
/// found the bed quiet (no grain in contact could still reach z_th: the bed sleeps)
/// and the impact spent (no grain at all could: the rule would have ended it), in s
/// since launch; `None` where it never did. The ejections after `spent_s` are those
/// the rule misses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ReachWatch {
    pub bed_quiet_s: Option<f64>,
    pub spent_s: Option<f64>,
}

/// States of the logged grains at one sampling time.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryFrame {
    /// Simulated time since launch (s).
    pub time: f64,
    pub grains: Vec<u32>,
    pub positions: Vec<[f64; 3]>,
    pub velocities: Vec<[f64; 3]>,
    /// Angular velocities (rad/s), with the friction option only (else empty).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spins: Vec<[f64; 3]>,
}

/// Machine-dependent cost of an impact (goes to the manifest, never into MCAP
/// message payloads).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ImpactCost {
    pub wall_seconds: f64,
    /// Neighbour-list builds by this process during the impact (a resumed impact
    /// counts those since its resume): with the active set, every wake or sleep
    /// rebuilds, so this says where the time went.
    #[serde(default)]
    pub list_builds: u64,
    /// CPU seconds of the runner thread that ran the impact from its start
    /// (`clock::thread_cpu_seconds`); `None` where it was resumed from a saved state
    /// (the CPU of the process that started it is not saved) or not measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu_seconds: Option<f64>,
    /// The work after the impact's last ejection (all of it when none ejected), in
    /// grain-steps and in this thread's CPU seconds: what a stop at the last ejection
    /// would save. `None` where a resume came after the last ejection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tail_grain_steps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tail_cpu_seconds: Option<f64>,
}

/// Timing group (0, 1, 2 for G1, G2, G3) of each ejection: thirds of the ejection
/// period, from the impact to the last ejection (paper, Sect. 3.3).
pub fn timing_groups(record: &ImpactRecord) -> Vec<usize> {
    let t0 = record.impact_time.unwrap_or(0.0);
    let t1 = record.ejections.iter().map(|e| e.time).fold(t0, f64::max);
    let span = (t1 - t0).max(f64::MIN_POSITIVE);
    record
        .ejections
        .iter()
        .map(|e| (((e.time - t0) / span * 3.0).floor() as usize).min(2))
        .collect()
}

/// Fields that the engine's `Shortcuts` no longer has, each with the only value ever recorded for
/// it in run directories, logs and impact states: a record carrying the field with that
/// value means what the record without it means.
const RETIRED: [&str; 1] = [
    // `freeze_radius` (grains beyond it held fixed) is retired; its only recorded value
    // was null (the whole bed live).
    "freeze_radius",
];

/// The keys of a shard log's job meta that name the build that wrote it, not the job:
/// a sweep stopped by one build and resumed by another is the same job.
const BUILD: [&str; 2] = ["splash_version", "splash_commit"];

/// Whether a record read back (`recorded`: impact options, a shard log's job meta; a
/// JSON object holding the engine's `Shortcuts` under `acceleration`) is `ours`, once
/// the retired fields holding their only recorded value are dropped from its settings
/// and the build's keys (`splash_version`, `splash_commit`) from both.
pub fn records_match(recorded: &Value, ours: &Value) -> bool {
    if recorded == ours {
        return true;
    }
    let (mut recorded, mut ours) = (recorded.clone(), ours.clone());
    if let Some(settings) = recorded.get_mut("acceleration") {
        drop_retired(settings);
    }
    for meta in [&mut recorded, &mut ours] {
        if let Some(fields) = meta.as_object_mut() {
            for key in BUILD {
                fields.remove(key);
            }
        }
    }
    recorded == ours
}

/// Removes the retired fields holding their only recorded value from serialized
/// settings.
fn drop_retired(settings: &mut Value) {
    if let Some(fields) = settings.as_object_mut() {
        for name in RETIRED {
            if fields.get(name) == Some(&Value::Null) {
                fields.remove(name);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    #[test]
    fn a_record_with_the_retired_null_matches_and_one_with_a_value_does_not() {
        let ours = serde_json::json!({"acceleration": {"active_set": true, "sleep_speed": 0.05}, "seed": 1});
        let mut recorded = ours.clone();
        recorded["acceleration"]["freeze_radius"] = Value::Null;
        assert!(records_match(&recorded, &ours));
        recorded["acceleration"]["freeze_radius"] = serde_json::json!(0.08);
        assert!(!records_match(&recorded, &ours));
        let mut other = ours.clone();
        other["seed"] = serde_json::json!(2);
        assert!(!records_match(&other, &ours));
    }

    #[test]
    fn job_meta_written_by_another_build_matches_and_another_job_does_not() {
        let ours = serde_json::json!({"fingerprint": "f1", "splash_version": "0.5.0", "splash_commit": "aaa"});
        let older = serde_json::json!({"fingerprint": "f1", "splash_version": "0.1.0", "splash_commit": "bbb"});
        assert!(records_match(&older, &ours));
        let unrecorded = serde_json::json!({"fingerprint": "f1", "splash_version": "0.1.0"});
        assert!(records_match(&unrecorded, &ours));
        let other_job = serde_json::json!({"fingerprint": "f2", "splash_commit": "aaa"});
        assert!(!records_match(&other_job, &ours));
    }
}
