//! Job files and the plan: the shipped jobs load and say what they run, every good
//! file loads, every bad file is refused with the error its first line expects
//! (`# expect: ...`), and the plan is deterministic, independent of the shard size
//! and split exactly once across array tasks.

use crate::common::temp_dir;
use splash::job::{impact_seed, BedSource, ImpactId, Job, SweepPlan};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    assert!(!v.is_empty(), "no .toml files in {}", dir.display());
    v
}

fn load(rel: &str) -> Job {
    let p = root().join(rel);
    Job::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn seed_map(plan: &SweepPlan) -> HashMap<ImpactId, u64> {
    plan.impacts().map(|i| (i.id.clone(), i.seed)).collect()
}

#[test]
fn shipped_jobs_load_and_say_what_they_run() {
    let paper = load("jobs/paper.toml");
    let plan = paper.plan();
    assert_eq!(plan.ensembles.len(), 24);
    assert_eq!(plan.shard_count(), 240);
    assert_eq!(plan.impact_count(), 2400);
    assert_eq!(paper.impacts_per_ensemble, 100);
    assert_eq!(paper.speeds_m_s, vec![10.0, 25.0, 40.0]);
    assert_eq!(paper.angles_deg, vec![10.0, 40.0, 60.0, 90.0]);
    assert_eq!(
        paper.beds[0].source,
        BedSource::Rp {
            grains: 32768,
            box_cm: 35.0,
            seed: 1
        }
    );
    assert_eq!(
        paper.beds[1].source,
        BedSource::Fcc {
            layers: 24,
            box_cm: 35.0,
            quarter_turns: 0
        }
    );

    let quick = load("jobs/quick.toml").plan();
    assert!(quick.impact_count() <= 32, "quick must stay quick");
    assert!(quick.shard_count() >= 2, "quick should keep 2 cores busy");

    let smoke_job = load("jobs/smoke.toml");
    let smoke = smoke_job.plan();
    assert!(smoke.impact_count() <= 8 && smoke.shard_count() >= 2);
    assert!(smoke_job.impact.max_time_s <= 0.01);
    assert!(
        smoke_job.impacts_per_ensemble >= 4,
        "the shard-size test runs an ensemble as 1 shard and as 4"
    );
}

/// Every `key = value` line of a shipped job carries a comment (on the line or on
/// the line above), and paper.toml mentions every field of the schema.
#[test]
fn shipped_jobs_document_every_field() {
    for path in toml_files(&root().join("jobs")) {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut prev = "";
        for (n, line) in text.lines().enumerate() {
            let t = line.trim();
            let is_key = !t.starts_with('#') && !t.starts_with('[') && t.contains('=');
            if is_key {
                assert!(
                    t.contains('#') || prev.starts_with('#'),
                    "{}:{}: `{t}` has no comment",
                    path.display(),
                    n + 1
                );
            }
            if !t.is_empty() {
                prev = t;
            }
        }
    }
    let paper = load("jobs/paper.toml");
    let text = std::fs::read_to_string(root().join("jobs/paper.toml")).unwrap();
    fn keys(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, v) in m {
                    out.push(k.clone());
                    keys(v, out);
                }
            }
            serde_json::Value::Array(a) => a.iter().for_each(|v| keys(v, out)),
            _ => {}
        }
    }
    let mut all = Vec::new();
    keys(&paper.to_json(), &mut all);
    all.extend([
        "path".to_string(),
        "layers".to_string(),
        "grains".to_string(),
    ]);
    // `impact.ke_stop_fraction` is deprecated: read, but out of the documented schema.
    for k in all.into_iter().filter(|k| k != "ke_stop_fraction") {
        assert!(text.contains(&k), "jobs/paper.toml does not mention `{k}`");
    }
}

