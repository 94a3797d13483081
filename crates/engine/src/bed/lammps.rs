//! LAMMPS data files with `atom_style sphere`: import beds settled by the LAMMPS reference
//! (see shared/peers/lammps) and export ours, so both codes can start from the same bed.
//!
//! Only what the model needs is read: the `N atoms` header line, the `Atoms # sphere`
//! section (`id type diameter density x y z [ix iy iz]`) and the optional `Velocities`
//! section (`id vx vy vz [wx wy wz]`; angular velocities are ignored, the model has no
//! rotation). Other header lines and sections (Masses, Pair Coeffs, ...) are skipped.
//! A file whose grains are not this model's grains (diameter, mass) is refused rather
//! than silently re-interpreted.

use super::{Bed, BedKind};
use crate::model::Params;
use crate::store::write_atomic_with;
use glam::DVec3;
use std::f64::consts::PI;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Relative tolerance on each diameter against 2 * radius: data files carry ~17 digits.
const DIAMETER_RTOL: f64 = 1e-9;
/// Relative tolerance on the mass density * (pi/6) * d^3 against `params.mass`; looser
/// because `write_data` prints a density already rounded from mass and diameter.
const MASS_RTOL: f64 = 1e-6;

/// Why a LAMMPS data file could not be read or written. Every variant names the file;
/// line-specific ones give the 1-based line number.
#[derive(Debug, Error)]
pub enum LammpsError {
    #[error("LAMMPS data file {}: cannot {op}: {source}", .path.display())]
    Io {
        path: PathBuf,
        op: &'static str,
        source: io::Error,
    },
    /// A malformed line: wrong field count, a bad number, a duplicate id, a foreign style.
    #[error("LAMMPS data file {}, line {line}: {what}", .path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        what: String,
    },
    /// A well-formed line describing a grain this model does not have.
    #[error(
        "LAMMPS data file {}, line {line}: {what}: the file does not describe this model's grains",
        .path.display()
    )]
    NotThisModel {
        path: PathBuf,
        line: usize,
        what: String,
    },
    /// Whole-file problems: missing header or section, counts that disagree.
    #[error("LAMMPS data file {}: {what}", .path.display())]
    Structure { path: PathBuf, what: String },
    /// A bed that cannot be written as a valid data file.
    #[error("cannot write LAMMPS data file {}: {what}", .path.display())]
    BadBed { path: PathBuf, what: String },
}

/// Which part of the file the current line belongs to.
#[derive(Clone, Copy, PartialEq)]
enum Section {
    Header,
    Atoms,
    Velocities,
    /// A section this reader does not need (Masses, Pair Coeffs, ...).
    Other,
}

/// One parsed line of Atoms or Velocities, kept with its line number for error messages.
struct Entry {
    id: u64,
    v: DVec3,
    line: usize,
}

/// Reads a LAMMPS `atom_style sphere` data file (as `write_data` writes it) into a bed of
/// this model's grains, sorted by atom id. Velocities are zero without a Velocities section.
pub fn read_lammps_data(path: &Path, params: &Params) -> Result<Bed, LammpsError> {
    let file = File::open(path).map_err(|source| LammpsError::Io {
        path: path.to_owned(),
        op: "open",
        source,
    })?;
    let mut reader = Reader {
        path,
        params,
        diameter: params.diameter(),
        line: 0,
    };
    reader.read(BufReader::new(file))
}

struct Reader<'a> {
    path: &'a Path,
    params: &'a Params,
    diameter: f64,
    /// 1-based number of the line being parsed.
    line: usize,
}

