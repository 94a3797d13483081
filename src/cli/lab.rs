//! The lab's commands: `splash bench`, `bench-logging` and `crosscheck` (the
//! harnesses of [`splash::lab`]), and the retired `speed-vs-error`'s refusal.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use splash::bed::{self, Bed, PourOptions};
use splash::impact::{self, ImpactOptions};
use splash::lab::{bench as harness, crosscheck as cross, memory};
use splash::model::contact::Arithmetic;
use splash::model::friction::FrictionModel;

use splash::job::ranges::{self, End, Range};

use super::{check_flag, check_multirate_flag, check_threads, refuse, OrBadInput};

/// `splash speed-vs-error`, retired: any arguments are taken and refused with the
/// way to the job that replaces it.
#[derive(clap::Args)]
pub struct SpeedVsErrorArgs {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    _args: Vec<String>,
}

/// Refuses, naming what replaces the command.
pub fn speed_vs_error(_: SpeedVsErrorArgs) -> Result<ExitCode> {
    Err(refuse(
        "`splash speed-vs-error` is retired: speed against error is a job whose \
         [[setting]] tables name the settings (jobs/speed-vs-error-9k.toml); run it with \
         `splash run JOB --dir D` (checkpointed and resumable like any sweep) and print \
         the table with `splash-tools compare D --baseline reference`"
            .to_string(),
    ))
}

/// `splash bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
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
    /// Coulomb coefficients of the friction option to measure besides the
    /// frictionless kernel (each in (0, 2]; the other ratios at their defaults).
    #[arg(long, value_delimiter = ',')]
    friction: Vec<f64>,
    /// Also measure grain-grain contacts in mixed precision (`impact.contact_arithmetic
    /// = "mixed"`) beside f64.
    #[arg(long)]
    mixed_contacts: bool,
    /// Also measure multirate stepping with this slowest class, in [1, 4]
    /// (`setting[i].multirate_levels`), frictionless only, beside single-rate.
    #[arg(long)]
    multirate: Option<u32>,
}

/// Times the impact phase on each bed and thread count.
pub fn bench(args: BenchArgs) -> Result<ExitCode> {
    if let Some(&t) = args.threads.iter().find(|&&t| t == 0) {
        check_threads("--threads", Some(t))?;
    }
    for &mu in &args.friction {
        check_flag("--friction", &ranges::FRICTION, mu)?;
    }
    let models: Vec<Option<FrictionModel>> = std::iter::once(None)
        .chain(
            args.friction
                .iter()
                .map(|&mu| Some(FrictionModel::with_friction(mu))),
        )
        .collect();
    let inputs: Vec<(PathBuf, Bed)> = if args.bed.is_empty() {
        vec![
            cached_rp_bed(&args.beds, 8000)?,
            cached_rp_bed(&args.beds, 32_768)?,
        ]
    } else {
        args.bed
            .iter()
            .map(|p| Ok((p.clone(), super::bed::read_bed(p)?)))
            .collect::<Result<_>>()?
    };
    let arithmetics: &[Arithmetic] = if args.mixed_contacts {
        &[Arithmetic::F64, Arithmetic::Mixed]
    } else {
        &[Arithmetic::F64]
    };
    if let Some(k) = args.multirate {
        check_multirate_flag(k)?;
    }
    let rates: Vec<u32> = std::iter::once(0).chain(args.multirate).collect();
    let mut rows = Vec::new();
    for (path, b) in &inputs {
        for &friction in &models {
            for &t in &args.threads {
                for &arithmetic in arithmetics {
                    for &multirate in &rates {
                        if multirate > 0 && friction.is_some() {
                            continue;
                        }
                        eprintln!("splash: bench {} on {t} thread(s)", path.display());
                        let scene = harness::SceneOptions {
                            friction,
                            arithmetic,
                            multirate,
                        };
                        let row =
                            harness::bench_impact(b, scene, t, args.steps, 200, args.repeats)?;
                        rows.push(row?);
                    }
                }
            }
        }
    }
    let peak = memory::peak_rss_bytes();
    if args.json {
        super::print_json(&serde_json::json!({ "rows": rows, "peak_rss_bytes": peak }))?;
    } else {
        print!("{}", harness::table(&rows));
        println!("peak resident memory {}", memory::describe(peak));
    }
    Ok(ExitCode::SUCCESS)
}

