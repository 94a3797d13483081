//! The `splash` command line: a thin shell over the library (see `splash --help`).
//! Exit codes: 0 success, 1 a run or check failed, 2 bad input.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use splash::bed::{self, FccOptions, PourOptions};
use splash::validate::{self, Size};
use std::path::{Path, PathBuf};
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

#[derive(Subcommand)]
enum BedCommand {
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
        /// Box side in cm.
        #[arg(long = "box", default_value_t = 35.0)]
        box_cm: f64,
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
    /// Prepare, import, export or inspect a bed file.
    #[command(subcommand)]
    Bed(BedCommand),
    /// Run one impact on a bed and print its observables.
    Impact {
        #[arg(long)]
        bed: PathBuf,
        /// Incident speed V_I (m/s), in (0, 100].
        #[arg(long)]
        speed: f64,
        /// Incident angle theta_I (deg) above the horizontal, in (0, 90].
        #[arg(long)]
        angle: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Reference mode: every grain integrated, fixed step t_c/100 of a 40 m/s
        /// contact, no early stop.
        #[arg(long)]
        reference: bool,
        /// Hard time cap (s).
        #[arg(long, default_value_t = 0.2)]
        max_time: f64,
        /// Sleep speed (m/s) of the active set.
        #[arg(long)]
        sleep_speed: Option<f64>,
        /// Steps per contact of the fastest live approach (the adaptive step's
        /// resolution; the default mode's is 50), in [10, 1000].
        #[arg(long)]
        steps_per_contact: Option<f64>,
        /// Hard-case checks: energy budget (relative to E_I), largest overlap over r,
        /// grains tunnelled through the floor or a wall (in --json under "audit").
        #[arg(long)]
        audit: bool,
        #[arg(long)]
        json: bool,
    },
    /// Accelerated settings against the reference on one ensemble (resumable).
    SpeedVsError {
        #[arg(long)]
        bed: PathBuf,
        /// Results folder (results.jsonl is appended; a re-run resumes).
        #[arg(long, default_value = "runs/speed-vs-error")]
        dir: PathBuf,
        #[arg(long, default_value_t = 25.0)]
        speed: f64,
        #[arg(long, value_delimiter = ',', default_value = "10,90")]
        angles: Vec<f64>,
        /// Impacts per angle.
        #[arg(long, default_value_t = 30)]
        impacts: u32,
        /// Start at this impact index (run FIRST..IMPACTS-1): a second process can take
        /// the last impacts of the same setting and angle while the first works upward;
        /// each skips the impacts the other has finished (where they meet, a few may run
        /// twice: the table counts each once).
        #[arg(long, default_value_t = 0)]
        first_impact: u32,
        #[arg(long, default_value_t = 0.2)]
        max_time: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run only these settings (comma-separated names, as in the table; default all).
        /// Two processes may share --dir when their angles or settings do not overlap.
        #[arg(long, value_delimiter = ',')]
        settings: Vec<String>,
        /// Worker threads per impact (default: every core). One per process, with one
        /// process per core, gives the most impacts per hour.
        #[arg(long)]
        threads: Option<usize>,
        /// Print the table of what is in --dir and run nothing.
        #[arg(long)]
        table_only: bool,
        /// Compare with this setting instead of the reference (its name, as in the table).
        #[arg(long, default_value = "reference")]
        baseline: String,
        #[arg(long)]
        json: bool,
    },
    /// Throughput of the impact phase: grain-steps per second.
    Bench {
        #[arg(long)]
        json: bool,
        /// Bed files to run on (default: Splash's RP beds of 8000 and 32768 grains
        /// under --beds, prepared once if missing).
        #[arg(long)]
        bed: Vec<PathBuf>,
        /// Steps to time per row.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Timings per row; the median is reported.
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Thread counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Directory of cached bed files.
        #[arg(long, default_value = "target/splash-beds")]
        beds: PathBuf,
    },
    /// Logging overhead: impacts run bare, with trajectory sampling, and sampled and
    /// written to an MCAP shard; prints per-impact times and the median overheads.
    BenchLogging {
        #[arg(long)]
        bed: PathBuf,
        #[arg(long, default_value_t = 6)]
        impacts: usize,
        #[arg(long, default_value_t = 25.0)]
        speed: f64,
        #[arg(long, default_value_t = 40.0)]
        angle: f64,
        /// Simulated time cap per impact (s).
        #[arg(long, default_value_t = 0.05)]
        max_time: f64,
        /// Trajectory sampling interval (s) (the job files' default).
        #[arg(long, default_value_t = 5e-4)]
        sample_interval: f64,
        #[arg(long)]
        json: bool,
    },
    /// Run (or resume) a sweep: every shard of a job, or an array task's share.
    /// Exits 0 complete, 1 a shard failed, 2 bad input, 3 stopped by a signal.
    Run(splash::runner::cli::RunArgs),
    /// What a run directory holds: done, partial and left, per ensemble.
    Status(splash::runner::cli::StatusArgs),
    /// Print an sbatch script running a job as a SLURM job array.
    Slurm(splash::runner::cli::SlurmArgs),
    /// Cross-check against LAMMPS: prepare, run and compare one impact's traces
    /// (tools/crosscheck-lammps.sh drives it).
    #[command(subcommand)]
    Crosscheck(splash::lab::crosscheck::CrossCommand),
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

fn box_side(box_cm: f64) -> Result<f64> {
    if !(box_cm.is_finite() && box_cm > 2.0) {
        anyhow::bail!("--box {box_cm} cm is outside the allowed range (2, inf) cm");
    }
    Ok(box_cm / 100.0)
}

fn print_bed(
    out: &Path,
    bed: &bed::Bed,
    report: Option<&bed::SettleReport>,
    json: bool,
) -> Result<()> {
    let stats = bed.stats();
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "file": out, "stats": stats, "settling": report, "notes": bed.notes
            }))?
        );
        return Ok(());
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
    Ok(())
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
            Ok(ExitCode::from(1))
        }
    }
}

