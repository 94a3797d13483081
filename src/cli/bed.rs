//! `splash bed`: prepare, import, export or inspect a bed file.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use splash::bed::{self, Bed, FccOptions, PourOptions};
use splash::model::contact::NormalModel;
use splash::model::Params;

use splash::job::ranges::{self, IntRange};

use super::{box_side, check_flag, check_int_flag, in_pool, refuse, OrBadInput};

/// Grains of an RP bed: up to the job files' most (a job file also asks for one layer).
const RP_GRAINS: IntRange = IntRange::new(1, ranges::MAX_RP_GRAINS);

#[derive(clap::Subcommand)]
pub enum BedCommand {
    /// Random packing: pour grains from random non-overlapping positions and settle.
    Rp {
        #[arg(long)]
        out: PathBuf,
        /// Grains to pour.
        #[arg(long, default_value_t = 32_768)]
        grains: usize,
        /// Box side in cm.
        #[arg(long = "box", default_value_t = 35.0)]
        box_cm: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        normal: NormalFlags,
        #[arg(long)]
        json: bool,
    },
    /// Close-packed (FCC) layers relaxed under gravity.
    Fcc {
        #[arg(long)]
        out: PathBuf,
        /// Close-packed layers.
        #[arg(long, default_value_t = 24)]
        layers: usize,
        /// Turns of the lattice by 90 degrees about the vertical axis, counter-clockwise.
        #[arg(long, default_value_t = 0)]
        quarter_turns: u32,
        /// Box side in cm.
        #[arg(long = "box", default_value_t = 35.0)]
        box_cm: f64,
        #[command(flatten)]
        normal: NormalFlags,
        #[arg(long)]
        json: bool,
    },
    /// Read a LAMMPS data file (atom_style sphere) of this model's grains.
    ImportLammps {
        file: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Box side in cm of the container the bed sits in.
        #[arg(long = "box", default_value_t = 35.0)]
        box_cm: f64,
    },
    /// Write a bed as a LAMMPS data file (atom_style sphere).
    ExportLammps {
        bed: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Print a bed file's figures.
    Info {
        bed: PathBuf,
        #[arg(long)]
        json: bool,
    },
}

/// The normal law a prepared bed is settled and held with, as a job's `[model]` names
/// it: a bed for a non-paper law is settled under that law.
#[derive(clap::Args)]
pub struct NormalFlags {
    /// The normal contact law: the paper's or a linear spring (as `model.normal`)
    #[arg(long, default_value = "hertz-tsuji", value_parser = ["hertz-tsuji", "hooke"])]
    normal: String,
    /// The Hooke law's spring constant (N/m), in [1, 1e9] (as `model.normal_stiffness`; required with --normal hooke)
    #[arg(long)]
    normal_stiffness: Option<f64>,
}

impl NormalFlags {
    /// The law the flags name; a stiffness without the Hooke law, or the Hooke law
    /// without one, is refused.
    fn law(&self) -> Result<NormalModel> {
        match (self.normal.as_str(), self.normal_stiffness) {
            ("hooke", Some(stiffness)) => {
                check_flag("--normal-stiffness", &ranges::HOOKE_STIFFNESS, stiffness)?;
                Ok(NormalModel::Hooke { stiffness })
            }
            ("hooke", None) => Err(refuse(
                "--normal hooke needs --normal-stiffness (the spring constant in N/m, in [1, 1e9])",
            )),
            (_, Some(_)) => Err(refuse(
                "--normal-stiffness belongs to --normal hooke (the paper's law takes k_n from its parameters)",
            )),
            (_, None) => Ok(NormalModel::HertzTsuji),
        }
    }
}

/// Runs a `splash bed` command.
pub fn bed(cmd: BedCommand) -> Result<ExitCode> {
    match cmd {
        BedCommand::Rp {
            out,
            grains,
            box_cm,
            seed,
            normal,
            json,
        } => {
            check_int_flag("--grains", &RP_GRAINS, grains as u64)?;
            let opts = PourOptions {
                grains,
                params: params_in_box(box_cm)?,
                seed,
                normal: normal.law()?,
                ..PourOptions::default()
            };
            save_prepared(&out, in_pool(None, || bed::pour_rp(&opts))?, json)
        }
        BedCommand::Fcc {
            out,
            layers,
            quarter_turns,
            box_cm,
            normal,
            json,
        } => {
            check_int_flag("--layers", &ranges::FCC_LAYERS, layers as u64)?;
            check_int_flag(
                "--quarter-turns",
                &ranges::FCC_QUARTER_TURNS,
                quarter_turns.into(),
            )?;
            let opts = FccOptions {
                layers,
                quarter_turns,
                params: params_in_box(box_cm)?,
                normal: normal.law()?,
                ..FccOptions::default()
            };
            save_prepared(&out, in_pool(None, || bed::build_fcc(&opts))?, json)
        }
        BedCommand::ImportLammps { file, out, box_cm } => {
            let b = bed::lammps::read_lammps_data(&file, &params_in_box(box_cm)?).or_bad_input()?;
            bed::file::write_bed(&out, &b)?;
            print_bed(&out, &b, None, false)?;
            Ok(ExitCode::SUCCESS)
        }
        BedCommand::ExportLammps { bed: path, out } => {
            let b = read_bed(&path)?;
            bed::lammps::write_lammps_data(&out, &b)?;
            println!("wrote {} ({} grains)", out.display(), b.positions.len());
            Ok(ExitCode::SUCCESS)
        }
        BedCommand::Info { bed: path, json } => {
            let b = read_bed(&path)?;
            print_bed(&path, &b, None, json)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Reads a bed file the user named: an unreadable or damaged one is a refused input.
pub fn read_bed(path: &Path) -> Result<Bed> {
    bed::file::read_bed(path).or_bad_input()
}

/// The model's parameters in a box of `--box` cm.
pub fn params_in_box(box_cm: f64) -> Result<Params> {
    Ok(Params {
        box_side: box_side(box_cm)?,
        ..Params::default()
    })
}

/// Prints a bed's figures (and the settling report of a prepared one).
fn print_bed(out: &Path, bed: &Bed, report: Option<&bed::SettleReport>, json: bool) -> Result<()> {
    let stats = bed.stats();
    if json {
        return super::print_json(&serde_json::json!({
            "file": out, "stats": stats, "settling": report, "notes": bed.notes
        }));
    }
    println!("bed file        {}", out.display());
    println!("grains          {}", stats.grains);
    println!(
        "volume fraction {:.4} (interior: 2 d from walls, floor and surface)",
        stats.volume_fraction
    );
    println!(
        "surface height  {:.2} d (mean column top, 2 d from the walls)",
        stats.surface_height_d
    );
    println!("max speed       {:.3e} m/s (saved state)", stats.max_speed);
    if let Some(r) = report {
        print_settling(r);
    }
    Ok(())
}

fn print_settling(r: &bed::SettleReport) {
    let last = r
        .stages
        .last()
        .map(|s| s.stopped_by.as_str())
        .unwrap_or("-");
    println!(
        "settling        {} stages; last stopped by {} (rms speed < {:.1e} m/s); {:.3} s simulated, {:.1} s wall",
        r.stages.len(),
        last,
        r.rms_speed_stop,
        r.simulated_time,
        r.wall_seconds
    );
    println!(
        "creep           max speed {:.3e} m/s after {:.1} ms of the real model without drag",
        r.max_speed_after_hold,
        r.hold_time * 1e3
    );
}

/// Writes a prepared bed and prints its figures. A bed that did not meet the settling
/// criterion by the step cap is still written (it is hours of work to redo), with a
/// warning, and the command exits 1.
fn save_prepared(
    out: &Path,
    prepared: Result<bed::Prepared, bed::SettleError>,
    json: bool,
) -> Result<ExitCode> {
    let (p, failure) = match prepared {
        Ok(p) => (p, None),
        Err(e) => {
            let msg = e.to_string();
            (*e.unsettled, Some(msg))
        }
    };
    bed::file::write_bed(out, &p.bed)?;
    print_bed(out, &p.bed, Some(&p.report), json)?;
    match failure {
        None => Ok(ExitCode::SUCCESS),
        Some(msg) => {
            eprintln!("splash: warning: {msg}; the bed was written as it ended");
            Ok(super::failed())
        }
    }
}
