//! Splash's half of a cross-check run: every grain at the fixed step, the traces written
//! into the impact folder's `splash/`.

use super::{read_setup, CrossSetup, SPLASH_DIR};
use super::{CrossError, Result};
use crate::bed::lammps;
use crate::world::World;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Runs Splash on `dir/initial.data`: every grain integrated at the fixed step, for
/// `setup.steps` steps, writing the traces into `dir/splash/` ([`load`], then
/// [`write_traces`]).
pub fn run_splash(dir: &Path) -> Result<()> {
    let (setup, world) = load(dir)?;
    write_traces(dir, &setup, world)
}

/// Reads a prepared impact folder: its set-up and the world of its initial state, with
/// the set-up's damping; refuses a state that does not match the set-up and a step the
/// engine refuses. Writes nothing.
pub fn load(dir: &Path) -> Result<(CrossSetup, World)> {
    let setup = read_setup(dir)?;
    let bed = lammps::read_lammps_data(&dir.join("initial.data"), &setup.params)?;
    let n = bed.positions.len();
    if n != setup.bed_grains + 1 {
        return Err(CrossError::Malformed(format!(
            "{}: {n} atoms, setup.json says {} bed grains + the incident grain",
            dir.join("initial.data").display(),
            setup.bed_grains
        )));
    }
    let mut world =
        World::new(setup.params.clone(), bed.positions, bed.velocities).map_err(|source| {
            CrossError::Params {
                what: "the parameters of setup.json",
                source,
            }
        })?;
    if setup.undamped {
        world.set_damping(false);
    }
    world
        .check_step()
        .map_err(|e| CrossError::Refused(format!("dt {}: {e}", setup.dt())))?;
    Ok((setup, world))
}

/// Integrates `world` (of [`load`]) for `setup.steps` steps, writing the traces into
/// `dir/splash/`.
pub fn write_traces(dir: &Path, setup: &CrossSetup, world: World) -> Result<()> {
    let out = dir.join(SPLASH_DIR);
    fs::create_dir_all(&out).map_err(CrossError::io("creating", &out))?;
    let create = |name: &str| -> Result<BufWriter<File>> {
        let p = out.join(name);
        let f = File::create(&p).map_err(CrossError::io("creating", &p))?;
        Ok(BufWriter::new(f))
    };
    let files = Files {
        incident: create("incident.txt")?,
        probe: create("probe.txt")?,
        above: create("above.txt")?,
    };
    trace(setup, world, files).map_err(CrossError::io("writing", &out))
}

/// The three trace files of `splash/`.
struct Files {
    incident: BufWriter<File>,
    probe: BufWriter<File>,
    above: BufWriter<File>,
}

/// Steps `world` and writes every step of the incident grain and every `setup.every`
/// steps the kinetic energy and the bed grains above z_th.
fn trace(setup: &CrossSetup, mut world: World, files: Files) -> io::Result<()> {
    let Files {
        incident: mut inc,
        mut probe,
        mut above,
    } = files;
    writeln!(inc, "# step x y z vx vy vz (incident grain)")?;
    writeln!(probe, "# step kinetic_energy n_above_z_th")?;
    writeln!(above, "# step ids (LAMMPS ids of bed grains above z_th)")?;
    let id = setup.bed_grains;
    let m = setup.params.mass;
    for step in 0..=setup.steps {
        if step > 0 {
            world.step();
        }
        let (x, v) = (world.position(id), world.velocity(id));
        writeln!(
            inc,
            "{step} {:e} {:e} {:e} {:e} {:e} {:e}",
            x.x, x.y, x.z, v.x, v.y, v.z
        )?;
        if step % setup.every == 0 {
            let vel = world.velocities();
            let ke: f64 = vel.iter().map(|v| 0.5 * m * v.length_squared()).sum();
            let pos = world.positions();
            let ids: Vec<usize> = (0..setup.bed_grains)
                .filter(|&i| pos[i].z > setup.z_th)
                .collect();
            writeln!(probe, "{step} {ke:e} {}", ids.len())?;
            write!(above, "{step}")?;
            for i in ids {
                write!(above, " {}", i + 1)?;
            }
            writeln!(above)?;
        }
    }
    for mut w in [inc, probe, above] {
        w.flush()?;
    }
    Ok(())
}
