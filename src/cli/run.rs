//! `splash run`, `status` and `slurm`: the sweep runner's commands.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use splash::job::Job;
use splash::rundir::{InvocationState, Manifest, RunDir};
use splash::runner::lock::{self, InUse};
use splash::runner::signals::{self, Stop, EXIT_INTERRUPTED};
use splash::runner::slurm::{self, SlurmOptions};
use splash::runner::status::{EnsembleStatus, ShardState, ShardStatus};
use splash::runner::{self, progress, status, RunOptions, RunReport};

use super::{refuse, OrBadInput};

/// `splash run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// The job file.
    job: PathBuf,
    /// Run directory (default: runs/JOB_NAME, from the job's `name`).
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Threads (default: every core).
    #[arg(long)]
    threads: Option<usize>,
    /// Array task index, from 0 (SLURM: $SLURM_ARRAY_TASK_ID).
    #[arg(long, requires = "shard_count")]
    shard_index: Option<u32>,
    /// Array task count: run only shards k with k mod N = I.
    #[arg(long, requires = "shard_index")]
    shard_count: Option<u32>,
}

/// `splash status`.
#[derive(clap::Args)]
pub struct StatusArgs {
    /// The run directory.
    dir: PathBuf,
    #[arg(long)]
    json: bool,
}

/// `splash slurm`.
#[derive(clap::Args)]
pub struct SlurmArgs {
    /// The job file.
    job: PathBuf,
    /// Run directory (default: runs/JOB_NAME, from the job's `name`).
    #[arg(long)]
    dir: Option<PathBuf>,
    /// Array tasks (default: one per shard, at most 1000).
    #[arg(long)]
    tasks: Option<u32>,
    /// CPUs per task.
    #[arg(long, default_value_t = 2)]
    cpus_per_task: u32,
    /// Time limit of each task.
    #[arg(long, default_value = "24:00:00")]
    time: String,
}

fn default_dir(job: &Job) -> PathBuf {
    PathBuf::from("runs").join(&job.name)
}

/// The job at `path`, its deprecation warnings printed on stderr.
fn load_job(path: &Path) -> Result<Job> {
    let (job, warnings) = Job::load_with_warnings(path).or_bad_input()?;
    for w in warnings {
        eprintln!("splash: warning: {w}");
    }
    Ok(job)
}

/// `splash run`: exit 0 when the share is complete, 1 when a shard or the run failed,
/// 2 on bad input (nothing run), 3 when a signal stopped it (checkpointed; re-run to
/// resume).
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let job = load_job(&args.job)?;
    let opts = run_options(&args, &job)?;
    let report = match runner::run(&job, &opts) {
        Ok(r) => r,
        // Refused input exits 2 (nothing ran); anything else failed a run that had
        // started (an unwritable or full disk while preparing a bed): exit 1.
        Err(e) if e.is_bad_input() => return Err(e).or_bad_input(),
        Err(e) => {
            eprintln!(
                "splash: error: {}\nRe-run the same command to resume once the cause is fixed.",
                super::error_text(&e.into())
            );
            return Ok(super::failed());
        }
    };
    for (shard, e) in &report.failures {
        eprintln!("splash: error: shard {shard} failed: {e}");
    }
    if let Some(sig) = report.interrupted {
        eprintln!(
            "splash: stopped by {} after {} impacts this run ({:.1} s); every finished impact is checkpointed. \
             Re-run the same command to resume (exit {EXIT_INTERRUPTED}).",
            signals::signal_name(sig),
            report.impacts_run,
            report.wall_seconds
        );
        return Ok(ExitCode::from(EXIT_INTERRUPTED));
    }
    print_run_summary(&report)?;
    Ok(report_failures(&report))
}

/// The runner's options from the flags, with the signal handlers installed.
fn run_options(args: &RunArgs, job: &Job) -> Result<RunOptions> {
    let stop = Stop::install().context("cannot install signal handlers")?;
    stop.watchdog(|sig| {
        eprintln!(
            "splash: {}: the impacts in flight did not finish within {} s; exiting without them \
             (every finished impact is checkpointed; they are redone on resume). Re-run the same command to resume.",
            signals::signal_name(sig),
            signals::GRACE.as_secs()
        );
    });
    Ok(RunOptions {
        dir: args.dir.clone().unwrap_or_else(|| default_dir(job)),
        threads: args
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        array_task: args.shard_index.zip(args.shard_count),
        stop,
    })
}

/// The run directory's table and this run's counts, on stdout.
fn print_run_summary(report: &RunReport) -> Result<()> {
    let dir = RunDir::new(&report.dir);
    let manifest = Manifest::read(&dir)?;
    let statuses = status::collect(&dir, &manifest);
    print!("{}", status::table(&statuses));
    let done: u32 = statuses.iter().map(|e| e.impacts_done).sum();
    let total: u32 = statuses.iter().map(|e| e.impacts).sum();
    println!(
        "{done}/{total} impacts done; {} impacts in {:.1} s this run ({} of {} shards were already finished)",
        report.impacts_run, report.wall_seconds, report.shards_skipped, report.shards
    );
    println!("More results: splash-tools report {}", report.dir.display());
    Ok(())
}