#[test]
fn good_jobs_load() {
    let files = toml_files(&root().join("tests/jobs/good"));
    assert!(files.len() >= 7, "tests/jobs/good holds 7 jobs: {files:?}");
    for path in files {
        let job = Job::load(&path).unwrap_or_else(|e| panic!("{e}"));
        // The normalised form parses back to the same job.
        let again = Job::parse(&job.to_toml(), &path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(job.fingerprint(), again.fingerprint(), "{}", path.display());
        assert!(job.plan().impact_count() > 0);
    }
}

#[test]
fn bad_jobs_are_refused_with_their_expected_error() {
    let files = toml_files(&root().join("tests/jobs/bad"));
    assert!(files.len() >= 20);
    let mut failures = Vec::new();
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let expect = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# expect: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: ...`", path.display()))
            .trim_end();
        assert!(!expect.is_empty());
        match Job::load(&path) {
            Ok(_) => failures.push(format!("{}: loaded, but should fail", path.display())),
            Err(e) => {
                let msg = e.to_string();
                if !msg.contains(expect) {
                    failures.push(format!(
                        "{}:\n  expected: {expect}\n  got:      {msg}",
                        path.display()
                    ));
                }
                assert!(
                    msg.starts_with(&path.display().to_string()),
                    "the message must start with the file name: {msg}"
                );
                assert_eq!(e.file(), path.as_path());
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn unreadable_job_names_the_file() {
    let p = root().join("tests/jobs/no-such-job.toml");
    let msg = Job::load(&p).unwrap_err().to_string();
    assert!(
        msg.contains("no-such-job.toml: cannot read the job file"),
        "{msg}"
    );
}

#[test]
fn file_beds_resolve_from_the_job_folder() {
    let dir = temp_dir("job-files");
    std::fs::create_dir_all(dir.join("beds")).unwrap();
    // One lattice layer in an 8 cm box: room for the vertical launch (loading the job
    // checks the launches against the bed file's box).
    let params = splash::model::Params {
        box_side: 0.08,
        ..Default::default()
    };
    let positions = splash::bed::fcc_positions(1, params.box_side, params.radius);
    let bed = splash::bed::Bed {
        kind: splash::bed::BedKind::Fcc,
        params,
        seed: 0,
        velocities: vec![Default::default(); positions.len()],
        positions,
        notes: "one unrelaxed layer".into(),
        friction: None,
    };
    splash::bed::file::write_bed(&dir.join("beds/mine.bed"), &bed).unwrap();
    let job = dir.join("j.toml");
    std::fs::write(
        &job,
        "name = \"f\"\nseed = 1\nimpacts_per_ensemble = 2\nshard_size = 1\n\
         speeds_m_s = [25]\nangles_deg = [90]\n\
         [[bed]]\nname = \"mine\"\nkind = \"file\"\npath = \"beds/mine.bed\"\n",
    )
    .unwrap();
    let j = Job::load(&job).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(j.bed_file_path(&j.beds[0]), Some(dir.join("beds/mine.bed")));
    assert_eq!(j.bed_params(&j.beds[0]), None);
    assert!(j.bed_key(&j.beds[0]).starts_with("file-"));
    // A file that is not a bed is refused when the job is loaded, naming the field.
    std::fs::write(dir.join("beds/mine.bed"), b"placeholder").unwrap();
    let msg = Job::load(&job).unwrap_err().to_string();
    assert!(
        msg.contains("field `bed[0].path`") && msg.contains("not a bed file"),
        "{msg}"
    );
    std::fs::remove_file(dir.join("beds/mine.bed")).unwrap();
    let msg = Job::load(&job).unwrap_err().to_string();
    assert!(
        msg.contains("field `bed[0].path`") && msg.contains("is not a file"),
        "{msg}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn fingerprint_ignores_layout_and_follows_values() {
    let a = load("tests/jobs/good/same-a.toml");
    let b = load("tests/jobs/good/same-b.toml");
    assert_eq!(a.fingerprint(), b.fingerprint());
    assert!(a.diff(&b).is_empty(), "{:?}", a.diff(&b));
    assert_eq!(a.fingerprint().len(), 32);

    let mut c = a.clone();
    if let BedSource::Rp { grains, .. } = &mut c.beds[0].source {
        *grains = 501;
    }
    c.angles_deg[1] = 89.0;
    c.validate().unwrap();
    assert_ne!(a.fingerprint(), c.fingerprint());
    assert_eq!(
        a.diff(&c),
        vec![
            "`angles_deg`: [40, 90] -> [40, 89]".to_string(),
            "`bed[0].grains`: 500 -> 501".to_string(),
        ]
    );
    // The source path is not part of the job.
    let mut d = a.clone();
    d.source = PathBuf::from("elsewhere/same.toml");
    assert_eq!(a.fingerprint(), d.fingerprint());
    // Every single-field change shows.
    let mut e = a.clone();
    e.impact.ke_stop_fraction = 2e-3;
    assert_eq!(
        a.diff(&e),
        vec!["`impact.ke_stop_fraction`: 0.001 -> 0.002".to_string()]
    );
    let mut f = a.clone();
    f.seed += 1;
    assert_ne!(a.fingerprint(), f.fingerprint());
}

#[test]
fn plan_is_deterministic() {
    let a = load("jobs/paper.toml");
    let b = load("jobs/paper.toml");
    assert_eq!(a, b);
    assert_eq!(a.plan(), b.plan());
    assert_eq!(a.plan().fingerprint, a.fingerprint());
    // Ids and seeds are all distinct.
    let plan = a.plan();
    let ids: HashSet<String> = plan.impacts().map(|i| i.id.to_string()).collect();
    let seeds: HashSet<u64> = plan.impacts().map(|i| i.seed).collect();
    assert_eq!(ids.len(), 2400);
    assert_eq!(seeds.len(), 2400);
    let shard_ids: HashSet<&str> = plan.shards().map(|(_, s)| s.id.as_str()).collect();
    assert_eq!(shard_ids.len(), 240);
}

/// The seed function is part of the results: pin it (values checked against an
/// independent Python implementation of the documented mixing).
#[test]
fn impact_seed_is_pinned() {
    assert_eq!(
        impact_seed(20240601, "rp", 25.0, 90.0, 0),
        0x19e9_e83e_deed_a0e3
    );
    assert_eq!(impact_seed(0, "fcc", 10.0, 10.0, 99), 0xdc06_be55_916d_3f82);
    let plan = load("jobs/paper.toml").plan();
    let first = &plan.ensembles[0].shards[0].impacts[0];
    assert_eq!(first.id.to_string(), "rp_v10_a10/impact-000");
    assert_eq!(first.seed, impact_seed(20240601, "rp", 10.0, 10.0, 0));
}

#[test]
fn seeds_do_not_depend_on_shard_size_or_list_order() {
    let job = load("jobs/paper.toml");
    let reference = seed_map(&job.plan());
    for size in [1, 4, 100, 7, 1000] {
        let mut j = job.clone();
        j.shard_size = size;
        j.validate().unwrap();
        let plan = j.plan();
        assert_eq!(seed_map(&plan), reference, "shard_size {size}");
        assert_eq!(plan.shard_count(), 24 * 100usize.div_ceil(size as usize));
    }
    let mut j = job.clone();
    j.speeds_m_s.reverse();
    j.angles_deg.reverse();
    j.beds.reverse();
    assert_eq!(seed_map(&j.plan()), reference);
    // A different job seed changes every seed.
    let mut j = job.clone();
    j.seed += 1;
    let other = seed_map(&j.plan());
    assert!(reference.iter().all(|(id, s)| other[id] != *s));
}

#[test]
fn shards_are_contiguous_and_cover_each_ensemble() {
    let mut job = load("tests/jobs/good/full.toml");
    assert_eq!(job.shard_size, 7);
    job.impacts_per_ensemble = 100;
    let plan = job.plan();
    for ens in &plan.ensembles {
        assert_eq!(ens.shards.len(), 15);
        let mut next = 0;
        for (k, shard) in ens.shards.iter().enumerate() {
            assert_eq!(shard.index as usize, k);
            assert_eq!(shard.id, format!("{}/shard-{k:03}", ens.id));
            assert_eq!(shard.file_stem(), format!("shard-{k:03}"));
            let r = shard.range();
            assert_eq!(r.start, next);
            assert_eq!(r.len(), if k < 14 { 7 } else { 2 });
            for (imp, index) in shard.impacts.iter().zip(r.clone()) {
                assert_eq!(imp.id.index, index);
                assert_eq!(imp.id.ensemble_id(), ens.id);
            }
            next = r.end;
        }
        assert_eq!(next, 100);
    }
    let r = plan.find_shard("fcc_v2.5_a45/shard-014").unwrap();
    assert_eq!(plan.shard(r).range(), 98..100);
}

#[test]
fn ensembles_run_beds_then_speeds_then_angles_in_file_order() {
    let plan = load("jobs/paper.toml").plan();
    let ids: Vec<&str> = plan.ensembles.iter().map(|e| e.id.as_str()).collect();
    let mut expected = Vec::new();
    for bed in ["rp", "fcc"] {
        for v in ["10", "25", "40"] {
            for a in ["10", "40", "60", "90"] {
                expected.push(format!("{bed}_v{v}_a{a}"));
            }
        }
    }
    assert_eq!(ids, expected);
    // File order, not sorted order.
    let full = load("tests/jobs/good/full.toml").plan();
    let first: Vec<&str> = full.ensembles[..3].iter().map(|e| e.id.as_str()).collect();
    assert_eq!(first, ["rp_v40_a90", "rp_v40_a10", "rp_v40_a45"]);
    assert_eq!(full.ensembles[3].id, "rp_v2.5_a90");
    assert_eq!(full.ensembles[9].bed_index, 1);
}

#[test]
fn array_tasks_cover_every_shard_exactly_once() {
    for job in ["jobs/paper.toml", "jobs/quick.toml", "jobs/smoke.toml"] {
        let plan = load(job).plan();
        let total = plan.shard_count();
        for count in [1u32, 2, 3, 7, 24, 239, 240, 241, 500] {
            let mut seen = HashSet::new();
            let mut sizes = Vec::new();
            for index in 0..count {
                let mine = plan.for_array_task(index, count).unwrap();
                sizes.push(mine.len());
                for r in mine {
                    assert!(seen.insert(r), "{job}: {r:?} in two tasks of {count}");
                }
            }
            assert_eq!(seen.len(), total, "{job}: {count} tasks miss shards");
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(
                hi - lo <= 1,
                "{job}: unbalanced split over {count}: {sizes:?}"
            );
        }
        assert!(plan.for_array_task(0, 0).is_err());
        assert!(plan.for_array_task(5, 5).is_err());
    }
    // Round-robin: task k of a 24-task paper array gets shards k, k + 24, ..., ten
    // shards from ten different ensembles, so the dear 40 m/s ones are spread out.
    let plan = load("jobs/paper.toml").plan();
    let task0 = plan.for_array_task(0, 24).unwrap();
    let ensembles: HashSet<usize> = task0.iter().map(|r| r.ensemble).collect();
    assert_eq!(task0.len(), 10);
    assert_eq!(ensembles.len(), 10);
}

/// The fingerprint a run directory of `jobs/quick.toml` records: a change of the
/// normalised form that altered it would make existing run directories refuse their
/// own job on resume.
#[test]
fn the_quick_job_keeps_its_fingerprint() {
    assert_eq!(
        load("jobs/quick.toml").fingerprint(),
        "04141b96d96dc27120718237edf31ed6"
    );
}
