//! Bringing a scene to rest and holding it there: a light drag while the grains fall,
//! a strong one until they stop, then none.

use crate::model::Params;
use crate::world::World;

/// The rms grain speed (m/s).
pub fn rms_speed(w: &World) -> f64 {
    let n = w.active_len().max(1) as f64;
    (2.0 * w.kinetic_energy() / (n * w.params().mass)).sqrt()
}

/// Runs `w` for `seconds` in chunks of 1 ms, or until `stop` says so after a chunk.
fn run_until(w: &mut World, seconds: f64, mut stop: impl FnMut(&World) -> bool) {
    let chunk = ((1e-3 / w.params().dt).round() as u64).max(1);
    let chunks = (seconds / 1e-3).ceil() as u64;
    for _ in 0..chunks {
        w.run(chunk);
        if stop(w) {
            break;
        }
    }
}

/// Settles a falling scene: drag 5 /s (terminal speed 2 m/s, as `bed`'s pour) until
/// the rms speed is below 1 cm/s (3 s of simulated time at most), then [`stop`].
pub fn settle(w: &mut World) {
    w.set_drag(5.0);
    run_until(w, 3.0, |w| w.time() > 0.05 && rms_speed(w) < 1e-2);
    stop(w);
}

/// Stops a scene that has landed: drag 300 /s (`bed`'s final drag) until the rms speed
/// is below 1 um/s (3 s of simulated time at most); the drag is off afterwards.
pub fn stop(w: &mut World) {
    w.set_drag(300.0);
    run_until(w, 3.0, |w| rms_speed(w) < 1e-6);
    w.set_drag(0.0);
}

/// How still a scene stayed over a hold without drag.
#[derive(Clone, Copy, Debug)]
pub struct Rest {
    /// The largest grain speed seen, every 100 steps (m/s).
    pub speed: f64,
    /// The largest distance any grain moved over the hold (m).
    pub displacement: f64,
}

/// Runs `w` for `seconds` without drag.
pub fn hold(w: &mut World, seconds: f64) -> Rest {
    w.set_drag(0.0);
    let before = w.positions();
    let steps = (seconds / w.params().dt) as u64;
    let mut speed = 0.0_f64;
    for _ in 0..steps.div_ceil(100) {
        w.run(100);
        speed = speed.max(w.max_speed());
    }
    let displacement = before
        .iter()
        .zip(w.positions())
        .map(|(a, b)| (*a - b).length())
        .fold(0.0, f64::max);
    Rest {
        speed,
        displacement,
    }
}

/// The bounds of rest of a grain packing of `params`: delta_0, the grain-grain
/// static overlap under one grain's weight (a grain that moved that far has moved
/// out of its place, not ringing in it), and delta_0 omega_0, the speed of a ringing
/// of that amplitude at the contact's natural frequency omega_0 = sqrt(k / m*),
/// k = 3/2 K delta_0^{1/2} the Hertz spring's stiffness there (Eq. 2).
pub fn rest_bounds(params: &Params) -> Rest {
    let law = params.grain_grain();
    let delta0 = law.static_overlap(params.mass * params.gravity);
    let k = 1.5 * law.hertz * delta0.sqrt();
    Rest {
        speed: delta0 * (k / law.reduced_mass).sqrt(),
        displacement: delta0,
    }
}
