//! Mutation tests of every reader of the project's files, on stable Rust: each reader
//! gets at least [`harness::DEFAULT_MUTANTS`] mutants of real files (made by the real
//! code, see `fuzz/seeds.rs`) with bits flipped, bytes set, the file cut, bytes
//! inserted, deleted, duplicated or zeroed, and length fields made huge.
//!
//! Every mutant must: not panic; take at most [`harness::TIME_BOUND`] of CPU (a watchdog
//! ends the process after 30 s of wall time, naming the mutant); allocate at
//! most [`harness::ALLOC_BOUND`] live at once (counted by this binary's allocator);
//! read (a mutant may still be valid, e.g. a changed comment) or give the reader's
//! typed error, whose message names the file. A file with a checksum over all it says
//! (bed file, state file, checkpoint, shard log) may read only as the seed read:
//! anything else would be damage taken for data; salvage may return a prefix of the
//! seed's impacts, never an impact the seed does not hold. Byte offsets, where they
//! apply: every shard-log error names the byte where the damaged record starts; a
//! state payload's codec errors name the payload offset. The text formats (job TOML,
//! checkpoint, manifest, LAMMPS data) place errors by line and field instead, and the
//! bed and state frames by the sizes their preamble announces.
//!
//! `SPLASH_FUZZ_SEED=N` picks the mutants (default fixed, so CI is reproducible) and
//! `SPLASH_FUZZ_MUTANTS=N` their number per reader, `SPLASH_FUZZ_ONLY=K` runs mutant K
//! alone. A failure names the reader, the
//! seed and the mutant index, and keeps the mutant's file.
//!
//!     cargo test --release --test fuzz
//!     SPLASH_FUZZ_SEED=7 SPLASH_FUZZ_MUTANTS=50000 cargo test --release --test fuzz shard

#[path = "fuzz/alloc.rs"]
mod alloc;
#[path = "fuzz/harness.rs"]
mod harness;
#[path = "fuzz/mutate.rs"]
mod mutate;
#[path = "fuzz/readers.rs"]
mod readers;
#[path = "fuzz/seeds.rs"]
mod seeds;

#[global_allocator]
static COUNTING: alloc::Counting = alloc::Counting;

/// Runs the listed reader called `name` (so the list, not this file, is what moves
/// with the readers).
fn fuzz(name: &str) {
    let (seed, mutants) = harness::settings();
    let all = readers::all();
    let reader = all
        .iter()
        .find(|r| r.name == name)
        .unwrap_or_else(|| panic!("no reader `{name}`"));
    harness::fuzz(seeds::fixture(), reader, seed, mutants);
}

#[test]
fn job_toml() {
    fuzz("job toml");
}

#[test]
fn bed_file() {
    fuzz("bed file");
}

#[test]
fn lammps_data() {
    fuzz("lammps data");
}

#[test]
fn impact_state() {
    fuzz("impact state");
}

#[test]
fn bed_prep_state() {
    fuzz("bed prep state");
}

#[test]
fn checkpoint() {
    fuzz("checkpoint");
}

#[test]
fn manifest() {
    fuzz("manifest");
}

#[test]
fn shard() {
    fuzz("shard");
}

#[test]
fn shard_salvage() {
    fuzz("shard salvage");
}
