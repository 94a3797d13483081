//! The audit of a hard case: energy budget, overlaps and tunnelling, taken at every
//! check when [`ImpactRun::enable_audit`](super::ImpactRun::enable_audit) is on.

use super::check::Survey;
use super::saved::Saved;
use super::ImpactError;
use crate::store::{Decoder, Encoder};
use crate::world::World;
use serde::Serialize;

/// The checks of a hard case (issue: energy budget, overlaps, tunnelling), taken at
/// every stop-rule check when [`ImpactRun::enable_audit`](super::ImpactRun::enable_audit)
/// is on.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Audit {
    /// Largest |E(t) - E(0)| / E_I seen, E = kinetic + potential + elastic + dissipated
    /// work + energy removed (sleeping and departed grains).
    pub energy_error_max: f64,
    /// Largest grain-grain or grain-wall overlap seen, over r.
    pub max_overlap_over_r: f64,
    /// Grains found below the floor or outside a side wall below its top.
    pub tunnelled: u32,
    pub checks: u64,
    /// E(0) (J).
    #[serde(rename = "energy_start_j")]
    e0: f64,
}

impl Audit {
    /// The audit from the world's energy now.
    pub(crate) fn start(world: &World) -> Audit {
        Audit {
            e0: world.energy().total(),
            ..Audit::default()
        }
    }

    /// Takes the checks at a check, before its departures and sleepers change the
    /// world; `e_i` is E_I (J).
    pub(crate) fn after_check(&mut self, world: &World, survey: &Survey, e_i: f64) {
        let r = world.params().radius;
        let e = world.energy().total();
        self.energy_error_max = self.energy_error_max.max((e - self.e0).abs() / e_i);
        let worst = world
            .contacts()
            .iter()
            .map(|c| c.overlap)
            .fold(0.0, f64::max);
        self.max_overlap_over_r = self.max_overlap_over_r.max(worst / r);
        self.tunnelled += survey.tunnelled;
        self.checks += 1;
    }
}

/// An impact's audit, when enabled.
impl Saved for Option<Audit> {
    fn save(&self, e: &mut Encoder) {
        e.bool(self.is_some());
        let a = self.clone().unwrap_or_default();
        for v in [a.energy_error_max, a.max_overlap_over_r, a.e0] {
            e.f64(v);
        }
        e.u32(a.tunnelled);
        e.u64(a.checks);
    }

    fn restore(&mut self, d: &mut Decoder, _grains: usize) -> Result<(), ImpactError> {
        let audited = d.bool()?;
        let a = Audit {
            energy_error_max: d.f64()?,
            max_overlap_over_r: d.f64()?,
            e0: d.f64()?,
            tunnelled: d.u32()?,
            checks: d.u64()?,
        };
        *self = audited.then_some(a);
        Ok(())
    }
}
