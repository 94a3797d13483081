//! `splash validate`: the hard-case physics checks.

use std::process::ExitCode;

use anyhow::Result;
use splash::validate::{self, Size};

/// `splash validate`.
#[derive(clap::Args)]
pub struct ValidateArgs {
    #[arg(long)]
    json: bool,
    /// The smaller sizes `cargo test` uses.
    #[arg(long)]
    quick: bool,
}

/// Runs every case and prints the table (or the JSON document); exit 1 if any fails.
pub fn validate(args: ValidateArgs) -> Result<ExitCode> {
    let size = if args.quick { Size::Quick } else { Size::Full };
    let cases = super::in_pool(None, || validate::run_all(size))?;
    let ok = cases.iter().all(|c| c.pass);
    if args.json {
        super::print_json(&serde_json::json!({ "cases": cases, "pass": ok }))?;
    } else {
        print!("{}", validate::table(&cases));
        let failed = cases.iter().filter(|c| !c.pass).count();
        println!("{} passed, {} failed", cases.len() - failed, failed);
    }
    Ok(super::success_if(ok))
}
