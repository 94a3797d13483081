//! `splash-tools`: replay Splash's MCAP logs, compute the paper's observables, draw its
//! figures and write the splash function. Exit codes: 0 success, 1 failed (an output
//! could not be written), 2 bad input (a missing or damaged file, a bad argument).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use splash_tools::draw::picture::picture;
use splash_tools::export::replay::{replay, ReplayOptions};
use splash_tools::export::tables::export;
use splash_tools::export::vtk::export_vtk;
use splash_tools::read::logs::Source;
use splash_tools::report::{report, LoadOptions, ReportOptions};
use splash_tools::{BadInput, ToolError};

#[derive(Parser)]
#[command(
    name = "splash-tools",
    version,
    about = "Replays Splash's MCAP logs and computes the paper's observables"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// List the impacts of one shard log: parameters, rebound, ejected grains, stop rule.
    Replay {
        file: PathBuf,
        /// Only the impact with this index in its ensemble (as listed).
        #[arg(long)]
        impact: Option<u32>,
        /// One JSON document on stdout.
        #[arg(long)]
        json: bool,
        /// Read every complete impact before damage instead of refusing the file.
        #[arg(long)]
        salvage: bool,
        /// With --json: include the trajectory frames.
        #[arg(long, requires = "json")]
        frames: bool,
    },
    /// Observables, fits and the paper's values for a run directory (or MCAP files).
    Report {
        #[command(flatten)]
        logs: Logs,
        /// Write the figures (PNG, SVG), report.md and report.json here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the JSON document instead of the Markdown report.
        #[arg(long)]
        json: bool,
        /// Evaluate the claims of this file instead of the paper's (`tools/claims.toml`,
        /// which the binary carries; same format).
        #[arg(long, value_name = "FILE")]
        claims: Option<PathBuf>,
        /// Another run whose beds measure a cause of a disagreement (the paper's FCC
        /// grain count, a turned lattice): each claim that differs is measured on it
        /// too, where its speeds and angles are there. A run directory, or the
        /// report.json its report wrote (a published results folder's), whose claims
        /// are taken as that report measured them. Repeatable.
        #[arg(long, value_name = "RUN_DIR|REPORT_JSON")]
        related: Vec<PathBuf>,
    },
    /// Write every impact and every ejected grain as CSV tables (impacts.csv.zst,
    /// ejections.csv.zst), from the logs alone.
    Export {
        /// A run directory, or one or more MCAP shard logs.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Write both tables into this folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Read damaged logs up to the damage instead of refusing them.
        #[arg(long)]
        salvage: bool,
    },
    /// Write one impact's logged frames as a ParaView time series: a .vtp per frame
    /// (grains as points with radius, velocity, speed, timing group, grain id; the
    /// container as a box) and a .pvd collection, from the log alone.
    ExportVtk {
        #[command(flatten)]
        one: OneImpact,
        /// Write the .pvd and a folder of .vtp files here (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw one impact: its ejecta trajectories from the side and from above and their
    /// heights over time, coloured by timing group, the incident grain in black.
    Picture {
        #[command(flatten)]
        one: OneImpact,
        /// The picture to write: FILE.png or FILE.svg.
        #[arg(long)]
        out: PathBuf,
    },
    /// Two runs of the same impacts (same seeds) under two models, pair by pair: every
    /// ensemble's e_R, n, theta_E, r (paper's, translational, with rotation) and
    /// energy shares in both, and B - A with its standard error. With `--baseline NAME`
    /// and one run directory of a job with [[setting]] tables: speed against error,
    /// every setting paired with NAME's impacts.
    Compare {
        /// Run A: a run directory, or one MCAP shard log.
        a: PathBuf,
        /// Run B, the same way (not with --baseline).
        #[arg(required_unless_present = "baseline", conflicts_with = "baseline")]
        b: Option<PathBuf>,
        /// The setting the others are paired with (A a run directory of a job with
        /// [[setting]] tables).
        #[arg(long)]
        baseline: Option<String>,
        /// Write compare.md and compare.json here (with --baseline, also compare.csv;
        /// created if missing).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the JSON document instead of the Markdown tables.
        #[arg(long)]
        json: bool,
        /// With --baseline: print CSV instead of the Markdown table.
        #[arg(long, requires = "baseline", conflicts_with = "json")]
        csv: bool,
        /// Read damaged logs up to the damage instead of refusing them.
        #[arg(long)]
        salvage: bool,
    },
    /// Write the fitted splash function as JSON (schema in docs/commands.md).
    SplashFunction {
        #[command(flatten)]
        logs: Logs,
        /// Write the splash function here.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The logs `report` and `splash-function` read, and how.
#[derive(Args)]
struct Logs {
    /// A run directory, or one or more MCAP shard logs.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Recompute ejection from the trajectories at this height above the surface (m).
    #[arg(long, value_name = "H")]
    z_th_above_surface: Option<f64>,
    /// Count only each impact's first splash: leave out the ejecta that cross z_th
    /// after the incident grain lands again (a grazing rebound the
    /// box's walls turn back lands and splashes a second time).
    #[arg(long)]
    first_splash_only: bool,
    /// Read damaged logs up to the damage instead of refusing them.
    #[arg(long)]
    salvage: bool,
}

/// The one impact `export-vtk` and `picture` read.
#[derive(Args)]
struct OneImpact {
    /// One MCAP shard log.
    file: PathBuf,
    /// The impact with this index in its ensemble (as `replay` lists).
    #[arg(long)]
    impact: u32,
    /// Read a damaged log up to the damage instead of refusing it.
    #[arg(long)]
    salvage: bool,
}

impl Logs {
    /// The inputs, checked, and the load options.
    fn source(&self) -> Result<(Source, LoadOptions), ExitCode> {
        check_height(self.z_th_above_surface).map_err(bad)?;
        let source = Source::from_args(&self.inputs).map_err(bad)?;
        let opts = LoadOptions {
            salvage: self.salvage,
            z_th_above_surface: self.z_th_above_surface,
            first_splash_only: self.first_splash_only,
        };
        Ok((source, opts))
    }
}

const EXIT_FAILED: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;

fn bad(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("splash-tools: error: {msg}");
    ExitCode::from(EXIT_BAD_INPUT)
}

/// A failure that is not bad input (exit 1), on stderr.
fn failed(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("splash-tools: error: {msg}");
    ExitCode::from(EXIT_FAILED)
}

/// A command's error on stderr, with its exit code.
fn exit_of(e: ToolError) -> ExitCode {
    match e {
        ToolError::Input(e) => bad(e),
        ToolError::Output(e) => failed(e),
    }
}

fn check_height(h: Option<f64>) -> Result<(), BadInput> {
    match h {
        Some(h) if !(h.is_finite() && h > 0.0) => Err(BadInput(format!(
            "--z-th-above-surface {h} is outside the allowed range (0, inf) m"
        ))),
        _ => Ok(()),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli.cmd {
        Cmd::Replay {
            file,
            impact,
            json,
            salvage,
            frames,
        } => run_replay(
            &file,
            &ReplayOptions {
                impact,
                json,
                salvage,
                frames,
            },
        ),
        Cmd::Report {
            logs,
            out,
            json,
            claims,
            related,
        } => run_report(
            &logs,
            ReportOptions {
                out,
                json,
                claims,
                related,
                ..ReportOptions::default()
            },
        ),
        Cmd::SplashFunction { logs, out } => run_splash_function(&logs, &out),
        Cmd::Compare {
            a,
            b,
            baseline,
            out,
            json,
            csv,
            salvage,
        } => match (b, baseline) {
            (_, Some(name)) => {
                let print = if json {
                    Print::Json
                } else if csv {
                    Print::Csv
                } else {
                    Print::Markdown
                };
                run_compare_settings(&a, &name, out.as_deref(), print, salvage)
            }
            (Some(b), None) => run_compare(&a, &b, out.as_deref(), json, salvage),
            (None, None) => bad(BadInput("compare: give run B, or --baseline NAME".into())),
        },
        Cmd::Export {
            inputs,
            out,
            salvage,
        } => run_export(&inputs, &out, salvage),
        Cmd::ExportVtk { one, out } => run_export_vtk(&one, &out),
        Cmd::Picture { one, out } => run_picture(&one, &out),
    }
}

/// `replay`: the listing on stdout, the read rate on stderr.
fn run_replay(file: &Path, opts: &ReplayOptions) -> ExitCode {
    match replay(file, opts) {
        Ok(out) => {
            if let Some(w) = &out.warning {
                eprintln!("splash-tools: warning: {w}");
            }
            let _ = std::io::stdout().write_all(out.stdout.as_bytes());
            let mb = out.bytes as f64 / 1e6;
            eprintln!(
                "splash-tools: read {} impacts ({mb:.2} MB) in {:.3} s: {:.0} impacts/s, {:.1} MB/s",
                out.impacts,
                out.read_seconds,
                out.impacts as f64 / out.read_seconds.max(1e-9),
                mb / out.read_seconds.max(1e-9)
            );
            ExitCode::SUCCESS
        }
        Err(e) => bad(e),
    }
}

/// `report`: the report on stdout, the files written and the read time on stderr.
fn run_report(logs: &Logs, opts: ReportOptions) -> ExitCode {
    let (source, load) = match logs.source() {
        Ok(s) => s,
        Err(code) => return code,
    };
    let opts = ReportOptions { load, ..opts };
    match report(&source, &opts) {
        Ok(r) => {
            let _ = std::io::stdout().write_all(r.stdout.as_bytes());
            for f in &r.files {
                eprintln!("splash-tools: wrote {}", f.display());
            }
            eprintln!(
                "splash-tools: {} impacts ({:.2} MB) read and analysed in {:.2} s",
                r.loaded.impacts(),
                r.loaded.bytes() as f64 / 1e6,
                r.loaded.read_seconds
            );
            ExitCode::SUCCESS
        }
        Err(e) => exit_of(e),
    }
}

/// What `compare --baseline` prints.
enum Print {
    Markdown,
    Json,
    Csv,
}

/// `compare RUN --baseline NAME`: the table (or JSON, or CSV) on stdout, the files
/// written on stderr.
fn run_compare_settings(
    dir: &Path,
    baseline: &str,
    out: Option<&Path>,
    print: Print,
    salvage: bool,
) -> ExitCode {
    use splash_tools::compare::settings;
    if !dir.is_dir() {
        return bad(BadInput(format!(
            "{}: not a run directory (--baseline compares the settings of one run)",
            dir.display()
        )));
    }
    let c = match settings::load::load(dir, salvage).and_then(|r| settings::compare(&r, baseline)) {
        Ok(c) => c,
        Err(e) => return bad(e),
    };
    let markdown = settings::markdown(&c);
    let csv = settings::csv(&c);
    let mut json = serde_json::to_string_pretty(&c).expect("JSON serialises");
    json.push('\n');
    if let Some(out) = out {
        let written = std::fs::create_dir_all(out)
            .map_err(|e| ToolError::write(out, e))
            .and_then(|()| {
                [
                    ("compare.md", &markdown),
                    ("compare.csv", &csv),
                    ("compare.json", &json),
                ]
                .into_iter()
                .map(|(name, text)| {
                    let p = out.join(name);
                    splash_format::store::write_atomic(&p, text.as_bytes())
                        .map_err(|e| ToolError::write(&p, e))
                        .map(|()| p)
                })
                .collect::<Result<Vec<_>, _>>()
            });
        match written {
            Ok(files) => files
                .iter()
                .for_each(|f| eprintln!("splash-tools: wrote {}", f.display())),
            Err(e) => return exit_of(e),
        }
    }
    let text = match print {
        Print::Markdown => &markdown,
        Print::Json => &json,
        Print::Csv => &csv,
    };
    let _ = std::io::stdout().write_all(text.as_bytes());
    ExitCode::SUCCESS
}

/// `compare`: the tables (or JSON) on stdout, the files written on stderr.
fn run_compare(a: &Path, b: &Path, out: Option<&Path>, json: bool, salvage: bool) -> ExitCode {
    let sources = Source::from_args(&[a.to_path_buf()])
        .and_then(|a| Ok((a, Source::from_args(&[b.to_path_buf()])?)));
    let (sa, sb) = match sources {
        Ok(s) => s,
        Err(e) => return bad(e),
    };
    let opts = LoadOptions {
        salvage,
        ..LoadOptions::default()
    };
    match splash_tools::compare::paired::compare_runs(&sa, &sb, &opts, out) {
        Ok(o) => {
            let text = if json { &o.json } else { &o.markdown };
            let _ = std::io::stdout().write_all(text.as_bytes());
            for f in &o.files {
                eprintln!("splash-tools: wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => exit_of(e),
    }
}

/// `splash-function`: the document written to `out`.
fn run_splash_function(logs: &Logs, out: &Path) -> ExitCode {
    let (source, load) = match logs.source() {
        Ok(s) => s,
        Err(code) => return code,
    };
    let (loaded, o) = match splash_tools::report::observables_of(&source, &load) {
        Ok(x) => x,
        Err(e) => return bad(e),
    };
    let doc = splash_tools::export::splash_function::document(&loaded, &o);
    let mut text = serde_json::to_string_pretty(&doc).expect("JSON serialises");
    text.push('\n');
    if let Err(e) = splash_format::store::write_atomic(out, text.as_bytes()) {
        return exit_of(ToolError::write(out, e));
    }
    eprintln!(
        "splash-tools: wrote {} ({} impacts, {} beds)",
        out.display(),
        loaded.impacts(),
        o.beds.len()
    );
    ExitCode::SUCCESS
}

/// `export`: both tables written into `out`; what was written on stderr.
fn run_export(inputs: &[PathBuf], out: &Path, salvage: bool) -> ExitCode {
    let source = match Source::from_args(inputs) {
        Ok(s) => s,
        Err(e) => return bad(e),
    };
    match export(&source, salvage, out) {
        Ok(o) => {
            for (f, rows) in o.files.iter().zip([o.ejections, o.impacts]) {
                eprintln!("splash-tools: wrote {} ({rows} rows)", f.display());
            }
            let unfinished = o.unfinished_shards();
            if unfinished > 0 {
                eprintln!(
                    "splash-tools: partial sweep: {unfinished} of {} shards are not finished; the tables hold their complete impacts only",
                    o.shards.len()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => exit_of(e),
    }
}

/// `export-vtk`: the collection and frames written into `out`; what was written on stderr.
fn run_export_vtk(one: &OneImpact, out: &Path) -> ExitCode {
    match export_vtk(&one.file, one.impact, one.salvage, out) {
        Ok(o) => {
            if let Some(w) = &o.warning {
                eprintln!("splash-tools: warning: {w}");
            }
            eprintln!(
                "splash-tools: wrote {} ({} frames, {} grain points)",
                o.collection.display(),
                o.frames,
                o.points
            );
            match &o.container {
                Some(c) => eprintln!("splash-tools: wrote {} (the container)", c.display()),
                None => eprintln!(
                    "splash-tools: no container: the bed came from a file, whose box the log does not carry"
                ),
            }
            if o.skipped > 0 {
                eprintln!(
                    "splash-tools: left out {} grain positions that are not finite (grains that left the box)",
                    o.skipped
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => exit_of(e),
    }
}

/// `picture`: the file written, on stderr.
fn run_picture(one: &OneImpact, out: &Path) -> ExitCode {
    match picture(&one.file, one.impact, one.salvage, out) {
        Ok(warning) => {
            if let Some(w) = warning {
                eprintln!("splash-tools: warning: {w}");
            }
            eprintln!("splash-tools: wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => exit_of(e),
    }
}