impl Reader<'_> {
    fn syntax(&self, what: String) -> LammpsError {
        LammpsError::Syntax {
            path: self.path.to_owned(),
            line: self.line,
            what,
        }
    }

    fn foreign(&self, what: String) -> LammpsError {
        LammpsError::NotThisModel {
            path: self.path.to_owned(),
            line: self.line,
            what,
        }
    }

    fn structure(&self, what: String) -> LammpsError {
        LammpsError::Structure {
            path: self.path.to_owned(),
            what,
        }
    }

    fn read(&mut self, mut input: impl BufRead) -> Result<Bed, LammpsError> {
        let mut header_atoms: Option<usize> = None;
        let mut atoms: Option<Vec<Entry>> = None;
        let mut velocities: Option<Vec<Entry>> = None;
        let mut section = Section::Header;
        let mut buf = String::new();
        loop {
            buf.clear();
            let n = input
                .read_line(&mut buf)
                .map_err(|source| LammpsError::Io {
                    path: self.path.to_owned(),
                    op: "read",
                    source,
                })?;
            if n == 0 {
                break;
            }
            self.line += 1;
            // LAMMPS always skips the first line: it is a title, not data.
            if self.line == 1 {
                continue;
            }
            let (content, comment) = match buf.split_once('#') {
                Some((c, rest)) => (c.trim(), rest.trim()),
                None => (buf.trim(), ""),
            };
            if content.is_empty() {
                continue;
            }
            // Header and section lines start with a number; section keywords with a letter.
            if content.starts_with(|c: char| c.is_ascii_alphabetic()) {
                section = self.section_start(content, comment, &mut atoms, &mut velocities)?;
                continue;
            }
            match section {
                Section::Header => {
                    if let Some(count) = content.strip_suffix("atoms") {
                        // "N atoms", not "N atom types" (which does not end in "atoms").
                        let count = count.trim();
                        let n = count.parse().map_err(|_| {
                            self.syntax(format!("bad atom count `{count}` in `{content}`"))
                        })?;
                        header_atoms = Some(n);
                    }
                }
                Section::Atoms => {
                    let entry = self.atom(content)?;
                    atoms.as_mut().expect("in Atoms").push(entry);
                }
                Section::Velocities => {
                    let entry = self.velocity(content)?;
                    velocities.as_mut().expect("in Velocities").push(entry);
                }
                Section::Other => {}
            }
        }
        let header_atoms =
            header_atoms.ok_or_else(|| self.structure("no `N atoms` line in the header".into()))?;
        let atoms = atoms.ok_or_else(|| self.structure("no Atoms section".into()))?;
        self.assemble(header_atoms, atoms, velocities)
    }

    /// Handles a section keyword line; Atoms and Velocities may appear once each.
    fn section_start(
        &self,
        keyword: &str,
        comment: &str,
        atoms: &mut Option<Vec<Entry>>,
        velocities: &mut Option<Vec<Entry>>,
    ) -> Result<Section, LammpsError> {
        let (slot, section) = match keyword {
            "Atoms" => {
                // write_data names the style in the comment; without one, the column
                // count check below still rejects other layouts.
                if !comment.is_empty() && comment != "sphere" {
                    return Err(self.syntax(format!(
                        "Atoms section is for atom_style `{comment}`, expected `sphere`"
                    )));
                }
                (atoms, Section::Atoms)
            }
            "Velocities" => (velocities, Section::Velocities),
            _ => return Ok(Section::Other),
        };
        if slot.is_some() {
            return Err(self.syntax(format!("second {keyword} section")));
        }
        *slot = Some(Vec::new());
        Ok(section)
    }

    /// Splits a line into at most `N` fields; more or fewer than `allowed` is an error.
    fn fields<'l, const N: usize>(
        &self,
        content: &'l str,
        allowed: [usize; 2],
        layout: &str,
    ) -> Result<([&'l str; N], usize), LammpsError> {
        let mut out = [""; N];
        let mut count = 0;
        for token in content.split_ascii_whitespace() {
            if count < N {
                out[count] = token;
            }
            count += 1;
        }
        if !allowed.contains(&count) {
            return Err(self.syntax(format!(
                "{count} fields, expected `{layout}` ({} or {} fields)",
                allowed[0], allowed[1]
            )));
        }
        Ok((out, count))
    }

    fn id(&self, token: &str) -> Result<u64, LammpsError> {
        match token.parse::<u64>() {
            Ok(id) if id > 0 => Ok(id),
            _ => Err(self.syntax(format!(
                "bad atom id `{token}` (expected a positive integer)"
            ))),
        }
    }

    fn number(&self, token: &str, name: &str) -> Result<f64, LammpsError> {
        match token.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(self.syntax(format!("non-finite {name} `{token}`"))),
            Err(_) => Err(self.syntax(format!("bad number `{token}` for {name}"))),
        }
    }

    fn vec3(&self, tokens: &[&str], names: [&str; 3]) -> Result<DVec3, LammpsError> {
        Ok(DVec3::new(
            self.number(tokens[0], names[0])?,
            self.number(tokens[1], names[1])?,
            self.number(tokens[2], names[2])?,
        ))
    }

    /// `id type diameter density x y z [ix iy iz]`, checked against this model's grain.
    fn atom(&self, content: &str) -> Result<Entry, LammpsError> {
        const LAYOUT: &str = "id type diameter density x y z [ix iy iz]";
        let (f, count) = self.fields::<10>(content, [7, 10], LAYOUT)?;
        let id = self.id(f[0])?;
        f[1].parse::<u64>()
            .map_err(|_| self.syntax(format!("bad atom type `{}`", f[1])))?;
        let d = self.number(f[2], "diameter")?;
        let density = self.number(f[3], "density")?;
        if (d - self.diameter).abs() > DIAMETER_RTOL * self.diameter {
            return Err(self.foreign(format!(
                "atom {id} has diameter {d}, expected {} (2 * radius) within {DIAMETER_RTOL:e} relative",
                self.diameter
            )));
        }
        let mass = density * (PI / 6.0) * d * d * d;
        if (mass - self.params.mass).abs() > MASS_RTOL * self.params.mass {
            return Err(self.foreign(format!(
                "atom {id} has density {density}, so mass {mass:e} kg, expected {:e} kg within \
                 {MASS_RTOL:e} relative",
                self.params.mass
            )));
        }
        let position = self.vec3(&f[4..7], ["position x", "position y", "position z"])?;
        if count == 10 && f[7..10].iter().any(|t| t.parse::<i64>() != Ok(0)) {
            return Err(self.foreign(format!(
                "atom {id} has image flags `{} {} {}`, but the walled box has no periodic boundary",
                f[7], f[8], f[9]
            )));
        }
        Ok(Entry {
            id,
            v: position,
            line: self.line,
        })
    }

    /// `id vx vy vz [wx wy wz]`; the angular part is ignored.
    fn velocity(&self, content: &str) -> Result<Entry, LammpsError> {
        let (f, _) = self.fields::<7>(content, [4, 7], "id vx vy vz [wx wy wz]")?;
        Ok(Entry {
            id: self.id(f[0])?,
            v: self.vec3(&f[1..4], ["vx", "vy", "vz"])?,
            line: self.line,
        })
    }

    /// Sorts by id and checks the counts and id sets agree.
    fn assemble(
        &self,
        header_atoms: usize,
        mut atoms: Vec<Entry>,
        velocities: Option<Vec<Entry>>,
    ) -> Result<Bed, LammpsError> {
        if atoms.len() != header_atoms {
            return Err(self.structure(format!(
                "header says {header_atoms} atoms but the Atoms section lists {}",
                atoms.len()
            )));
        }
        sort_unique(&mut atoms, self.path, "Atoms")?;
        let velocities = match velocities {
            None => vec![DVec3::ZERO; atoms.len()],
            Some(mut vels) => {
                if vels.len() != atoms.len() {
                    return Err(self.structure(format!(
                        "Velocities lists {} atoms, Atoms lists {}",
                        vels.len(),
                        atoms.len()
                    )));
                }
                sort_unique(&mut vels, self.path, "Velocities")?;
                // Same length, both sorted and unique: the first differing id is either a
                // velocity without an atom or an atom without a velocity.
                if let Some((a, v)) = atoms.iter().zip(&vels).find(|(a, v)| a.id != v.id) {
                    return Err(if v.id < a.id {
                        LammpsError::Syntax {
                            path: self.path.to_owned(),
                            line: v.line,
                            what: format!(
                                "Velocities lists atom id {}, which Atoms does not",
                                v.id
                            ),
                        }
                    } else {
                        self.structure(format!(
                            "atom id {} (line {}) has no line in the Velocities section",
                            a.id, a.line
                        ))
                    });
                }
                vels.into_iter().map(|e| e.v).collect()
            }
        };
        Ok(Bed {
            kind: BedKind::Imported,
            params: self.params.clone(),
            seed: 0,
            positions: atoms.into_iter().map(|e| e.v).collect(),
            velocities,
            notes: format!("imported from {}", self.path.display()),
            friction: None,
        })
    }
}

