//! The subcommands of `splash`, one module per group: [`run`] (run, status, slurm),
//! [`bed`], [`impact`], [`lab`] (bench, bench-logging, crosscheck) and
//! [`validate`]. Each parses its flags, checks them, calls the library and prints; the
//! library never sees a flag.
//!
//! Errors: a refused input (a flag out of range, an input file that is missing or
//! damaged, a job the validator refuses) is wrapped in [`BadInput`] and exits 2; any
//! other error (an output that cannot be written, a run that broke off) exits 1.

mod bed;
mod impact;
mod lab;
mod run;
mod validate;

use std::error::Error;
use std::fmt;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use splash::job::ranges::{self, End, IntRange, OutOfRange, Range};

/// Exit code of a refused input.
const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a run or check that failed.
const EXIT_FAILED: u8 = 1;

/// `splash`: the command line.
#[derive(Parser)]
#[command(
    name = "splash",
    version,
    about = "DEM splash of a grain into a granular bed"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Hard-case physics checks; exits 1 if any case fails.
    Validate(validate::ValidateArgs),
    /// Prepare, import, export or inspect a bed file.
    #[command(subcommand)]
    Bed(bed::BedCommand),
    /// Run one impact on a bed and print its observables.
    Impact(impact::ImpactArgs),
    /// Retired: speed against error is a job with [[setting]] tables
    /// (jobs/speed-vs-error-9k.toml) and `splash-tools compare RUN --baseline NAME`.
    #[command(hide = true)]
    SpeedVsError(lab::SpeedVsErrorArgs),
    /// Throughput of the impact phase: grain-steps per second.
    Bench(lab::BenchArgs),
    /// Logging overhead: impacts run bare, with trajectory sampling, and sampled and
    /// written to an MCAP shard; prints per-impact times and the median overheads.
    BenchLogging(lab::BenchLoggingArgs),
    /// Run (or resume) a sweep: every shard of a job, or an array task's share.
    /// Exits 0 complete, 1 a shard failed, 2 bad input, 3 stopped by a signal.
    Run(run::RunArgs),
    /// What a run directory holds: done, partial and left, per ensemble.
    Status(run::StatusArgs),
    /// Print an sbatch script running a job as a SLURM job array.
    Slurm(run::SlurmArgs),
    /// Cross-check against LAMMPS: prepare, run and compare one impact's traces
    /// (scripts/crosscheck-lammps.sh drives it).
    #[command(subcommand)]
    Crosscheck(lab::CrossCommand),
}

/// Runs the parsed command; the exit code of a command that ran to its end.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Validate(args) => validate::validate(args),
        Command::Bed(cmd) => bed::bed(cmd),
        Command::Impact(args) => impact::impact(args),
        Command::SpeedVsError(args) => lab::speed_vs_error(args),
        Command::Bench(args) => lab::bench(args),
        Command::BenchLogging(args) => lab::bench_logging(args),
        Command::Run(args) => run::run(args),
        Command::Status(args) => run::status(args),
        Command::Slurm(args) => run::slurm(args),
        Command::Crosscheck(cmd) => lab::crosscheck(cmd),
    }
}

/// An error and its causes on one line, each cause once: a cause whose text an outer
/// message already shows (a message that embeds its source) is not repeated.
pub fn error_text(err: &anyhow::Error) -> String {
    let mut text = err.to_string();
    for cause in err.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text += ": ";
            text += &cause;
        }
    }
    text
}

/// The exit code of an error [`dispatch`] returned: 2 for a refused input, 1 otherwise.
pub fn exit_code(err: &anyhow::Error) -> ExitCode {
    if err.chain().any(|e| e.is::<BadInput>()) {
        ExitCode::from(EXIT_BAD_INPUT)
    } else {
        ExitCode::from(EXIT_FAILED)
    }
}

/// An error that is the user's input, refused before (or instead of) any work: exit 2.
/// It displays as the error it wraps, whose chain it keeps.
#[derive(Debug)]
pub struct BadInput(anyhow::Error);

impl fmt::Display for BadInput {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl Error for BadInput {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        self.0.source()
    }
}

/// A refused input with this message (a flag out of range names flag, value and range).
fn refuse(message: impl fmt::Display) -> anyhow::Error {
    BadInput(anyhow::anyhow!("{message}")).into()
}

