//! The `run`, `status` and `slurm` subcommands (`src/main.rs` only dispatches here).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use super::signals::{self, Stop, EXIT_INTERRUPTED};
use super::slurm::{self, SlurmOptions};
use super::{status, RunOptions};
use crate::job::Job;
use crate::rundir::{Manifest, RunDir};

/// `splash run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The job file.
    pub job: PathBuf,
    /// Run directory (default: runs/JOB_NAME, from the job's `name`).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Array task index, from 0 (SLURM: $SLURM_ARRAY_TASK_ID).
    #[arg(long, requires = "shard_count")]
    pub shard_index: Option<u32>,
    /// Array task count: run only shards k with k mod N = I.
    #[arg(long, requires = "shard_index")]
    pub shard_count: Option<u32>,
}

/// `splash status`.
#[derive(clap::Args, Debug)]
pub struct StatusArgs {
    /// The run directory.
    pub dir: PathBuf,
    #[arg(long)]
    pub json: bool,
}

/// `splash slurm`.
#[derive(clap::Args, Debug)]
pub struct SlurmArgs {
    /// The job file.
    pub job: PathBuf,
    /// Run directory (default: runs/JOB_NAME, from the job's `name`).
    #[arg(long)]
    pub dir: Option<PathBuf>,
    /// Array tasks (default: one per shard, at most 1000).
    #[arg(long)]
    pub tasks: Option<u32>,
    /// CPUs per task.
    #[arg(long, default_value_t = 2)]
    pub cpus_per_task: u32,
    /// Time limit of each task.
    #[arg(long, default_value = "24:00:00")]
    pub time: String,
}

fn default_dir(job: &Job) -> PathBuf {
    PathBuf::from("runs").join(&job.name)
}

/// `splash run`: exit 0 when the share is complete, 1 when a shard failed, 2 on bad
/// input (nothing run), 3 when a signal stopped it (checkpointed; re-run to resume).
pub fn run(args: RunArgs) -> Result<ExitCode> {
    let job = Job::load(&args.job)?;
    let dir = args.dir.clone().unwrap_or_else(|| default_dir(&job));
    let stop = Stop::install().context("cannot install signal handlers")?;
    stop.watchdog(|sig| {
        eprintln!(
            "splash: {}: the impacts in flight did not finish within {} s; exiting without them \
             (every finished impact is checkpointed; they are redone on resume). Re-run the same command to resume.",
            signals::signal_name(sig),
            signals::GRACE.as_secs()
        );
    });
    let opts = RunOptions {
        dir,
        threads: args
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        array_task: args.shard_index.zip(args.shard_count),
        stop,
    };
    let report = match super::run(&job, &opts) {
        Ok(r) => r,
        // Refused input exits 2 (nothing ran); anything else failed a run that had
        // started (an unwritable or full disk while preparing a bed): exit 1.
        Err(e) if e.is_bad_input() => return Err(e.into()),
        Err(e) => {
            eprintln!(
                "splash: error: {}\nRe-run the same command to resume once the cause is fixed.",
                super::chain(&e)
            );
            return Ok(ExitCode::from(1));
        }
    };
    let manifest = Manifest::read(&RunDir::new(&report.dir))?;
    let statuses = status::collect(&RunDir::new(&report.dir), &manifest);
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
    print!("{}", status::table(&statuses));
    let done: u32 = statuses.iter().map(|e| e.impacts_done).sum();
    let total: u32 = statuses.iter().map(|e| e.impacts).sum();
    println!(
        "{done}/{total} impacts done; {} impacts in {:.1} s this run ({} of {} shards were already finished)",
        report.impacts_run, report.wall_seconds, report.shards_skipped, report.shards
    );
    println!("More results: splash-tools report {}", report.dir.display());
    if report.failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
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
        Ok(ExitCode::from(1))
    }
}

/// `splash status`: what is done, running or interrupted, and left. Reads only; exit 1
/// when a checkpoint is damaged.
pub fn status(args: StatusArgs) -> Result<ExitCode> {
    let dir = RunDir::new(&args.dir);
    let manifest = Manifest::read(&dir)?;
    let ens = status::collect(&dir, &manifest);
    let damaged: Vec<&status::ShardStatus> = ens
        .iter()
        .flat_map(|e| &e.shards)
        .filter(|s| s.state == status::ShardState::Damaged)
        .collect();
    let done: u32 = ens.iter().map(|e| e.impacts_done).sum();
    let total: u32 = ens.iter().map(|e| e.impacts).sum();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "dir": args.dir,
                "job": manifest.job,
                "fingerprint": manifest.fingerprint,
                "impacts": total,
                "impacts_done": done,
                "complete": done == total,
                "ensembles": ens,
                "last_invocation": manifest.last_invocation,
            }))?
        );
    } else {
        println!(
            "job {} ({}) in {}: {done}/{total} impacts done",
            manifest.job,
            manifest.fingerprint,
            args.dir.display()
        );
        println!("{}", manifest.last_invocation.describe());
        print!("{}", status::table(&ens));
        for s in ens.iter().flat_map(|e| &e.shards) {
            if s.state == status::ShardState::Partial {
                println!(
                    "  {} partial: {}/{} impacts, checkpoint written {} ago",
                    s.id,
                    s.impacts_done,
                    s.impacts,
                    s.checkpoint_age_s
                        .map_or_else(|| "-".into(), super::progress::human_seconds)
                );
            }
        }
    }
    for s in &damaged {
        eprintln!(
            "splash: error: {}",
            s.error.as_deref().unwrap_or("damaged checkpoint")
        );
    }
    Ok(if damaged.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `splash slurm`: prints the sbatch script.
pub fn slurm(args: SlurmArgs) -> Result<ExitCode> {
    let job = Job::load(&args.job)?;
    let abs = |p: &std::path::Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let dir = args.dir.clone().unwrap_or_else(|| default_dir(&job));
    let shards = job.plan().shard_count() as u32;
    let tasks = args.tasks.unwrap_or(shards.min(1000));
    if tasks == 0 {
        anyhow::bail!("--tasks 0 is outside the allowed range [1, inf)");
    }
    if args.cpus_per_task == 0 {
        anyhow::bail!("--cpus-per-task 0 is outside the allowed range [1, inf)");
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