/// Sorts entries by id (LAMMPS writes them in processor order) and refuses duplicates.
fn sort_unique(entries: &mut [Entry], path: &Path, section: &str) -> Result<(), LammpsError> {
    entries.sort_unstable_by_key(|e| e.id);
    match entries.windows(2).find(|w| w[0].id == w[1].id) {
        None => Ok(()),
        Some(w) => {
            let (first, second) = if w[0].line < w[1].line {
                (&w[0], &w[1])
            } else {
                (&w[1], &w[0])
            };
            Err(LammpsError::Syntax {
                path: path.to_owned(),
                line: second.line,
                what: format!(
                    "atom id {} appears again in {section} (first on line {})",
                    second.id, first.line
                ),
            })
        }
    }
}

/// Writes `bed` as a data file LAMMPS reads with `atom_style sphere` (`read_data`): one atom
/// type, ids from 1 in bed order, floats in Rust's shortest round-trip form, so
/// [`read_lammps_data`] gives back bit-identical positions and velocities. The box is
/// 0..box_side laterally and 0..max(wall_height, z_max + 10 r) vertically, widened only
/// where a grain centre lies outside it (read_data refuses atoms outside the box).
pub fn write_lammps_data(path: &Path, bed: &Bed) -> Result<(), LammpsError> {
    let bad = |what: String| LammpsError::BadBed {
        path: path.to_owned(),
        what,
    };
    let p = &bed.params;
    p.validate().map_err(|e| bad(e.to_string()))?;
    if bed.positions.len() != bed.velocities.len() {
        return Err(bad(format!(
            "{} positions but {} velocities",
            bed.positions.len(),
            bed.velocities.len()
        )));
    }
    for (i, (x, v)) in bed.positions.iter().zip(&bed.velocities).enumerate() {
        if !x.is_finite() || !v.is_finite() {
            return Err(bad(format!("grain {i} has position {x}, velocity {v}")));
        }
    }

    let r = p.radius;
    let (lo, hi) = bed
        .positions
        .iter()
        .fold((DVec3::ZERO, DVec3::ZERO), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    // Centres outside the nominal box (splashed grains) widen it by r beyond them, so
    // read_data keeps them; z gets headroom above the bed.
    let below = |l: f64| if l < 0.0 { l - r } else { 0.0 };
    let above = |h: f64| if h < p.box_side { p.box_side } else { h + r };
    let box_lo = DVec3::new(below(lo.x), below(lo.y), below(lo.z));
    let box_hi = DVec3::new(above(hi.x), above(hi.y), p.wall_height.max(hi.z + 10.0 * r));

    let d = p.diameter();
    let density = p.mass / ((PI / 6.0) * d * d * d);
    let n = bed.positions.len();
    write_atomic_with(path, |w| {
        writeln!(
            w,
            "LAMMPS data file written by splash (atom_style sphere): {:?} bed, seed {}, {n} grains",
            bed.kind, bed.seed
        )?;
        writeln!(w, "\n{n} atoms\n1 atom types\n")?;
        writeln!(w, "{} {} xlo xhi", box_lo.x, box_hi.x)?;
        writeln!(w, "{} {} ylo yhi", box_lo.y, box_hi.y)?;
        writeln!(w, "{} {} zlo zhi", box_lo.z, box_hi.z)?;
        writeln!(w, "\nAtoms # sphere\n")?;
        for (i, x) in bed.positions.iter().enumerate() {
            writeln!(
                w,
                "{} 1 {d:e} {density:e} {:e} {:e} {:e}",
                i + 1,
                x.x,
                x.y,
                x.z
            )?;
        }
        writeln!(w, "\nVelocities\n")?;
        for (i, v) in bed.velocities.iter().enumerate() {
            writeln!(w, "{} {:e} {:e} {:e} 0 0 0", i + 1, v.x, v.y, v.z)?;
        }
        Ok(())
    })
    .map_err(|f| LammpsError::Io {
        path: path.to_owned(),
        op: f.op,
        source: f.source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bed::test_support::{bits, Lcg};
    use std::fs;

    fn scratch(name: &str) -> PathBuf {
        crate::bed::test_support::scratch("lammps", name)
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let dir = scratch("roundtrip");
        let path = dir.join("bed.data");
        let params = Params::default();
        let mut rng = Lcg(99);
        let n = 400;
        let mut positions: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rng.unit(), rng.unit(), rng.unit() * 0.2) * params.box_side)
            .collect();
        let mut velocities: Vec<DVec3> = (0..n)
            .map(|_| {
                DVec3::new(
                    rng.unit() - 0.5,
                    rng.unit() - 0.5,
                    (rng.unit() - 0.5) * 1e-9,
                )
            })
            .collect();
        velocities[0] = DVec3::new(-0.0, 5e-324, -1e300);
        positions[1] = DVec3::new(0.1 + 0.2, 1e-20, 0.0);
        let bed = Bed {
            kind: BedKind::Rp,
            params: params.clone(),
            seed: 7,
            positions,
            velocities,
            notes: String::new(),
            friction: None,
        };
        write_lammps_data(&path, &bed).unwrap();
        let back = read_lammps_data(&path, &params).unwrap();
        assert_eq!(bits(&back.positions), bits(&bed.positions));
        assert_eq!(bits(&back.velocities), bits(&bed.velocities));
        assert_eq!(back.kind, BedKind::Imported);
        assert!(back.notes.starts_with("imported from "), "{}", back.notes);
        let text = fs::read_to_string(&path).unwrap();
        assert!(text.contains("\n0 0.35 xlo xhi\n"), "{}", &text[..300]);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A small hand-written file: Masses section to skip, ids out of order, image flags.
    const SMALL: &str = "\
LAMMPS data file via write_data, version 29 Sep 2021, timestep = 0

3 atoms
1 atom types

0 0.35 xlo xhi
0 0.35 ylo yhi
0 0.2 zlo zhi

Masses

1 0.0001

Atoms # sphere

3 1 0.01 190.98593171027443 0.3 0.3 0.005 0 0 0
1 1 0.01 190.98593171027443 0.1 0.1 0.005 0 0 0
2 1 0.01 190.98593171027443 0.2 0.2 0.005 0 0 0

Velocities

2 0 2 0 0 0 0
1 0 1 0 0 0 0
3 0 3 0 0 0 0
";

    /// Writes `text` to a scratch file and reads it with the default parameters.
    fn read_text(name: &str, text: &str) -> Result<Bed, LammpsError> {
        let dir = scratch(name);
        let path = dir.join("in.data");
        fs::write(&path, text).unwrap();
        let result = read_lammps_data(&path, &Params::default());
        fs::remove_dir_all(&dir).unwrap();
        result
    }

    #[test]
    fn sorts_by_id_and_skips_other_sections() {
        let bed = read_text("small", SMALL).unwrap();
        let xs: Vec<f64> = bed.positions.iter().map(|p| p.x).collect();
        assert_eq!(xs, [0.1, 0.2, 0.3]);
        let vys: Vec<f64> = bed.velocities.iter().map(|v| v.y).collect();
        assert_eq!(vys, [1.0, 2.0, 3.0]);

        let no_vel = SMALL.split("\nVelocities").next().unwrap();
        let bed = read_text("novel", no_vel).unwrap();
        assert!(bed.velocities.iter().all(|v| *v == DVec3::ZERO));
    }

    #[test]
    fn wrong_diameter_is_refused_with_line_number() {
        let text = SMALL.replace("2 1 0.01 ", "2 1 0.012 ");
        let err = read_text("diameter", &text).unwrap_err();
        assert!(
            matches!(err, LammpsError::NotThisModel { line: 18, .. }),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains("line 18"), "{msg}");
        assert!(msg.contains("diameter 0.012"), "{msg}");
        assert!(msg.contains("in.data"), "{msg}");
    }

    #[test]
    fn other_malformed_files_are_refused() {
        let err =
            read_text("mass", &SMALL.replace("190.98593171027443 0.1", "2500 0.1")).unwrap_err();
        assert!(
            matches!(err, LammpsError::NotThisModel { line: 17, .. }),
            "{err:?}"
        );
        assert!(err.to_string().contains("density 2500"), "{err}");

        let err =
            read_text("number", &SMALL.replace("0.2 0.2 0.005", "0.2 0.2x 0.005")).unwrap_err();
        assert!(
            matches!(err, LammpsError::Syntax { line: 18, .. }),
            "{err:?}"
        );
        assert!(
            err.to_string().contains("bad number `0.2x` for position y"),
            "{err}"
        );

        let err = read_text("count", &SMALL.replace("3 atoms", "4 atoms")).unwrap_err();
        assert!(err
            .to_string()
            .contains("header says 4 atoms but the Atoms section lists 3"));

        let no_atoms = SMALL.replace("Atoms # sphere", "Bonds");
        let err = read_text("noatoms", &no_atoms).unwrap_err();
        assert!(err.to_string().contains("no Atoms section"), "{err}");

        let err = read_text("style", &SMALL.replace("# sphere", "# atomic")).unwrap_err();
        assert!(err.to_string().contains("atom_style `atomic`"), "{err}");

        let err = read_text("dup", &SMALL.replace("\n2 1 0.01", "\n1 1 0.01")).unwrap_err();
        assert!(err.to_string().contains("atom id 1 appears again"), "{err}");

        let err =
            read_text("image", &SMALL.replace("0.005 0 0 0\n1", "0.005 1 0 0\n1")).unwrap_err();
        assert!(err.to_string().contains("image flags"), "{err}");

        let err = read_text("vel", &SMALL.replace("\n3 0 3", "\n4 0 3")).unwrap_err();
        assert!(
            err.to_string().contains("atom id 3 (line 16) has no line"),
            "{err}"
        );
    }

    /// A bed of 8,000 grains poured and settled by LAMMPS itself (`tests/data/`,
    /// written by its `write_data`): a real file of the other code, not one of ours.
    #[test]
    fn reads_the_lammps_settled_bed() {
        let src =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/bed8k_settled.data.zst");
        let dir = scratch("bed8k");
        let path = dir.join("bed8k_settled.data");
        {
            let mut out = File::create(&path).unwrap();
            zstd::stream::copy_decode(File::open(&src).unwrap(), &mut out).unwrap();
        }
        let params = Params::default();
        let bed = read_lammps_data(&path, &params).unwrap();
        eprintln!("{}: {} grains", src.display(), bed.positions.len());
        assert_eq!(bed.positions.len(), 8000);
        let side = params.box_side;
        for p in &bed.positions {
            assert!(p.x > 0.0 && p.x < side && p.y > 0.0 && p.y < side, "{p}");
            assert!(p.z > 0.0 && p.z < side, "{p}");
        }
        // The file lists atom 7118 first: sorting must put it at index 7117, exactly.
        assert_eq!(
            bed.positions[7117],
            DVec3::new(
                0.004999982258577724,
                0.004999751815262785,
                0.004999941529403323
            )
        );
        assert_eq!(bed.velocities[7117].z, 8.570270553973e-09);

        // And it survives our writer unchanged.
        let again = dir.join("again.data");
        write_lammps_data(&again, &bed).unwrap();
        let back = read_lammps_data(&again, &params).unwrap();
        assert_eq!(bits(&back.positions), bits(&bed.positions));
        assert_eq!(bits(&back.velocities), bits(&bed.velocities));
        fs::remove_dir_all(&dir).unwrap();
    }
}