/// Marks the error of a step that reads the user's input as a refused input.
trait OrBadInput<T> {
    fn or_bad_input(self) -> Result<T>;
}

impl<T, E: Into<anyhow::Error>> OrBadInput<T> for std::result::Result<T, E> {
    fn or_bad_input(self) -> Result<T> {
        self.map_err(|e| BadInput(e.into()).into())
    }
}

/// The exit code of a command that ran but whose run or check failed.
fn failed() -> ExitCode {
    ExitCode::from(EXIT_FAILED)
}

/// Exit 0 when `ok`, else 1.
fn success_if(ok: bool) -> ExitCode {
    if ok {
        ExitCode::SUCCESS
    } else {
        failed()
    }
}

/// Prints `value` as pretty JSON on stdout.
fn print_json(value: &impl serde::Serialize) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// Refuses a flag's value outside `range`, the range of the job-file field the flag
/// sets ([`ranges`]): "--speed 150 m/s is outside the allowed range (0, 100] m/s".
fn check_flag(flag: &str, range: &Range, value: f64) -> Result<()> {
    range
        .check(flag, value)
        .map_err(|e| refuse_flag(flag, &e, range.unit))
}

/// As [`check_flag`], for an integer flag.
fn check_int_flag(flag: &str, range: &IntRange, value: u64) -> Result<()> {
    range
        .check(flag, value)
        .map_err(|e| refuse_flag(flag, &e, ""))
}

/// Refuses `--multirate K` outside the job field's range (`setting[i].multirate_levels`).
fn check_multirate_flag(k: u32) -> Result<()> {
    ranges::MULTIRATE_LEVELS
        .check_because("--multirate", k.into(), "the slowest class")
        .map_err(refuse)
}

fn refuse_flag(flag: &str, e: &OutOfRange, unit: &str) -> anyhow::Error {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    refuse(format!(
        "{flag} {}{unit} is outside the allowed range {}",
        e.value, e.allowed
    ))
}

/// The box side of a bed the `bed` commands build or import, in cm: up to the job
/// files' largest, and from 2 cm (a bed for impacts needs 14 r, which the job validator
/// and the launch check ask for; small test beds need less).
const BOX_CM: Range = Range::new(End::Open(2.0), End::Closed(ranges::MAX_BOX_CM), "cm");

/// A box side in m from `--box` in cm, checked against [`BOX_CM`].
fn box_side(box_cm: f64) -> Result<f64> {
    check_flag("--box", &BOX_CM, box_cm)?;
    Ok(box_cm / 100.0)
}

/// Runs `op` inside a pool of `threads` workers (`None`: rayon's default), as every
/// command that steps a world does (see [`splash::world::in_pool`]).
fn in_pool<R: Send>(threads: Option<usize>, op: impl FnOnce() -> R + Send) -> Result<R> {
    splash::world::in_pool(threads.unwrap_or(0), op).context("starting the worker threads")
}

/// Refuses `--threads 0`.
fn check_threads(flag: &str, threads: Option<usize>) -> Result<()> {
    if threads == Some(0) {
        return Err(refuse(format!(
            "{flag} 0 is outside the allowed range [1, inf)"
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("cannot read x.bed: {source}")]
    struct Embeds {
        source: std::io::Error,
    }

    #[test]
    fn each_cause_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let err = anyhow::Error::new(Embeds { source: io }).context("reading the bed");
        assert_eq!(
            error_text(&err),
            "reading the bed: cannot read x.bed: no such file"
        );
    }

    #[test]
    fn only_a_refused_input_exits_2() {
        let refused = refuse("--speed 0 m/s is outside the allowed range (0, 100] m/s");
        assert_eq!(exit_code(&refused), ExitCode::from(EXIT_BAD_INPUT));
        let wrapped = refused.context("splash impact");
        assert_eq!(exit_code(&wrapped), ExitCode::from(EXIT_BAD_INPUT));
        let failed = anyhow::anyhow!("writing out.bed: disk full");
        assert_eq!(exit_code(&failed), ExitCode::from(EXIT_FAILED));
        let read: std::result::Result<(), _> = Err(anyhow::anyhow!("damaged"));
        assert_eq!(
            exit_code(&read.or_bad_input().unwrap_err()),
            ExitCode::from(EXIT_BAD_INPUT)
        );
    }
}
