//! The active set: a settled bed sleeps (its grains are not integrated), a grain moving
//! faster than the sleep speed wakes the sleepers it reaches, and a grain that stays
//! slow and unaccelerated over the quiet window falls asleep again.

use super::saved::Saved;
use super::{ImpactError, Shortcuts};
use crate::store::{Decoder, Encoder};
use crate::world::{Status, World};
use glam::DVec3;

/// The wake and sleep policy of one impact, and its per-grain quiet windows.
pub(crate) struct ActiveSet {
    enabled: bool,
    sleep_speed: f64,
    sleep_accel: f64,
    sleep_window: f64,
    /// Time between two checks (s): the quiet window counts checks.
    check_interval: f64,
    /// Checks in a row a grain has been slower than the sleep speed, by grain id.
    quiet_checks: Vec<u32>,
    /// Its velocity at the first of them (for the window's mean acceleration).
    quiet_since: Vec<DVec3>,
    /// The grains woken after the last step (kept to reuse its memory).
    woken: Vec<(usize, Status)>,
}

impl ActiveSet {
    pub fn new(shortcuts: &Shortcuts, check_interval: f64, grains: usize) -> ActiveSet {
        ActiveSet {
            enabled: shortcuts.active_set,
            sleep_speed: shortcuts.sleep_speed,
            sleep_accel: shortcuts.sleep_accel,
            sleep_window: shortcuts.sleep_window,
            check_interval,
            quiet_checks: vec![0; grains],
            quiet_since: vec![DVec3::ZERO; grains],
            woken: Vec::new(),
        }
    }

    /// Whether grains sleep at all (else every grain is integrated).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Puts every grain of `world` to sleep (the bed, before the incident grain is
    /// added): a settled bed starts asleep, and contacts wake what the splash reaches.
    pub fn put_bed_to_sleep(world: &mut World) {
        let all: Vec<(usize, Status)> = (0..world.len()).map(|i| (i, Status::Asleep)).collect();
        world.set_statuses(&all);
    }

    /// Wakes every sleeper that an active grain moving faster than the sleep speed
    /// touches or could touch by the next step (gap below two steps' travel). Slow
    /// grains resting on sleepers leave them asleep, as a slow contact with a fixed
    /// obstacle. Returns the grains woken.
    pub fn after_step(&mut self, world: &mut World) -> &[(usize, Status)] {
        let dt = world.params().dt;
        let wake = &mut self.woken;
        wake.clear();
        world.for_each_sleeping_neighbour(self.sleep_speed, |s, gap, v| {
            if gap < 2.0 * v * dt {
                wake.push((s, Status::Active));
            }
        });
        if !wake.is_empty() {
            wake.sort_unstable_by_key(|w| w.0);
            wake.dedup_by_key(|w| w.0);
            world.set_statuses(wake);
            for &(id, _) in wake.iter() {
                self.quiet_checks[id] = 0;
            }
        }
        &self.woken
    }

    /// At a check: whether grain `id`, moving at `v`, falls asleep now (slower than the
    /// sleep speed and unaccelerated over the quiet window).
    pub fn falls_asleep(&mut self, id: usize, v: DVec3) -> bool {
        let q = &mut self.quiet_checks[id];
        if v.length() >= self.sleep_speed {
            *q = 0;
        } else if *q == 0 {
            *q = 1;
            self.quiet_since[id] = v;
        } else {
            *q += 1;
            let span = (*q - 1) as f64 * self.check_interval;
            if span >= self.sleep_window {
                if (v - self.quiet_since[id]).length() < self.sleep_accel * span {
                    return true;
                }
                // Slow but accelerating: start a new window here.
                *q = 1;
                self.quiet_since[id] = v;
            }
        }
        false
    }

    /// Forgets the quiet windows of the grains among `changes` that fall asleep.
    pub fn slept(&mut self, changes: &[(usize, Status)]) {
        for &(id, st) in changes {
            if st == Status::Asleep {
                self.quiet_checks[id] = 0;
            }
        }
    }
}

impl Saved for ActiveSet {
    fn save(&self, e: &mut Encoder) {
        e.u32s(&self.quiet_checks);
        e.vec3s(&self.quiet_since);
    }

    fn restore(&mut self, d: &mut Decoder, grains: usize) -> Result<(), ImpactError> {
        self.quiet_checks = d.u32s()?;
        self.quiet_since = d.vec3s()?;
        super::error::check_lengths(&[self.quiet_checks.len(), self.quiet_since.len()], grains)
    }
}
