//! Checking a job: every value against its allowed range ([`super::ranges`]) and the
//! rules across fields, the first failure naming the file, the field, the value and
//! the allowed range.

use std::path::Path;

use super::ranges::{self, num, End, IntRange, OutOfRange, Range};
use super::{BedSource, ImpactMode, Job, JobError};
use crate::model::contact::NormalModel;

const MAX_LIST: usize = 64;
const MAX_BEDS: usize = 16;
/// Steps per fastest contact that `params.dt` must allow (the world's own refusal).
const STEPS_PER_CONTACT: f64 = 30.0;

/// `x` rounded down to 3 significant digits (for limits derived from the model, so
/// that the limit shown is the limit checked).
fn round_down_3(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let e = x.log10().floor() as i32 - 2;
    let mut mantissa = (x / 10f64.powi(e)).floor() as i64;
    loop {
        let v: f64 = format!("{mantissa}e{e}").parse().expect("a number");
        if v <= x || mantissa == 0 {
            return v;
        }
        mantissa -= 1;
    }
}

/// Range checks against one file.
pub(super) struct Check<'a> {
    pub(super) file: &'a Path,
}

impl Check<'_> {
    /// Places a refusal of [`ranges`] in this file.
    fn in_file(&self, e: OutOfRange) -> JobError {
        JobError::OutOfRange {
            file: self.file.to_path_buf(),
            field: e.field,
            value: e.value,
            allowed: e.allowed,
        }
    }

    pub(super) fn range(&self, range: &Range, field: &str, value: f64) -> Result<(), JobError> {
        self.range_because(range, field, value, "")
    }

    fn range_because(
        &self,
        range: &Range,
        field: &str,
        value: f64,
        why: &str,
    ) -> Result<(), JobError> {
        range
            .check_because(field, value, why)
            .map_err(|e| self.in_file(e))
    }

    pub(super) fn int(
        &self,
        range: &IntRange,
        field: &str,
        value: u64,
        why: &str,
    ) -> Result<(), JobError> {
        range
            .check_because(field, value, why)
            .map_err(|e| self.in_file(e))
    }

    pub(super) fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> JobError {
        JobError::Invalid {
            file: self.file.to_path_buf(),
            field: field.into(),
            message: message.into(),
        }
    }

    fn name(&self, field: &str, value: &str, max: usize) -> Result<(), JobError> {
        let ok = !value.is_empty()
            && value.len() <= max
            && value.starts_with(|c: char| c.is_ascii_alphanumeric())
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok {
            Ok(())
        } else {
            Err(self.invalid(
                field,
                format!(
                    "{value:?} is not a valid name: use 1 to {max} characters from A-Z, a-z, \
                     0-9, '_' and '-', starting with a letter or digit (it names files)"
                ),
            ))
        }
    }

    /// A setting's name: as a bed's, without `_` (the ensemble id holds the name
    /// after its last `_`).
    pub(super) fn setting_name(&self, field: &str, value: &str) -> Result<(), JobError> {
        let max = super::MAX_SETTING_NAME;
        let ok = !value.is_empty()
            && value.len() <= max
            && value.starts_with(|c: char| c.is_ascii_alphanumeric())
            && value.chars().all(|c| c.is_ascii_alphanumeric() || c == '-');
        if ok {
            return Ok(());
        }
        Err(self.invalid(
            field,
            format!(
                "{value:?} is not a valid setting name: use 1 to {max} characters from A-Z, \
                 a-z, 0-9 and '-', starting with a letter or digit (it ends the ensemble \
                 ids, after `_s-`)"
            ),
        ))
    }

    /// A non-empty list of distinct values in `range`.
    fn list(&self, field: &str, values: &[f64], range: &Range) -> Result<(), JobError> {
        if values.is_empty() || values.len() > MAX_LIST {
            return Err(self.invalid(
                field,
                format!(
                    "has {} entries; give between 1 and {MAX_LIST}",
                    values.len()
                ),
            ));
        }
        for (i, &v) in values.iter().enumerate() {
            self.range(range, &format!("{field}[{i}]"), v)?;
            if let Some(j) = values[..i].iter().position(|&w| w == v) {
                return Err(self.invalid(
                    format!("{field}[{i}]"),
                    format!(
                        "{} repeats `{field}[{j}]`: each value must appear once",
                        num(v)
                    ),
                ));
            }
        }
        Ok(())
    }
}