/// Exit 0 when no shard failed; else the count on stderr and exit 1.
fn report_failures(report: &RunReport) -> ExitCode {
    if report.failures.is_empty() {
        return ExitCode::SUCCESS;
    }
    // The manifest is reported with the shards' failures but is not a shard.
    let shards_failed = report
        .failures
        .iter()
        .filter(|(id, _)| id != "manifest")
        .count();
    let others = if shards_failed < report.shards {
        "; the others are complete"
    } else {
        ""
    };
    eprintln!(
        "splash: {shards_failed} of {} shards failed{others}; re-run the same command to resume them",
        report.shards
    );
    super::failed()
}

/// `splash status`: what is done, running or interrupted, and left. Reads only; exit 1
/// when a checkpoint is damaged.
pub fn status(args: StatusArgs) -> Result<ExitCode> {
    let dir = RunDir::new(&args.dir);
    let manifest = Manifest::read(&dir).or_bad_input()?;
    let ens = status::collect(&dir, &manifest);
    let in_use = lock::in_use(&dir);
    let state = invocation_state(&manifest, &in_use);
    if args.json {
        let done: u32 = ens.iter().map(|e| e.impacts_done).sum();
        let total: u32 = ens.iter().map(|e| e.impacts).sum();
        super::print_json(&serde_json::json!({
            "dir": args.dir,
            "job": manifest.job,
            "fingerprint": manifest.fingerprint,
            "impacts": total,
            "impacts_done": done,
            "complete": done == total,
            "ensembles": ens,
            "cost": status::cost_estimate(&ens),
            "last_invocation": manifest.last_invocation,
            "state": state,
            "in_use_by": match &in_use {
                InUse::By(holder) => Some(holder),
                InUse::Gone(_) | InUse::Free | InUse::Unknown => None,
            },
        }))?;
    } else {
        print_status(&args.dir, &manifest, &ens, &in_use, &state);
    }
    let damaged: Vec<&ShardStatus> = ens
        .iter()
        .flat_map(|e| &e.shards)
        .filter(|s| s.state == ShardState::Damaged)
        .collect();
    for s in &damaged {
        eprintln!(
            "splash: error: {}",
            s.error.as_deref().unwrap_or("damaged checkpoint")
        );
    }
    Ok(super::success_if(damaged.is_empty()))
}

/// The last invocation's state as it truly is now: the manifest says "running" from its
/// start until it ends with a word, so a SIGKILL, a crash or a lost node leave it
/// saying so; the lock tells whether a process still runs.
fn invocation_state(manifest: &Manifest, in_use: &InUse) -> String {
    let said = &manifest.last_invocation.state;
    if *said != InvocationState::Running.to_string() {
        return said.clone();
    }
    match in_use {
        InUse::By(_) => said.clone(),
        InUse::Free | InUse::Gone(_) => STOPPED.into(),
        InUse::Unknown => "running, or stopped without a word (no lock to tell)".into(),
    }
}

/// What `splash status` calls a run no process runs any more.
const STOPPED: &str = "stopped (no process holds the lock)";

/// `splash status` as text: the job, the last invocation and whether a run holds the
/// directory now, the table, the partial shards.
fn print_status(
    dir: &Path,
    manifest: &Manifest,
    ens: &[EnsembleStatus],
    in_use: &InUse,
    state: &str,
) {
    let done: u32 = ens.iter().map(|e| e.impacts_done).sum();
    let total: u32 = ens.iter().map(|e| e.impacts).sum();
    println!(
        "job {} ({}) in {}: {done}/{total} impacts done",
        manifest.job,
        manifest.fingerprint,
        dir.display()
    );
    let mut last = manifest.last_invocation.clone();
    last.state = state.to_string();
    println!("{}", last.describe());
    match in_use {
        InUse::By(holder) => println!("in use now by {holder}"),
        InUse::Gone(holder) => println!(
            "its lock is held, but its holder is gone: {holder}; a process it started may \
             hold the lock, and `splash run` is refused until that ends"
        ),
        InUse::Free if state == STOPPED => println!(
            "it ended without a word (SIGKILL, a crash, a lost node); `splash run` resumes it"
        ),
        InUse::Free | InUse::Unknown => {}
    }
    print!("{}", status::table(ens));
    println!("{}", status::cost_estimate(ens).describe());
    for s in ens.iter().flat_map(|e| &e.shards) {
        if s.state == ShardState::Partial {
            println!(
                "  {} partial: {}/{} impacts, checkpoint written {} ago",
                s.id,
                s.impacts_done,
                s.impacts,
                s.checkpoint_age_s
                    .map_or_else(|| "-".into(), progress::human_seconds)
            );
        }
    }
}

/// `splash slurm`: prints the sbatch script.
pub fn slurm(args: SlurmArgs) -> Result<ExitCode> {
    let job = load_job(&args.job)?;
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let dir = args.dir.clone().unwrap_or_else(|| default_dir(&job));
    let shards = job.plan().shard_count() as u32;
    let tasks = args.tasks.unwrap_or(shards.min(1000));
    if tasks == 0 {
        return Err(refuse("--tasks 0 is outside the allowed range [1, inf)"));
    }
    if args.cpus_per_task == 0 {
        return Err(refuse(
            "--cpus-per-task 0 is outside the allowed range [1, inf)",
        ));
    }
    let exe = std::env::current_exe().context("cannot find the splash binary")?;
    print!(
        "{}",
        slurm::script(
            &job,
            &abs(&args.job),
            &abs(&dir),
            &exe,
            &SlurmOptions {
                tasks,
                cpus_per_task: args.cpus_per_task,
                time: args.time.clone(),
            }
        )
    );
    Ok(ExitCode::SUCCESS)
}
