//! An impact's state file: its options, its world, then each observer's part, so that
//! [`ImpactRun::resume`] continues bit for bit where [`ImpactRun::save`] stopped.

use super::saved::Saved;
use super::shortcuts::records_match;
use super::{ImpactError, ImpactOptions, ImpactRun, TailMark};
use crate::bed::Bed;
use crate::impact::record::{Crossing, TrajectoryFrame};
use crate::model::Params;
use crate::store::{Decoder, Encoder, StateKind};
use crate::world::{World, WorldSnapshot};
use glam::DVec3;
use std::time::Instant;

/// Kind of the state file an impact in progress is saved to.
pub const IMPACT_STATE: StateKind = StateKind {
    name: "impact",
    magic: *b"\x89SPLIMP\n",
    // 4: the world carries the live bound its force pass took.
    version: 4,
};

impl ImpactRun<'_> {
    /// The observers' parts in the order of the state file.
    fn parts(&self) -> [&dyn Saved; 7] {
        [
            &self.detector.tracks,
            &self.active_set,
            &self.detector.crossings,
            &self.recorder,
            &self.stop,
            &self.tally,
            &self.audit,
        ]
    }

    /// The same parts, in the same order, to restore.
    fn parts_mut(&mut self) -> [&mut dyn Saved; 7] {
        [
            &mut self.detector.tracks,
            &mut self.active_set,
            &mut self.detector.crossings,
            &mut self.recorder,
            &mut self.stop,
            &mut self.tally,
            &mut self.audit,
        ]
    }
}

impl<'b> ImpactRun<'b> {
    /// Everything needed to continue this impact exactly (see [`ImpactRun::resume`]):
    /// the payload of an [`IMPACT_STATE`] file.
    pub fn save(&self) -> Vec<u8> {
        let mut e = Encoder::default();
        e.str(&serde_json::to_string(&self.opts).expect("options serialize"));
        self.world.snapshot().encode(&mut e);
        for part in self.parts() {
            part.save(&mut e);
        }
        // Only a run-on impact watches the reach rule: other states keep their format.
        if let Some(w) = &self.watch {
            e.opt_f64(w.bed_quiet_s);
            e.opt_f64(w.spent_s);
        }
        e.buf
    }

    /// The impact index a saved state belongs to (to tell a spent state from the
    /// next impact's).
    pub fn saved_impact_index(payload: &[u8]) -> Result<u32, ImpactError> {
        let opts = Decoder::new(payload).str()?;
        let v: serde_json::Value = serde_json::from_str(&opts)?;
        v.get("impact_index")
            .and_then(|i| i.as_u64())
            .and_then(|i| u32::try_from(i).ok())
            .ok_or(ImpactError::NoImpactIndex)
    }

    /// Continues an impact saved by [`ImpactRun::save`] on the same bed with the same
    /// options; a state of other options or a damaged payload is an error.
    pub fn resume(
        bed: &'b Bed,
        opts: &ImpactOptions,
        payload: &[u8],
    ) -> Result<ImpactRun<'b>, ImpactError> {
        let started = Instant::now();
        let mut d = Decoder::new(payload);
        check_options(&d.str()?, opts)?;
        let world = restore_world(&mut d, bed, opts)?;
        let grains = world.len();
        let mut run = ImpactRun::assemble(bed, opts, world, started);
        for part in run.parts_mut() {
            part.restore(&mut d, grains)?;
        }
        if let Some(w) = run.watch.as_mut() {
            w.bed_quiet_s = d.opt_f64()?;
            w.spent_s = d.opt_f64()?;
        }
        d.finish()?;
        run.tail = TailMark::unknown(run.detector.crossings.ejections.len());
        Ok(run)
    }
}

/// Refuses a state saved with other options than `opts`: the same text, or the same
/// JSON by [`records_match`] (a state whose text is not JSON has other options).
fn check_options(saved: &str, opts: &ImpactOptions) -> Result<(), ImpactError> {
    let ours = serde_json::to_string(opts).expect("options serialize");
    let same = saved == ours
        || serde_json::from_str(saved).is_ok_and(|v| {
            records_match(&v, &serde_json::to_value(opts).expect("options serialize"))
        });
    if same {
        return Ok(());
    }
    Err(ImpactError::OtherOptions {
        saved: saved.to_string(),
        ours,
    })
}

