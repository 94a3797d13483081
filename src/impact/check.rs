//! What the impact looks at every check interval rather than every step: departures
//! over a wall, the kinetic energy and reach of the moving grains, the grains that fall
//! asleep, and the stop rule.

use super::active_set::ActiveSet;
use super::state::Saved;
use super::{ImpactError, ImpactOptions};
use crate::impact::record::StopRule;
use crate::store::{Decoder, Encoder};
use crate::world::{Status, World};

/// One pass over the active grains at a check.
pub(crate) struct Survey {
    /// Grains leaving the scene and grains falling asleep, in the order found.
    pub changes: Vec<(usize, Status)>,
    /// Kinetic energy of the active grains still in the box (J).
    pub ke: f64,
    /// Whether one of them can still reach z_th ballistically.
    pub can_reach: bool,
    /// Grains found below the floor or outside a side wall below its top.
    pub tunnelled: u32,
}

impl Survey {
    /// Looks at every active grain: one out over a wall's top leaves the scene (one out
    /// below it has tunnelled), the others count towards the energy and the reach and
    /// may fall asleep (the incident grain only once it has hit).
    pub fn take(
        world: &World,
        active_set: &mut ActiveSet,
        z_th: f64,
        incident: usize,
        hit: bool,
    ) -> Survey {
        let p = world.params();
        let (side, wall_top, m, g) = (p.box_side, p.wall_height, p.mass, p.gravity);
        let mut s = Survey {
            changes: Vec::new(),
            ke: 0.0,
            can_reach: false,
            tunnelled: 0,
        };
        let sleeping = active_set.enabled();
        world.for_each_active(|id, x, v, _| {
            if x.z < 0.0 {
                s.tunnelled += 1;
            }
            if x.x < 0.0 || x.x > side || x.y < 0.0 || x.y > side {
                // Out over a wall's top is leaving; out below it is tunnelling.
                if x.z < wall_top {
                    s.tunnelled += 1;
                }
                s.changes.push((id, Status::Gone));
                return;
            }
            s.ke += 0.5 * m * v.length_squared();
            if x.z + v.z.max(0.0).powi(2) / (2.0 * g) >= z_th {
                s.can_reach = true;
            }
            if sleeping && (id != incident || hit) && active_set.falls_asleep(id, v) {
                s.changes.push((id, Status::Asleep));
            }
        });
        s
    }

    /// Grains that left the scene at this check.
    pub fn departures(&self) -> u32 {
        self.changes.iter().filter(|c| c.1 == Status::Gone).count() as u32
    }
}

/// The check schedule and the stop rule.
pub(crate) struct StopCheck {
    check_interval: f64,
    next_check: f64,
    early_stop: bool,
    ke_stop_fraction: f64,
    max_time: f64,
}

impl StopCheck {
    pub fn new(opts: &ImpactOptions) -> StopCheck {
        StopCheck {
            check_interval: opts.check_interval,
            next_check: opts.check_interval,
            early_stop: opts.shortcuts.early_stop,
            ke_stop_fraction: opts.ke_stop_fraction,
            max_time: opts.max_time,
        }
    }

    /// Whether a check is due now (and schedules the next one if so).
    pub fn due(&mut self, world: &World) -> bool {
        if world.time() < self.next_check {
            return false;
        }
        self.next_check += self.check_interval;
        true
    }

    /// The stop rule: settled once the incident grain has hit, no grain can still reach
    /// z_th and the kinetic energy is below its fraction of E_I (`e_i`); else the time
    /// cap.
    pub fn decide(&self, world: &World, survey: &Survey, hit: bool, e_i: f64) -> Option<StopRule> {
        let quiet = survey.ke < self.ke_stop_fraction * e_i;
        if self.early_stop && hit && !survey.can_reach && quiet {
            return Some(StopRule::Settled);
        }
        if world.time() >= self.max_time {
            return Some(StopRule::TimeCap);
        }
        None
    }
}

impl Saved for StopCheck {
    fn save(&self, e: &mut Encoder) {
        e.f64(self.next_check);
    }

    fn restore(&mut self, d: &mut Decoder, _grains: usize) -> Result<(), ImpactError> {
        self.next_check = d.f64()?;
        Ok(())
    }
}
