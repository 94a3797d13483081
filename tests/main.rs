//! The integration tests, one test binary: each file beside this one is a module, so
//! the splash crate is linked once for all of them (Cargo.toml: `autotests = false`).
//! Run one file with `cargo test --release --test integration MODULE::`.

mod common;

mod cli;
mod crosscheck_friction;
mod crosscheck_lammps;
mod determinism;
mod friction;
mod impact_small;
mod job_files;
mod log_mcap;
mod repo_paths;
mod runner_disk_full;
mod runner_ending;
mod runner_kill;
mod runner_midimpact;
mod runner_sweep;
mod slurm_cluster;
mod validate_cases;