/// A cached RP bed of `grains` grains under `dir`, prepared (and saved) if missing.
fn cached_rp_bed(dir: &Path, grains: usize) -> Result<(PathBuf, Bed)> {
    let path = dir.join(format!("rp-{grains}.bed"));
    if path.exists() {
        return Ok((path.clone(), super::bed::read_bed(&path)?));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    eprintln!(
        "splash: preparing {} (once; minutes for 32768 grains)",
        path.display()
    );
    let opts = PourOptions {
        grains,
        ..PourOptions::default()
    };
    let prepared = super::in_pool(None, || bed::pour_rp(&opts))??;
    bed::file::write_bed(&path, &prepared.bed)?;
    Ok((path, prepared.bed))
}

/// `splash bench-logging`.
#[derive(clap::Args)]
pub struct BenchLoggingArgs {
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
    /// Trajectory sampling interval (s), from the bed's step to --max-time (as
    /// `sample_interval_s`; the default is the job files').
    #[arg(long, default_value_t = 5e-4)]
    sample_interval: f64,
    #[arg(long)]
    json: bool,
}

/// Times impacts bare, sampled, and sampled and logged.
pub fn bench_logging(args: BenchLoggingArgs) -> Result<ExitCode> {
    check_flag("--speed", &ranges::SPEED_M_S, args.speed)?;
    check_flag("--angle", &ranges::ANGLE_DEG, args.angle)?;
    check_flag("--max-time", &ranges::MAX_TIME_S, args.max_time)?;
    let b = super::bed::read_bed(&args.bed)?;
    // As the job files' `sample_interval_s`: from the model's step to the time cap.
    let interval = Range::new(End::Closed(b.params.dt), End::Closed(args.max_time), "s");
    check_flag("--sample-interval", &interval, args.sample_interval)?;
    impact::check_launch_fits(&b.params, args.speed, args.angle)
        .map_err(anyhow::Error::msg)
        .or_bad_input()?;
    let mut opts = ImpactOptions::new(args.speed, args.angle, 1);
    opts.max_time = args.max_time;
    opts.sample_interval = args.sample_interval;
    let scratch = std::env::temp_dir();
    let rows = super::in_pool(None, || {
        harness::logging_overhead(&b, &opts, args.impacts, &scratch)
    })??;
    if args.json {
        super::print_json(&serde_json::json!({ "rows": rows }))?;
    } else {
        print!("{}", harness::logging_table(&rows));
    }
    Ok(ExitCode::SUCCESS)
}

/// `splash crosscheck`: the Splash half of `scripts/crosscheck-lammps.sh`.
#[derive(clap::Subcommand)]
pub enum CrossCommand {
    /// Place the incident grain and write the exact initial state (LAMMPS data file),
    /// setup.json and setup.env into an impact folder.
    Prepare(PrepareArgs),
    /// Run Splash (every grain, fixed step) on a prepared impact folder.
    Run {
        dir: PathBuf,
        /// Threads (default: every core).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Compare both codes' traces in impact folders; exits 1 outside the tolerances.
    Compare(CompareArgs),
}

/// `splash crosscheck prepare`.
#[derive(clap::Args)]
pub struct PrepareArgs {
    /// Bed file, or a LAMMPS data file (`.data`) of this model's grains.
    #[arg(long)]
    bed: PathBuf,
    /// Impact folder to write.
    #[arg(long)]
    out: PathBuf,
    /// V_I (m/s).
    #[arg(long, default_value_t = 25.0)]
    speed: f64,
    /// theta_I (deg) above the horizontal.
    #[arg(long, default_value_t = 90.0)]
    angle: f64,
    /// Seed of the paper's launch (draws the collision point).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Collision point `X,Y` (m) instead of the drawn one.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    point: Option<Vec<f64>>,
    /// Fixed time step (s) of both codes.
    #[arg(long, default_value_t = 5e-7)]
    dt: f64,
    /// Simulated time (s).
    #[arg(long, default_value_t = 2e-3)]
    t_end: f64,
    /// Probe interval (steps): kinetic energy and grains above z_th.
    #[arg(long, default_value_t = 20)]
    every: u64,
    /// Box side in cm (for a `.data` bed).
    #[arg(long = "box", default_value_t = 35.0)]
    box_cm: f64,
    /// Switch the damping off in both codes (a diagnostic).
    #[arg(long)]
    undamped: bool,
}

/// `splash crosscheck compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    dirs: Vec<PathBuf>,
    /// Times (s) of the side-by-side tables.
    #[arg(long, value_delimiter = ',', default_value = "5e-4,1e-3,2e-3")]
    times: Vec<f64>,
    /// Times (s) of the ensemble's kinetic-energy rows.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "5e-4,1e-3,2e-3,5e-3,1e-2,2e-2"
    )]
    ke_times: Vec<f64>,
    /// Largest relative difference allowed in the side-by-side rows.
    #[arg(long, default_value_t = f64::INFINITY)]
    tolerance: f64,
    /// Largest difference allowed in the number of grains above z_th.
    #[arg(long, default_value_t = f64::INFINITY)]
    count_tolerance: f64,
    #[arg(long)]
    json: bool,
}

