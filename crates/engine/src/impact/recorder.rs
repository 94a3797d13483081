//! The recorder: frames of the logged grains (those the detector captured) every
//! sample interval, and one at the end.

use super::saved::Saved;
use super::state::{decode_frame, encode_frame};
use super::ImpactError;
use crate::impact::record::TrajectoryFrame;
use crate::store::{Decoder, Encoder};
use crate::world::{Status, World};

/// The trajectory frames of one impact.
pub(crate) struct Recorder {
    sample_interval: f64,
    /// Whether frames hold spins (the friction option is on).
    spins: bool,
    next_sample: f64,
    pub frames: Vec<TrajectoryFrame>,
}

impl Recorder {
    pub fn new(sample_interval: f64, spins: bool) -> Recorder {
        Recorder {
            sample_interval,
            spins,
            next_sample: 0.0,
            frames: Vec::new(),
        }
    }

    /// Before each step: a frame of the state the step starts from when a sample is due.
    pub fn before_step(&mut self, world: &World, captured: &[bool]) {
        if world.time() >= self.next_sample - 1e-15 {
            self.frames.push(frame(world, captured, self.spins));
            self.next_sample += self.sample_interval;
        }
    }

    /// The frames with the last one, of the state the impact ended in.
    pub fn finish(mut self, world: &World, captured: &[bool]) -> Vec<TrajectoryFrame> {
        self.frames.push(frame(world, captured, self.spins));
        self.frames
    }
}

/// The logged grains' states now, with their spins when `spins`.
fn frame(world: &World, captured: &[bool], spins: bool) -> TrajectoryFrame {
    let mut f = TrajectoryFrame {
        time: world.time(),
        ..Default::default()
    };
    for (id, &c) in captured.iter().enumerate() {
        if c && world.status(id) != Status::Gone {
            f.grains.push(id as u32);
            f.positions.push(world.position(id).to_array());
            f.velocities.push(world.velocity(id).to_array());
            if spins {
                f.spins.push(world.angular_velocity(id).to_array());
            }
        }
    }
    f
}

impl Saved for Recorder {
    fn save(&self, e: &mut Encoder) {
        e.len(self.frames.len());
        for f in &self.frames {
            encode_frame(e, f, self.spins);
        }
        e.f64(self.next_sample);
    }

    fn restore(&mut self, d: &mut Decoder, _grains: usize) -> Result<(), ImpactError> {
        let n = d.len(8)?;
        self.frames = (0..n)
            .map(|_| decode_frame(d, self.spins))
            .collect::<Result<_, _>>()?;
        self.next_sample = d.f64()?;
        Ok(())
    }
}
