//! The real files the mutants start from, made once per test process by the real
//! code: a tiny job run by the `splash` binary (its job file, manifest, bed file,
//! shard log and checkpoint), a bed poured with the friction option and written by
//! the bed writer, the state of an impact stopped midway, the state of a stopped bed
//! preparation, and a LAMMPS data file written by its writer.

use splash::bed::{self, Bed, PourOptions, PrepControl, PrepOutcome};
use splash::impact::{ImpactOptions, ImpactRun};
use splash::model::friction::FrictionModel;
use splash::model::Params;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// Everything the readers' seeds come from.
pub struct Fixture {
    /// The run directory of the tiny job.
    pub run: PathBuf,
    /// The job file the run was given.
    pub job: PathBuf,
    /// The run's bed, as its bed file holds it, and that file.
    pub bed: Bed,
    pub bed_file: PathBuf,
    /// A bed poured with the friction option (a version-2 bed file).
    pub friction_bed_file: PathBuf,
    /// The run's finished shard log and its checkpoint.
    pub shard: PathBuf,
    pub checkpoint: PathBuf,
    /// An impact on `bed` stopped midway: its options and state payload.
    pub impact: ImpactOptions,
    pub impact_state: Vec<u8>,
    /// A bed preparation stopped at its first check: its options and state payload.
    pub prep: PourOptions,
    pub prep_state: Vec<u8>,
    /// `bed` as a LAMMPS data file.
    pub lammps: PathBuf,
}

/// The fixture, built by the first test that asks.
pub fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(build)
}

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// The one file with `ext` under `dir` (one level of folders down).
fn find(dir: &Path, ext: &str) -> PathBuf {
    let mut hits = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let inner: Vec<PathBuf> = if p.is_dir() {
            std::fs::read_dir(&p)
                .unwrap()
                .map(|f| f.unwrap().path())
                .collect()
        } else {
            vec![p]
        };
        hits.extend(
            inner
                .into_iter()
                .filter(|f| f.extension().is_some_and(|x| x == ext)),
        );
    }
    assert_eq!(
        hits.len(),
        1,
        "{ext} files under {}: {hits:?}",
        dir.display()
    );
    hits.remove(0)
}

fn build() -> Fixture {
    let root = std::env::temp_dir().join(format!("splash-fuzz-{}-seeds", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let (job, run) = run_tiny_job(&root);
    let bed_file = find(&run.join("beds"), "bed");
    let bed = bed::file::read_bed(&bed_file).unwrap();
    let friction_bed_file = root.join("friction.bed");
    bed::file::write_bed(&friction_bed_file, &friction_bed()).unwrap();
    let lammps = root.join("bed.data");
    bed::lammps::write_lammps_data(&lammps, &bed).unwrap();
    let (impact, impact_state) = stopped_impact(&bed);
    let (prep, prep_state) = stopped_preparation();
    Fixture {
        shard: find(&run, "mcap"),
        checkpoint: find(&run, "ckpt"),
        run,
        job,
        bed,
        bed_file,
        friction_bed_file,
        impact,
        impact_state,
        prep,
        prep_state,
        lammps,
    }
}

/// `jobs/smoke.toml` cut to one ensemble of two impacts in one shard, run by the
/// binary on one thread: seconds.
fn run_tiny_job(root: &Path) -> (PathBuf, PathBuf) {
    let mut text = std::fs::read_to_string(repo("jobs/smoke.toml")).unwrap();
    for (from, to) in [
        ("impacts_per_ensemble = 4", "impacts_per_ensemble = 2"),
        ("angles_deg = [40.0, 90.0]", "angles_deg = [90.0]"),
    ] {
        assert!(text.contains(from), "smoke.toml lacks {from:?}");
        text = text.replace(from, to);
    }
    let job = root.join("tiny.toml");
    std::fs::write(&job, text).unwrap();
    let run = root.join("run");
    let out = Command::new(env!("CARGO_BIN_EXE_splash"))
        .arg("run")
        .arg(&job)
        .arg("--dir")
        .arg(&run)
        .args(["--threads", "1"])
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "the tiny job failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (job, run)
}

/// 100 grains poured with the friction option into a 4 cm box, so the bed file has
/// spins and held springs.
fn friction_bed() -> Bed {
    bed::pour_rp(&PourOptions {
        grains: 100,
        params: Params {
            box_side: 0.04,
            ..Params::default()
        },
        seed: 3,
        friction: Some(FrictionModel::with_friction(0.5)),
        ..PourOptions::default()
    })
    .unwrap()
    .bed
}

/// A head-on impact on `bed` stopped after 1500 steps (after the hit: the detector,
/// active set and recorder all hold state).
fn stopped_impact(bed: &Bed) -> (ImpactOptions, Vec<u8>) {
    let mut opts = ImpactOptions::new(25.0, 90.0, 2);
    opts.max_time = 0.005;
    let mut run = ImpactRun::new(bed, &opts);
    while run.steps() < 1500 {
        assert!(run.advance().is_none(), "the impact ended before its cut");
    }
    let payload = run.save();
    (opts, payload)
}

/// The options of the stopped preparation: 20 grains in a 3 cm box, a small state
/// poured in moments.
fn prep_options() -> PourOptions {
    PourOptions {
        grains: 20,
        params: Params {
            box_side: 0.03,
            ..Params::default()
        },
        seed: 4,
        ..PourOptions::default()
    }
}

/// The state a preparation saves when its hook stops it at the first check.
fn stopped_preparation() -> (PourOptions, Vec<u8>) {
    let opts = prep_options();
    let mut saved = None;
    let mut hook = |save: &dyn Fn() -> Vec<u8>| {
        saved = Some(save());
        true
    };
    let mut ctl = PrepControl {
        resume: None,
        hook: Some(&mut hook),
    };
    let outcome = bed::pour_rp_with(&opts, &mut ctl).unwrap();
    assert!(matches!(outcome, PrepOutcome::Stopped));
    (opts, saved.expect("the hook saved"))
}
