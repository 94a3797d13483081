//! The commit the `splash` library is built from, for the metadata every shard log
//! carries (`runner::job_meta`): `git describe --always --dirty --abbrev=12` (a
//! `-dirty` suffix when tracked files differ from the commit), or `unknown` outside a
//! git checkout.

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    let text = text.trim();
    (out.status.success() && !text.is_empty()).then(|| text.to_string())
}

fn main() {
    let commit = git(&["describe", "--always", "--dirty", "--abbrev=12"]);
    println!(
        "cargo:rustc-env=SPLASH_COMMIT={}",
        commit.as_deref().unwrap_or("unknown")
    );
    // Again when HEAD moves (a commit, a checkout) and when the library's sources
    // change (the dirty mark); not on every change of git's index, which `git status`
    // may rewrite.
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        println!(
            "cargo:rerun-if-changed={}",
            PathBuf::from(dir).join("HEAD").display()
        );
        if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
            println!(
                "cargo:rerun-if-changed={}",
                PathBuf::from(common).join("refs").display()
            );
        }
    }
    println!("cargo:rerun-if-changed=src");
}