impl Job {
    /// Checks every value's range and the cross-field rules; the first failure is
    /// returned, naming `self.source`, the field, the value and the allowed range.
    pub fn validate(&self) -> Result<(), JobError> {
        let c = Check { file: &self.source };
        self.check_sweep(&c)?;
        // The model first: other ranges depend on r and dt.
        self.params.validate().map_err(|e| JobError::OutOfRange {
            file: self.source.clone(),
            field: format!("params.{}", e.field),
            value: num(e.value),
            allowed: e.allowed.to_string(),
        })?;
        c.list("speeds_m_s", &self.speeds_m_s, &ranges::SPEED_M_S)?;
        c.list("angles_deg", &self.angles_deg, &ranges::ANGLE_DEG)?;
        self.check_dt(&c)?;
        self.check_model(&c)?;
        self.check_impact(&c)?;
        self.check_sampling(&c)?;
        self.check_beds(&c)?;
        super::setting::check_all(&c, &self.settings, &self.impact, self.model.is_some())?;
        self.check_launches(&c)
    }

    /// The `[model]` section's coefficients.
    fn check_model(&self, c: &Check) -> Result<(), JobError> {
        if let NormalModel::Hooke { stiffness } = self.normal {
            c.range(
                &ranges::HOOKE_STIFFNESS,
                "model.normal_stiffness",
                stiffness,
            )?;
        }
        let Some(m) = &self.model else {
            return Ok(());
        };
        c.range(&ranges::FRICTION, "model.friction", m.friction)?;
        c.range(
            &ranges::TANGENTIAL_STIFFNESS_RATIO,
            "model.tangential_stiffness_ratio",
            m.tangential_stiffness_ratio,
        )?;
        c.range(
            &ranges::TANGENTIAL_DAMPING_RATIO,
            "model.tangential_damping_ratio",
            m.tangential_damping_ratio,
        )?;
        let Some(r) = &m.rolling else {
            return Ok(());
        };
        c.range(
            &ranges::ROLLING_FRICTION,
            "model.rolling_friction",
            r.friction,
        )?;
        c.range(
            &ranges::ROLLING_STIFFNESS,
            "model.rolling_stiffness",
            r.stiffness,
        )?;
        c.range(&ranges::ROLLING_DAMPING, "model.rolling_damping", r.damping)
    }

    /// The name, the seed and the sweep's sizes.
    fn check_sweep(&self, c: &Check) -> Result<(), JobError> {
        c.name("name", &self.name, 64)?;
        c.int(&ranges::SEED, "seed", self.seed, "")?;
        c.int(
            &ranges::IMPACTS_PER_ENSEMBLE,
            "impacts_per_ensemble",
            self.impacts_per_ensemble.into(),
            "",
        )?;
        c.int(
            &ranges::SHARD_SIZE,
            "shard_size",
            self.shard_size.into(),
            "",
        )?;
        c.range(
            &ranges::CHECKPOINT_EVERY_S,
            "checkpoint_every_s",
            self.checkpoint_every_s,
        )
    }

    /// The step must resolve the fastest contact the sweep makes (the world refuses it
    /// later, but only after a bed was prepared).
    fn check_dt(&self, c: &Check) -> Result<(), JobError> {
        let p = &self.params;
        let v_max = self.speeds_m_s.iter().copied().fold(0.0, f64::max);
        let t_c = p.grain_grain().hertz_contact_time(v_max);
        let dt_max = round_down_3(t_c / STEPS_PER_CONTACT);
        c.range_because(
            &Range::new(End::Open(0.0), End::Closed(dt_max), "s"),
            "params.dt",
            p.dt,
            &format!(
                "at most 1/{STEPS_PER_CONTACT} of the {} s grain-grain contact at the fastest speed, {} m/s",
                num(round_down_3(t_c)),
                num(v_max)
            ),
        )
    }

