//! One code's traces of one impact, read back from its subfolder of the impact folder.

use super::{CrossError, Result};
use super::{LAMMPS_DIR, SPLASH_DIR};
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

/// One code's traces of one impact.
#[derive(Clone, Debug, Default)]
pub struct Traces {
    /// (step, [x, y, z, vx, vy, vz]) of the incident grain, every step.
    pub incident: Vec<(u64, [f64; 6])>,
    /// (step, total kinetic energy (J), bed grains above z_th).
    pub probes: Vec<(u64, f64, u64)>,
    /// (step, LAMMPS ids of the bed grains above z_th).
    pub above: Vec<(u64, Vec<u64>)>,
}

/// Which code wrote an impact folder's traces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Code {
    Splash,
    Lammps,
}

impl Code {
    pub fn dir(self) -> &'static str {
        match self {
            Code::Splash => SPLASH_DIR,
            Code::Lammps => LAMMPS_DIR,
        }
    }
}

fn numbers<T: std::str::FromStr>(path: &Path, line_no: usize, line: &str) -> Result<Vec<T>> {
    line.split_ascii_whitespace()
        .map(|t| {
            t.parse::<T>().map_err(|_| {
                CrossError::Malformed(format!(
                    "{}, line {line_no}: bad number `{t}`",
                    path.display()
                ))
            })
        })
        .collect()
}

/// A malformed line of a trace file.
fn malformed(path: &Path, line_no: usize, what: &str) -> CrossError {
    CrossError::Malformed(format!("{}, line {line_no}: {what}", path.display()))
}

/// Data lines (not blank, not `#` comments) with their 1-based numbers.
fn data_lines(path: &Path) -> Result<Vec<(usize, String)>> {
    let f = File::open(path).map_err(CrossError::io("opening", path))?;
    let mut out = Vec::new();
    for (i, line) in BufReader::new(f).lines().enumerate() {
        let line = line.map_err(CrossError::io("reading", path))?;
        let t = line.trim();
        if !t.is_empty() && !t.starts_with('#') {
            out.push((i + 1, t.to_string()));
        }
    }
    Ok(out)
}

/// Reads the ids of a LAMMPS dump holding one `id` column per atom.
fn read_dump(path: &Path) -> Result<Vec<(u64, Vec<u64>)>> {
    let lines = data_lines(path)?;
    let mut out: Vec<(u64, Vec<u64>)> = Vec::new();
    let mut it = lines.iter().peekable();
    while let Some((n, line)) = it.next() {
        match line.as_str() {
            "ITEM: TIMESTEP" => {
                let (n2, s) = it.next().ok_or_else(|| malformed(path, *n, "no step"))?;
                out.push((numbers::<u64>(path, *n2, s)?[0], Vec::new()));
            }
            "ITEM: NUMBER OF ATOMS" => {
                it.next();
            }
            l if l.starts_with("ITEM: BOX BOUNDS") => {
                for _ in 0..3 {
                    it.next();
                }
            }
            l if l.starts_with("ITEM: ATOMS") => {
                while let Some((n2, s)) = it.peek() {
                    if s.starts_with("ITEM:") {
                        break;
                    }
                    let ids = numbers::<u64>(path, *n2, s)?;
                    out.last_mut()
                        .ok_or_else(|| malformed(path, *n2, "atoms before a step"))?
                        .1
                        .extend(ids);
                    it.next();
                }
            }
            _ => return Err(malformed(path, *n, &format!("unexpected `{line}`"))),
        }
    }
    Ok(out)
}

/// Reads one code's traces from an impact folder.
pub fn read_traces(dir: &Path, code: Code) -> Result<Traces> {
    let d = dir.join(code.dir());
    let mut t = Traces::default();
    let p = d.join("incident.txt");
    for (n, line) in data_lines(&p)? {
        let f = numbers::<f64>(&p, n, &line)?;
        if f.len() != 7 {
            return Err(malformed(&p, n, "expected 7 numbers"));
        }
        t.incident
            .push((f[0] as u64, [f[1], f[2], f[3], f[4], f[5], f[6]]));
    }
    let p = d.join("probe.txt");
    for (n, line) in data_lines(&p)? {
        let f = numbers::<f64>(&p, n, &line)?;
        if f.len() != 3 {
            return Err(malformed(&p, n, "expected 3 numbers"));
        }
        t.probes.push((f[0] as u64, f[1], f[2] as u64));
    }
    t.above = match code {
        Code::Splash => {
            let p = d.join("above.txt");
            data_lines(&p)?
                .into_iter()
                .map(|(n, line)| {
                    let v = numbers::<u64>(&p, n, &line)?;
                    Ok((v[0], v[1..].to_vec()))
                })
                .collect::<Result<_>>()?
        }
        Code::Lammps => read_dump(&d.join("above.dump"))?,
    };
    Ok(t)
}
