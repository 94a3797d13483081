//! The `splash` command line: parse, dispatch to [`cli`], and map an error to its exit
//! code after printing its chain once (see `splash --help`).
//! Exit codes: 0 success, 1 a run or check failed, 2 bad input, 3 a run stopped by a
//! signal (checkpointed).

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    // A reader that stops reading (`splash status DIR | head`) ends the process quietly,
    // as it ends any Unix filter, instead of a panic at the next print.
    // SAFETY: sets a signal's disposition before any thread is started.
    unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    match cli::dispatch(cli::Cli::parse()) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("splash: error: {}", cli::error_text(&err));
            cli::exit_code(&err)
        }
    }
}