    /// The `[impact]` section: the stop rule, and the accelerated mode's pins (settings a
    /// speed-vs-error job measures) only in that mode.
    fn check_impact(&self, c: &Check) -> Result<(), JobError> {
        c.range(
            &ranges::MAX_TIME_S,
            "impact.max_time_s",
            self.impact.max_time_s,
        )?;
        c.range(
            &ranges::KE_STOP_FRACTION,
            "impact.ke_stop_fraction",
            self.impact.ke_stop_fraction,
        )?;
        let pins = [
            (
                "impact.steps_per_contact",
                self.impact.steps_per_contact.is_some(),
            ),
            (
                "impact.sleep_speed_m_s",
                self.impact.sleep_speed_m_s.is_some(),
            ),
            (
                "impact.contact_arithmetic",
                self.impact.contact_arithmetic.is_some(),
            ),
        ];
        for (field, pinned) in pins {
            if pinned && self.impact.mode == ImpactMode::Reference {
                return Err(c.invalid(
                    field,
                    "pins a setting of the accelerated mode; the reference mode has none \
                     (every grain integrated at a fixed step): remove it or set \
                     impact.mode = \"accelerated\"",
                ));
            }
        }
        if let Some(n) = self.impact.steps_per_contact {
            c.range(&ranges::STEPS_PER_CONTACT, "impact.steps_per_contact", n)?;
        }
        if let Some(v) = self.impact.sleep_speed_m_s {
            c.range(&ranges::SLEEP_SPEED_M_S, "impact.sleep_speed_m_s", v)?;
        }
        Ok(())
    }

    /// The trajectory sampling and the capture height.
    fn check_sampling(&self, c: &Check) -> Result<(), JobError> {
        let p = &self.params;
        c.range_because(
            &Range::new(End::Closed(p.dt), End::Closed(self.impact.max_time_s), "s"),
            "sample_interval_s",
            self.sample_interval_s,
            "from params.dt to impact.max_time_s",
        )?;
        c.range_because(
            &Range::new(End::Open(0.0), End::Closed(2.0 * p.radius), "m"),
            "capture_height_above_surface_m",
            self.capture_height_above_surface_m,
            "at most the paper's threshold 2r above the surface, so every ejected grain is logged",
        )
    }

    /// The `[[bed]]` tables: their count, distinct valid names, each bed's sizes.
    fn check_beds(&self, c: &Check) -> Result<(), JobError> {
        if self.beds.is_empty() || self.beds.len() > MAX_BEDS {
            return Err(c.invalid(
                "bed",
                format!(
                    "has {} entries; give between 1 and {MAX_BEDS} [[bed]] tables",
                    self.beds.len()
                ),
            ));
        }
        for (i, bed) in self.beds.iter().enumerate() {
            let f = |name: &str| format!("bed[{i}].{name}");
            c.name(&f("name"), &bed.name, 32)?;
            if let Some(j) = self.beds[..i].iter().position(|b| b.name == bed.name) {
                return Err(c.invalid(
                    f("name"),
                    format!(
                        "{:?} repeats `bed[{j}].name`: bed names must be distinct",
                        bed.name
                    ),
                ));
            }
            self.check_bed(c, i, &bed.source)?;
        }
        Ok(())
    }

