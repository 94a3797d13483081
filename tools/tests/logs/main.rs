//! splash-tools against real logs: the runner's smoke job (jobs/smoke.toml, 8 impacts in
//! 4 shards, a few seconds) run once per test binary through the splash library.
//! One test binary, so the smoke job runs once for all of them.

mod common;

mod compare;
mod draw;
mod export;
mod read;
mod report;