/// Runs a `splash crosscheck` command.
pub fn crosscheck(cmd: CrossCommand) -> Result<ExitCode> {
    match cmd {
        CrossCommand::Prepare(args) => crosscheck_prepare(args),
        CrossCommand::Run { dir, threads } => crosscheck_run(&dir, threads),
        CrossCommand::Compare(args) => crosscheck_compare(args),
    }
}

fn crosscheck_prepare(args: PrepareArgs) -> Result<ExitCode> {
    let b = if args.bed.extension().is_some_and(|e| e == "data") {
        let params = super::bed::params_in_box(args.box_cm)?;
        bed::lammps::read_lammps_data(&args.bed, &params).or_bad_input()?
    } else {
        super::bed::read_bed(&args.bed)?
    };
    let point = match args.point.as_deref() {
        None => None,
        Some(&[x, y]) => Some([x, y]),
        Some(p) => {
            return Err(refuse(format!(
                "--point takes X,Y (two numbers, m), got {p:?}"
            )))
        }
    };
    let opts = cross::PrepareOptions {
        speed: args.speed,
        angle_deg: args.angle,
        seed: args.seed,
        point,
        dt: args.dt,
        t_end: args.t_end,
        every: args.every,
        undamped: args.undamped,
    };
    let bed_name = args.bed.display().to_string();
    let (s, initial) = cross::place(&b, &bed_name, &opts).or_bad_input()?;
    cross::write_impact_folder(&args.out, &s, &initial)?;
    println!(
        "prepared {}: {} bed grains + incident grain (id {}) at ({:.6}, {:.6}, {:.6}) m, \
         collision point ({:.6}, {:.6}) m, z_th {:.6} m, {} steps of {:e} s, \
         LAMMPS tsuji input {:e} (alpha {:e})",
        args.out.display(),
        s.bed_grains,
        s.incident_id(),
        s.start_position[0],
        s.start_position[1],
        s.start_position[2],
        s.collision_point[0],
        s.collision_point[1],
        s.z_th,
        s.steps,
        s.dt(),
        s.lammps_tsuji_input,
        s.alpha
    );
    Ok(ExitCode::SUCCESS)
}

fn crosscheck_run(dir: &Path, threads: Option<usize>) -> Result<ExitCode> {
    let started = std::time::Instant::now();
    check_threads("--threads", threads)?;
    let run = || -> Result<()> {
        let (setup, world) = cross::load(dir).or_bad_input()?;
        Ok(cross::write_traces(dir, &setup, world)?)
    };
    super::in_pool(threads, run)??;
    println!(
        "splash ran {} in {:.1} s",
        dir.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

fn crosscheck_compare(args: CompareArgs) -> Result<ExitCode> {
    let (tolerance, count_tolerance) = (args.tolerance, args.count_tolerance);
    let r = cross::compare(
        &args.dirs,
        &args.times,
        &args.ke_times,
        tolerance,
        count_tolerance,
    )
    .or_bad_input()?;
    if args.json {
        super::print_json(&r)?;
    } else {
        print!("{}", cross::format_report(&r, tolerance, count_tolerance));
    }
    Ok(super::success_if(r.pass))
}
