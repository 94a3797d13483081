//! The `splash` command line: a thin shell over the library (see `splash --help`).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use splash::bed::{self, FccOptions, PourOptions};
use splash::validate::{self, Size};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "splash",
    version,
    about = "DEM splash of a grain into a granular bed"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Copy, Clone, ValueEnum)]
enum BedChoice {
    Rp,
    Fcc,
}

#[derive(Subcommand)]
enum Command {
    /// Hard-case physics checks; exits 1 if any case fails.
    Validate {
        #[arg(long)]
        json: bool,
        /// The smaller sizes `cargo test` uses.
        #[arg(long)]
        quick: bool,
    },
    /// Prepare a bed and write it to a bed file.
    Bed {
        kind: BedChoice,
        #[arg(long)]
        out: PathBuf,
        /// Grains to pour (RP only; default 32768).
        #[arg(long)]
        grains: Option<usize>,
        /// Close-packed layers (FCC only; default 24).
        #[arg(long)]
        layers: Option<usize>,
        /// Box side in cm (default 35).
        #[arg(long = "box")]
        box_cm: Option<f64>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
    /// Throughput of the impact phase: grain-steps per second.
    Bench {
        #[arg(long)]
        json: bool,
        /// Run only the bed of this many grains (default: both).
        #[arg(long)]
        grains: Option<usize>,
        /// Steps to time per row.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Thread counts to measure (default 1,2).
        #[arg(long, value_delimiter = ',')]
        threads: Option<Vec<usize>>,
        /// Directory holding cached bed files (made with `splash bed` or imported).
        #[arg(long, default_value = "target/splash-beds")]
        beds: PathBuf,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("splash: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Validate { json, quick } => {
            let cases = validate::run_all(if quick { Size::Quick } else { Size::Full });
            let ok = cases.iter().all(|c| c.pass);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(
                        &serde_json::json!({ "cases": cases, "pass": ok })
                    )?
                );
            } else {
                print!("{}", validate::table(&cases));
                let failed = cases.iter().filter(|c| !c.pass).count();
                println!("{} passed, {} failed", cases.len() - failed, failed);
            }
            Ok(if ok {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::Bed {
            kind,
            out,
            grains,
            layers,
            box_cm,
            seed,
            json,
        } => {
            let side = box_cm.map(|c| c / 100.0).unwrap_or(0.35);
            if !(side.is_finite() && side > 0.02) {
                anyhow::bail!(
                    "--box {} cm is outside the allowed range (2, inf) cm",
                    side * 100.0
                );
            }
            let prepared = match kind {
                BedChoice::Rp => {
                    let grains = grains.unwrap_or(32_768);
                    if grains == 0 {
                        anyhow::bail!("--grains 0 is outside the allowed range [1, inf)");
                    }
                    bed::pour_rp(&PourOptions {
                        grains,
                        box_side: side,
                        seed,
                        ..PourOptions::default()
                    })?
                }
                BedChoice::Fcc => {
                    let layers = layers.unwrap_or(24);
                    if layers == 0 {
                        anyhow::bail!("--layers 0 is outside the allowed range [1, inf)");
                    }
                    bed::build_fcc(&FccOptions {
                        layers,
                        box_side: side,
                        ..FccOptions::default()
                    })?
                }
            };
            bed::file::write_bed(&out, &prepared.bed)
                .with_context(|| format!("writing {}", out.display()))?;
            let stats = prepared.bed.stats();
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({
                        "file": out, "stats": stats, "settling": prepared.report
                    }))?
                );
            } else {
                println!("bed file        {}", out.display());
                println!("grains          {}", stats.grains);
                println!("volume fraction {:.4} (interior)", stats.volume_fraction);
                println!(
                    "surface height  {:.2} d (mean over the floor)",
                    stats.surface_height_d
                );
                println!(
                    "max speed       {:.3e} m/s (settled state)",
                    stats.max_speed
                );
                let r = &prepared.report;
                println!(
                    "settling        stopped when rms speed < {:.1e} m/s after {} stages, {:.3} s simulated, {:.1} s wall",
                    r.rms_speed_stop,
                    r.stages.len(),
                    r.simulated_time,
                    r.wall_seconds
                );
                println!(
                    "creep           max speed {:.3e} m/s after {:.1} ms without preparation drag",
                    r.max_speed_after_hold,
                    r.hold_time * 1e3
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench { .. } => {
            anyhow::bail!("bench: not built yet")
        }
    }
}