/// A cached RP bed of `grains` grains under `dir`, prepared (and saved) if missing.
fn cached_rp_bed(dir: &Path, grains: usize) -> Result<(PathBuf, bed::Bed)> {
    let path = dir.join(format!("rp-{grains}.bed"));
    if path.exists() {
        return Ok((path.clone(), bed::file::read_bed(&path)?));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    eprintln!(
        "splash: preparing {} (once; minutes for 32768 grains)",
        path.display()
    );
    let prepared = bed::pour_rp(&PourOptions {
        grains,
        ..PourOptions::default()
    })?;
    bed::file::write_bed(&path, &prepared.bed)?;
    Ok((path, prepared.bed))
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(args) => splash::runner::cli::run(args),
        Command::Status(args) => splash::runner::cli::status(args),
        Command::Slurm(args) => splash::runner::cli::slurm(args),
        Command::Crosscheck(cmd) => splash::lab::crosscheck::cli(cmd),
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
        Command::Bed(cmd) => match cmd {
            BedCommand::Rp {
                out,
                grains,
                box_cm,
                seed,
                json,
            } => {
                if grains == 0 {
                    anyhow::bail!("--grains 0 is outside the allowed range [1, inf)");
                }
                let box_side = box_side(box_cm)?;
                let p = bed::pour_rp(&PourOptions {
                    grains,
                    params: splash::model::Params {
                        box_side,
                        ..Default::default()
                    },
                    seed,
                    ..PourOptions::default()
                });
                save_prepared(&out, p, json)
            }
            BedCommand::Fcc {
                out,
                layers,
                box_cm,
                json,
            } => {
                if layers == 0 {
                    anyhow::bail!("--layers 0 is outside the allowed range [1, inf)");
                }
                let box_side = box_side(box_cm)?;
                let p = bed::build_fcc(&FccOptions {
                    layers,
                    params: splash::model::Params {
                        box_side,
                        ..Default::default()
                    },
                    ..FccOptions::default()
                });
                save_prepared(&out, p, json)
            }
            BedCommand::ImportLammps { file, out, box_cm } => {
                let params = splash::model::Params {
                    box_side: box_side(box_cm)?,
                    ..Default::default()
                };
                let b = bed::lammps::read_lammps_data(&file, &params)?;
                bed::file::write_bed(&out, &b)?;
                print_bed(&out, &b, None, false)?;
                Ok(ExitCode::SUCCESS)
            }
            BedCommand::ExportLammps { bed: path, out } => {
                let b = bed::file::read_bed(&path)?;
                bed::lammps::write_lammps_data(&out, &b)?;
                println!("wrote {} ({} grains)", out.display(), b.positions.len());
                Ok(ExitCode::SUCCESS)
            }
            BedCommand::Info { bed: path, json } => {
                let b = bed::file::read_bed(&path)?;
                print_bed(&path, &b, None, json)?;
                Ok(ExitCode::SUCCESS)
            }
        },
        Command::Impact {
            bed: path,
            speed,
            angle,
            seed,
            reference,
            max_time,
            sleep_speed,
            steps_per_contact,
            audit,
            json,
        } => {
            if !(speed > 0.0 && speed <= 100.0) {
                anyhow::bail!("--speed {speed} m/s is outside the allowed range (0, 100] m/s");
            }
            if !(angle > 0.0 && angle <= 90.0) {
                anyhow::bail!("--angle {angle} deg is outside the allowed range (0, 90] deg");
            }
            if !(max_time > 0.0 && max_time.is_finite()) {
                anyhow::bail!("--max-time {max_time} s is outside the allowed range (0, inf) s");
            }
            let b = bed::file::read_bed(&path)?;
            splash::impact::check_launch_fits(&b.params, speed, angle)
                .map_err(anyhow::Error::msg)?;
            let mut opts = splash::impact::ImpactOptions::new(speed, angle, seed);
            opts.max_time = max_time;
            opts.bed_name = path.display().to_string();
            if reference {
                opts.shortcuts = splash::impact::Shortcuts::reference();
            }
            if let Some(v) = sleep_speed {
                if !(v > 0.0 && v.is_finite()) {
                    anyhow::bail!("--sleep-speed {v} is outside the allowed range (0, inf) m/s");
                }
                opts.shortcuts.sleep_speed = v;
            }
            if let Some(n) = steps_per_contact {
                if !(10.0..=1000.0).contains(&n) {
                    anyhow::bail!(
                        "--steps-per-contact {n} is outside the allowed range [10, 1000]"
                    );
                }
                if reference {
                    anyhow::bail!(
                        "--steps-per-contact sets the adaptive step; --reference has a fixed one"
                    );
                }
                opts.shortcuts.steps_per_contact = n;
            }
            let mut run = splash::impact::ImpactRun::new(&b, &opts);
            if audit {
                run.enable_audit();
            }
            let rule = run.run_to_end();
            let checks = run.audit().cloned();
            let (record, _frames, cost) = run.finish(rule);
            let s = splash::impact::summarize(&record, &cost, b.params.mass);
            if json {
                let mut v = serde_json::to_value(&s)?;
                if let Some(a) = &checks {
                    v["audit"] = serde_json::to_value(a)?;
                }
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                let opt =
                    |x: Option<f64>| x.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into());
                println!(
                    "e_R                {} (rebound {})",
                    opt(s.e_r),
                    if record.rebound.is_some() {
                        "crossed z_th"
                    } else {
                        "trapped: never crossed z_th"
                    }
                );
                println!("ejected            {}", s.n_ejected);
                println!("mean theta_E       {} deg", opt(s.theta_e_mean_deg));
                println!("E_E (exact sum)    {:.4e} J", s.e_e);
                println!(
                    "E_b                {} J",
                    s.e_b
                        .map(|v| format!("{v:.4e}"))
                        .unwrap_or_else(|| "-".into())
                );
                println!("G1/G2/G3 counts    {:?}", s.group_counts);
                println!(
                    "G1/G2/G3 E shares  {:.3} / {:.3} / {:.3}",
                    s.group_energy_shares[0], s.group_energy_shares[1], s.group_energy_shares[2]
                );
                println!("z_th               {:.4} m", s.z_th);
                println!(
                    "simulated time     {:.4} s ({:?})",
                    s.simulated_time, s.stop_rule
                );
                println!("steps              {}", s.steps);
                println!("list builds        {}", s.list_builds);
                println!("wall time          {:.2} s", s.wall_seconds);
                println!("mean active grains {:.0}", s.mean_active_grains);
                println!("grains left scene  {}", s.grains_left);
                if let Some(a) = &checks {
                    println!(
                        "audit              energy error {:.2e} E_I, max overlap {:.4} r, {} tunnelled, {} checks",
                        a.energy_error_max, a.max_overlap_over_r, a.tunnelled, a.checks
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::SpeedVsError {
            bed: path,
            dir,
            speed,
            angles,
            impacts,
            first_impact,
            max_time,
            seed,
            settings,
            threads,
            table_only,
            baseline,
            json,
        } => {
            if !(speed > 0.0 && speed <= 100.0) {
                anyhow::bail!("--speed {speed} m/s is outside the allowed range (0, 100] m/s");
            }
            if let Some(a) = angles.iter().find(|a| !(**a > 0.0 && **a <= 90.0)) {
                anyhow::bail!("--angles {a} deg is outside the allowed range (0, 90] deg");
            }
            let known = splash::lab::speed_vs_error::setting_names();
            if !known.contains(&baseline.as_str()) {
                anyhow::bail!(
                    "--baseline {baseline:?} is not a setting; allowed: {}",
                    known.join(", ")
                );
            }
            if let Some(s) = settings.iter().find(|s| !known.contains(&s.as_str())) {
                anyhow::bail!(
                    "--settings {s:?} is not a setting; allowed: {}",
                    known.join(", ")
                );
            }
            if threads == Some(0) {
                anyhow::bail!("--threads 0 is outside the allowed range [1, inf)");
            }
            if first_impact >= impacts {
                anyhow::bail!(
                    "--first-impact {first_impact} is outside the allowed range [0, {}] (--impacts {impacts})",
                    impacts.saturating_sub(1)
                );
            }
            let rows = if table_only {
                splash::lab::speed_vs_error::read_rows(&dir)
                    .with_context(|| format!("reading {}", dir.display()))?
            } else {
                let b = bed::file::read_bed(&path)?;
                // Refuse, before anything runs, an angle whose start falls outside the box.
                for &a in &angles {
                    splash::impact::check_launch_fits(&b.params, speed, a)
                        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
                }
                let bytes = std::fs::read(&path).with_context(|| path.display().to_string())?;
                splash::lab::speed_vs_error::pin_ensemble(
                    &dir,
                    &splash::lab::speed_vs_error::Ensemble::with_these_settings(
                        crc32fast::hash(&bytes),
                        speed,
                        max_time,
                        seed,
                    ),
                )
                .map_err(|e| anyhow::anyhow!(e))?;
                let plan = splash::lab::speed_vs_error::Plan {
                    speed,
                    angles: &angles,
                    first_impact,
                    impacts,
                    max_time,
                    seed,
                    only: &settings,
                };
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads.unwrap_or(0))
                    .build()
                    .context("starting the worker threads")?;
                pool.install(|| splash::lab::speed_vs_error::run(&b, &dir, &plan))
                    .with_context(|| format!("writing {}", dir.display()))?
            };
            let lines = splash::lab::speed_vs_error::table_against(&rows, &baseline);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({ "rows": lines }))?
                );
            } else {
                print!(
                    "{}",
                    splash::lab::speed_vs_error::format_against(&lines, &baseline)
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::BenchLogging {
            bed: path,
            impacts,
            speed,
            angle,
            max_time,
            sample_interval,
            json,
        } => {
            let b = bed::file::read_bed(&path)?;
            let mut opts = splash::impact::ImpactOptions::new(speed, angle, 1);
            opts.max_time = max_time;
            opts.sample_interval = sample_interval;
            let scratch = std::env::temp_dir();
            let rows = splash::lab::bench::logging_overhead(&b, &opts, impacts, &scratch)?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({ "rows": rows }))?
                );
            } else {
                print!("{}", splash::lab::bench::logging_table(&rows));
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            json,
            bed: beds,
            steps,
            repeats,
            threads,
            beds: dir,
        } => {
            if let Some(t) = threads.iter().find(|&&t| t == 0) {
                anyhow::bail!("--threads {t} is outside the allowed range [1, inf)");
            }
            let inputs: Vec<(PathBuf, bed::Bed)> = if beds.is_empty() {
                vec![cached_rp_bed(&dir, 8000)?, cached_rp_bed(&dir, 32_768)?]
            } else {
                beds.iter()
                    .map(|p| Ok((p.clone(), bed::file::read_bed(p)?)))
                    .collect::<Result<_>>()?
            };
            let mut rows = Vec::new();
            for (path, b) in &inputs {
                for &t in &threads {
                    eprintln!("splash: bench {} on {t} thread(s)", path.display());
                    rows.push(splash::lab::bench::bench_impact(b, t, steps, 200, repeats));
                }
            }
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&serde_json::json!({ "rows": rows }))?
                );
            } else {
                print!("{}", splash::lab::bench::table(&rows));
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