    /// The sizes of bed `bed[i]`.
    fn check_bed(&self, c: &Check, i: usize, source: &BedSource) -> Result<(), JobError> {
        let f = |name: &str| format!("bed[{i}].{name}");
        let d_cm = 2.0 * self.params.radius * 100.0;
        match source {
            BedSource::Rp {
                grains,
                box_cm,
                seed,
            } => {
                self.check_box(c, i, *box_cm)?;
                let layer = (((box_cm / d_cm).powi(2) + 1e-9).floor() as u64).max(1);
                c.int(
                    &IntRange::new(layer, ranges::MAX_RP_GRAINS),
                    &f("grains"),
                    (*grains).into(),
                    &format!(
                        "at least one layer of grains, (box / d)^2, in the {} cm box",
                        num(*box_cm)
                    ),
                )?;
                c.int(&ranges::SEED, &f("seed"), *seed, "")?;
            }
            BedSource::Fcc {
                layers,
                box_cm,
                quarter_turns,
            } => {
                self.check_box(c, i, *box_cm)?;
                c.int(&ranges::FCC_LAYERS, &f("layers"), (*layers).into(), "")?;
                c.int(
                    &ranges::FCC_QUARTER_TURNS,
                    &f("quarter_turns"),
                    (*quarter_turns).into(),
                    "",
                )?;
            }
            BedSource::File { path } => {
                if path.trim().is_empty() {
                    return Err(c.invalid(f("path"), "is empty; name a bed file"));
                }
            }
        }
        Ok(())
    }

    /// A built bed's box must hold the incident circle (radius 3 grain diameters,
    /// paper Sect. 2.4) with a grain radius to spare on each side: 14 r.
    fn check_box(&self, c: &Check, i: usize, box_cm: f64) -> Result<(), JobError> {
        // Rounded to 1e-9 cm so that 14 x 0.005 m reads as the 7 cm it means.
        let lo = (14.0 * self.params.radius * 100.0 * 1e9).round() / 1e9;
        c.range_because(
            &Range::new(End::Closed(lo), End::Closed(ranges::MAX_BOX_CM), "cm"),
            &format!("bed[{i}].box_cm"),
            box_cm,
            "the incident circle, radius 3 grain diameters, must fit with a grain radius to spare",
        )?;
        let bp = self.bed_params_for(box_cm / 100.0);
        bp.validate().map_err(|e| JobError::OutOfRange {
            file: self.source.clone(),
            field: format!("bed[{i}].box_cm (params.{})", e.field),
            value: num(e.value),
            allowed: e.allowed.to_string(),
        })
    }

    /// Every launch of the sweep must start inside its bed's box (checked last, so
    /// the other errors of a job come first).
    fn check_launches(&self, c: &Check) -> Result<(), JobError> {
        for (i, bed) in self.beds.iter().enumerate() {
            let Some(side) = bed.box_side_m() else {
                continue;
            };
            let bp = self.bed_params_for(side);
            for &v in &self.speeds_m_s {
                for &a in &self.angles_deg {
                    crate::impact::check_launch_fits(&bp, v, a)
                        .map_err(|m| c.invalid(format!("bed[{i}].box_cm"), m.to_string()))?;
                }
            }
        }
        Ok(())
    }

    /// [`Job::check_launches`] for bed `i`, read from its file `path`: its box is in the
    /// file, so only loading the job (not parsing its text) can check it.
    pub(super) fn check_file_bed_launches(
        &self,
        c: &Check,
        i: usize,
        path: &std::path::Path,
    ) -> Result<(), JobError> {
        let field = format!("bed[{i}].path");
        let bed = crate::bed::file::read_bed(path)
            .map_err(|e| c.invalid(field.clone(), format!("cannot be read: {e}")))?;
        for &v in &self.speeds_m_s {
            for &a in &self.angles_deg {
                crate::impact::check_launch_fits(&bed.params, v, a).map_err(|m| {
                    c.invalid(field.clone(), format!("the bed of {}: {m}", path.display()))
                })?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_limits_round_down_to_what_they_show() {
        assert_eq!(round_down_3(8.930702400394243e-7), 8.93e-7);
        assert_eq!(round_down_3(2.679e-5), 2.67e-5);
        assert_eq!(num(round_down_3(123456.0)), "123000");
    }
}