/// The saved world, checked against the bed: the bed's parameters (the step aside)
/// and its grains with the incident grain.
fn restore_world(d: &mut Decoder, bed: &Bed, opts: &ImpactOptions) -> Result<World, ImpactError> {
    let mut snap = WorldSnapshot::decode_with(d, opts.model.is_some(), !opts.normal.is_paper())?;
    if opts.model.is_some_and(|m| m.rolling.is_some()) {
        snap.decode_rolling(d)?;
    }
    if opts.shortcuts.multirate().is_some() {
        snap.decode_multirate(d)?;
    }
    let expect = super::step::world_params(bed, &opts.shortcuts);
    let p = &snap.params;
    if (Params {
        dt: expect.dt,
        ..p.clone()
    }) != expect
    {
        return Err(ImpactError::OtherParams);
    }
    let world = World::restore(snap)?;
    let expected = bed.positions.len() + 1;
    if world.len() != expected {
        return Err(ImpactError::OtherGrainCount {
            saved: world.len(),
            expected,
        });
    }
    Ok(world)
}

pub(crate) fn encode_crossing(e: &mut Encoder, c: &Crossing) {
    e.u32(c.grain);
    e.f64(c.time);
    e.vec3(DVec3::from(c.position));
    e.vec3(DVec3::from(c.velocity));
}

pub(crate) fn decode_crossing(d: &mut Decoder) -> Result<Crossing, ImpactError> {
    Ok(Crossing {
        grain: d.u32()?,
        time: d.f64()?,
        position: d.vec3()?.to_array(),
        velocity: d.vec3()?.to_array(),
    })
}

/// Writes a frame; its spins only with `spins` (the friction option), so a
/// frictionless state keeps its format.
pub(crate) fn encode_frame(e: &mut Encoder, f: &TrajectoryFrame, spins: bool) {
    e.f64(f.time);
    e.u32s(&f.grains);
    let quantities: &[&Vec<[f64; 3]>] = if spins {
        &[&f.positions, &f.velocities, &f.spins]
    } else {
        &[&f.positions, &f.velocities]
    };
    for q in quantities {
        e.len(q.len());
        for p in q.iter() {
            e.vec3(DVec3::from(*p));
        }
    }
}

/// Reads what [`encode_frame`] wrote with the same `spins`.
pub(crate) fn decode_frame(d: &mut Decoder, spins: bool) -> Result<TrajectoryFrame, ImpactError> {
    let time = d.f64()?;
    let grains = d.u32s()?;
    let mut q = [Vec::new(), Vec::new(), Vec::new()];
    let read = if spins { 3 } else { 2 };
    for v in q.iter_mut().take(read) {
        let k = d.len(24)?;
        *v = (0..k)
            .map(|_| d.vec3().map(|x| x.to_array()))
            .collect::<Result<_, _>>()?;
    }
    let [positions, velocities, spin] = q;
    if positions.len() != grains.len()
        || velocities.len() != grains.len()
        || (spins && spin.len() != grains.len())
    {
        return Err(ImpactError::FrameLengths);
    }
    Ok(TrajectoryFrame {
        time,
        grains,
        positions,
        velocities,
        spins: spin,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_saved_with_the_retired_null_field_are_these_options() {
        let opts = ImpactOptions::new(25.0, 40.0, 3);
        let ours = serde_json::to_string(&opts).unwrap();
        // The options text as a state of settings with `freeze_radius` holds it.
        let saved = ours.replacen(
            "\"early_stop\":true",
            "\"early_stop\":true,\"freeze_radius\":null",
            1,
        );
        assert_ne!(saved, ours);
        check_options(&saved, &opts).unwrap();
        let frozen = saved.replace("null", "0.08");
        let err = check_options(&frozen, &opts).unwrap_err().to_string();
        assert!(err.contains("other options"), "{err}");
    }
}
