//! What the impact looks at every check interval rather than every step: departures
//! over a wall, the kinetic energy and reach of the moving grains, the grains that fall
//! asleep, and the stop rule.

use super::active_set::ActiveSet;
use super::saved::Saved;
use super::shortcuts::{ReachEnergy, StopRuleKind};
use super::{ImpactError, ImpactOptions};
use crate::impact::record::{ReachWatch, StopRule};
use crate::store::{Decoder, Encoder};
use crate::world::{Neighbourhood, Status, World};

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

/// What the reach rule found at a check: whether some grain could still reach z_th,
/// among the grains in contact and among those in flight, and the grains in contact.
#[derive(Default)]
pub(crate) struct Reach {
    pub bed: bool,
    pub flight: bool,
    /// Ids of the active grains in contact (the bed that sleeps while only grains in
    /// flight can still eject).
    pub resting: Vec<usize>,
}

impl Reach {
    /// Looks at every active grain's neighbourhood. A grain can still reach z_th when
    /// its neighbourhood's top plus the height its kinetic energy buys reaches it:
    /// top + sum(|v|^2 / 2) / g >= z_th, the sum over the whole neighbourhood
    /// ([`ReachEnergy::Pooled`]) or over the grain and its richest neighbour
    /// ([`ReachEnergy::Richest`]). Energy reaches a grain through its
    /// contacts, so energy from farther away shows in a nearer neighbourhood first, at
    /// a later check (checks are far closer than a grain's rise). A grain in flight is
    /// its own neighbourhood: z + |v|^2 / 2g, the energy it lands with, and counts only
    /// if it falls back to z_th before `max_time` (the splash it may make on landing
    /// would come later). `eligible(id)`: the grains that may still cross (not yet
    /// ejected; the incident grain until its rebound). `default run on` in
    /// `splash speed-vs-error` counts what the rule misses.
    pub fn take(
        world: &World,
        z_th: f64,
        max_time: f64,
        energy: ReachEnergy,
        eligible: impl Fn(usize) -> bool,
        into: Reach,
    ) -> Reach {
        let g = world.params().gravity;
        let time_left = max_time - world.time();
        let mut r = Reach {
            bed: false,
            flight: false,
            resting: into.resting,
        };
        r.resting.clear();
        world.for_each_neighbourhood(eligible, |n: &Neighbourhood| {
            let per_mass = match energy {
                ReachEnergy::Pooled => n.kinetic_per_mass,
                ReachEnergy::Richest => n.richest_per_mass,
            };
            let can_reach = n.top + per_mass / g >= z_th;
            if n.in_contact {
                r.bed |= can_reach;
                r.resting.push(n.id);
            } else {
                let (z, vz) = (n.position.z, n.velocity.z);
                r.flight |= can_reach && fall_time(z - z_th, vz, g) <= time_left;
            }
        });
        r
    }
}

/// Time (s) a ballistic grain `height` above a level (m; negative: below it), moving
/// up at `vz`, takes to come down to that level: the later root of
/// height + vz t - g t^2 / 2 = 0; zero if it is below the level already.
fn fall_time(height: f64, vz: f64, g: f64) -> f64 {
    if height <= 0.0 {
        return 0.0;
    }
    (vz + (vz * vz + 2.0 * g * height).sqrt()) / g
}

/// Notes in `watch` what `reach`, taken at `time`, found: when the reach rule first
/// found the bed quiet (no grain in contact can still reach z_th) and spent (no grain
/// at all can).
pub(crate) fn note(watch: &mut ReachWatch, reach: &Reach, time: f64) {
    if !reach.bed {
        watch.bed_quiet_s.get_or_insert(time);
        if !reach.flight {
            watch.spent_s.get_or_insert(time);
        }
    }
}

/// What a check decides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Decision {
    Continue,
    /// Only grains in flight can still eject: the bed in contact sleeps until they land.
    SleepBed,
    Stop(StopRule),
}

/// The check schedule and the stop rule.
pub(crate) struct StopCheck {
    check_interval: f64,
    next_check: f64,
    early_stop: bool,
    rule: StopRuleKind,
    ke_stop_fraction: f64,
    max_time: f64,
}

impl StopCheck {
    pub fn new(opts: &ImpactOptions) -> StopCheck {
        StopCheck {
            check_interval: opts.check_interval,
            next_check: opts.check_interval,
            early_stop: opts.shortcuts.early_stop,
            rule: opts.shortcuts.stop_rule,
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

    /// The time cap (s).
    pub fn max_time(&self) -> f64 {
        self.max_time
    }

    /// Whether the reach rule decides (so the check must take a [`Reach`]) once the
    /// incident grain has hit.
    pub fn wants_reach(&self, hit: bool) -> bool {
        self.early_stop && hit && self.rule == StopRuleKind::Reach
    }

    /// The stop rule, once the incident grain has hit. Kinetic energy: no grain can
    /// still reach z_th ballistically and the kinetic energy is below its fraction of
    /// E_I (`e_i`). Reach (`reach`, taken when [`StopCheck::wants_reach`]): no grain
    /// can reach z_th at all; the bed sleeps while only grains in flight can. Else the
    /// time cap.
    pub fn decide(
        &self,
        world: &World,
        survey: &Survey,
        reach: Option<&Reach>,
        hit: bool,
        e_i: f64,
    ) -> Decision {
        let capped = world.time() >= self.max_time;
        if self.early_stop && hit {
            let settled = match (self.rule, reach) {
                // At the cap a grain in flight has no time left to land: the cap ends it.
                (StopRuleKind::Reach, _) if capped => false,
                (StopRuleKind::Reach, Some(r)) if !r.bed && r.flight => {
                    return Decision::SleepBed;
                }
                (StopRuleKind::Reach, Some(r)) => !r.bed && !r.flight,
                (StopRuleKind::Reach, None) => false,
                (StopRuleKind::KineticEnergy, _) => {
                    !survey.can_reach && survey.ke < self.ke_stop_fraction * e_i
                }
            };
            if settled {
                return Decision::Stop(StopRule::Settled);
            }
        }
        if capped {
            return Decision::Stop(StopRule::TimeCap);
        }
        Decision::Continue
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
