//! Reading the logs: the job meta, replay, damaged files and salvage, the threshold
//! re-read, the second landing.

use std::path::Path;

use serde_json::Value;
use splash::log::read_shard;
use splash::meta::{JobMeta, MetaError};
use splash_tools::read::logs::Source;
use splash_tools::report::{observables_of, LoadOptions};

use crate::common::*;

/// The job meta the runner writes reads back typed, with the job's values, in every log.
#[test]
fn the_job_meta_of_a_real_run_reads_typed_with_the_jobs_values() {
    let job_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../jobs/smoke.toml");
    let job = splash::job::Job::load(&job_path).unwrap();
    let files = shards(smoke());
    assert!(!files.is_empty());
    for f in &files {
        for li in read_shard(f).unwrap() {
            let meta = JobMeta::from_log(f, &li.job_meta).unwrap();
            let g = meta.grain(f).unwrap();
            assert_eq!(
                (g.mass, g.radius, g.gravity),
                (job.params.mass, job.params.radius, job.params.gravity)
            );
            assert_eq!(meta.job.name.as_deref(), Some("smoke"));
            assert_eq!(meta.fingerprint, Some(job.fingerprint()));
            assert_eq!(
                meta.splash_version.as_deref(),
                Some(env!("CARGO_PKG_VERSION"))
            );
            assert_eq!(meta.job.params.wall_height, Some(job.params.wall_height));
            let bed = meta.job.bed("rp").unwrap();
            assert_eq!((bed.kind.as_deref(), bed.box_cm), (Some("rp"), Some(10.0)));
            assert_eq!(bed.grains, Some(300));
            assert_eq!(meta.job.speeds_m_s, [25.0]);
            assert_eq!(meta.job.angles_deg, [40.0, 90.0]);
            assert_eq!(meta.job.impacts_per_ensemble, Some(4));
            assert_eq!(meta.job.impact.mode.as_deref(), Some("accelerated"));
            assert_eq!(meta.job.impact.max_time_s, Some(0.005));
            assert_eq!((&meta.setting, &meta.model), (&None, &None));
            assert!(meta.job.setting.is_empty());
            assert_eq!(
                meta.acceleration,
                Some(serde_json::to_value(job.impact.shortcuts()).unwrap())
            );
            let c = splash_tools::read::job::container(&meta.job, "rp").unwrap();
            assert_eq!((c.side, c.wall_height), (0.1, job.params.wall_height));
        }
    }
    // Without `job.params.mass` the tools refuse the log, naming it and the field.
    let li = &read_shard(&files[0]).unwrap()[0];
    let mut v = li.job_meta.clone();
    v["job"]["params"].as_object_mut().unwrap().remove("mass");
    let e = JobMeta::from_log(&files[0], &v)
        .unwrap()
        .grain(&files[0])
        .unwrap_err();
    assert!(
        matches!(
            e,
            MetaError::Missing {
                field: "job.params.mass",
                ..
            }
        ),
        "{e:?}"
    );
    let text = e.to_string();
    assert!(text.contains(files[0].to_str().unwrap()) && text.contains("job.params.mass"));
    // Keys it does not model (a newer splash's) are read past.
    v = li.job_meta.clone();
    v["a_newer_key"] = serde_json::json!({"x": 1});
    v["job"]["params"]["a_newer_param"] = serde_json::json!(2.0);
    let meta = JobMeta::from_log(&files[0], &v).unwrap();
    assert_eq!(meta.grain(&files[0]).unwrap().mass, job.params.mass);
}

#[test]
fn replay_lists_and_dumps_what_the_runner_logged() {
    let files = shards(smoke());
    assert_eq!(files.len(), 4, "{files:?}");
    let f = files[0].to_str().unwrap();
    let logged = read_shard(&files[0]).unwrap();
    let (code, out, err) = run(&["replay", f]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains(&format!("{} impacts", logged.len())), "{out}");
    for li in &logged {
        let st = &li.record.setup;
        assert!(out.contains(&format!("impact {} (slot", st.impact_index)));
        for e in &li.record.ejections {
            assert!(out.contains(&format!("{:>7}", e.grain)));
        }
    }
    assert!(err.contains("impacts/s") && err.contains("MB/s"), "{err}");
    // One impact as JSON: same crossings as the log, groups from timing_groups, shares
    // summing to one.
    // The shard's impact with the most ejecta, so that the groups' shares exist.
    let rec = &logged
        .iter()
        .max_by_key(|li| li.record.ejections.len())
        .unwrap()
        .record;
    assert!(!rec.ejections.is_empty());
    let k = rec.setup.impact_index;
    let (code, out, _) = run(&["replay", f, "--impact", &k.to_string(), "--json"]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    let ejecta = v["analysis"]["ejecta"].as_array().unwrap();
    assert_eq!(ejecta.len(), rec.ejections.len());
    let groups = splash::impact::timing_groups(rec);
    for ((e, c), g) in ejecta.iter().zip(&rec.ejections).zip(&groups) {
        assert_eq!(e["grain"].as_u64(), Some(u64::from(c.grain)));
        assert_eq!(e["time_s"].as_f64(), Some(c.time));
        assert_eq!(e["group"].as_u64(), Some(*g as u64 + 1));
    }
    let sum: f64 = (0..3)
        .filter_map(|i| v["analysis"]["groups"][i]["energy_share"].as_f64())
        .sum();
    // Three shares of one sum: only the rounding of their divisions.
    assert!((sum - 1.0).abs() < 1e-12, "{sum}");
    assert_eq!(v["setup"]["seed"].as_u64(), Some(rec.setup.seed));
    // The frames come only with the JSON: --frames alone is refused.
    let (code, _, err) = run(&["replay", f, "--frames"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--json"), "{err}");
    // An impact the file does not hold: bad input, naming the file.
    let (code, _, err) = run(&["replay", f, "--impact", "999"]);
    assert_eq!(code, 2);
    assert!(err.contains(f) && err.contains("no impact 999"), "{err}");
}

#[test]
fn damaged_files_name_the_file_and_offset_and_salvage_reads_what_precedes() {
    let files = shards(smoke());
    let dir = tmp("damaged");
    let bytes = std::fs::read(&files[1]).unwrap();
    let full = read_shard(&files[1]).unwrap().len();
    assert_eq!(full, 2);
    // Truncated inside the second impact: the largest cut that leaves one complete
    // impact (found with the library's salvage, then checked through the command line).
    let cut = dir.join("cut.mcap");
    let len = (1..20)
        .map(|k| bytes.len() * (20 - k) / 20)
        .find(|&l| {
            std::fs::write(&cut, &bytes[..l]).unwrap();
            splash::log::read_shard_salvage(&cut).0.len() == 1
        })
        .expect("some cut leaves exactly one complete impact");
    std::fs::write(&cut, &bytes[..len]).unwrap();
    let c = cut.to_str().unwrap();
    let (code, _, err) = run(&["replay", c]);
    assert_eq!(code, 2);
    assert!(err.contains(c) && err.contains("damaged at byte"), "{err}");
    assert!(err.contains("--salvage"), "{err}");
    let (code, out, err) = run(&["replay", c, "--salvage", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let n = v["impacts"].as_array().unwrap().len();
    assert_eq!(n, 1, "salvaged {n} of {full}");
    assert!(v["damage"].as_str().unwrap().contains("damaged at byte"));
    assert!(err.contains("warning"), "{err}");
    // A flipped byte inside the first chunk: the error gives that chunk's offset.
    let mut bad = bytes.clone();
    let at = bytes.len() / 4;
    bad[at] ^= 0xff;
    let flip = dir.join("flip.mcap");
    std::fs::write(&flip, &bad).unwrap();
    let (code, _, err) = run(&["replay", flip.to_str().unwrap()]);
    assert_eq!(code, 2);
    let offset: u64 = err
        .split("damaged at byte ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("no offset in {err}"));
    assert!(
        offset <= at as u64,
        "offset {offset} after the damage at {at}"
    );
    // The report refuses a damaged log in a file list too, and salvages on request.
    let (code, _, err) = run(&["report", c]);
    assert_eq!(code, 2, "{err}");
    let (code, out, err) = run(&["report", c, "--salvage", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["impacts"].as_u64(), Some(n as u64));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rethreshold_at_the_runners_height_reproduces_the_logged_events() {
    let dir = smoke();
    let src = Source::RunDir(dir.to_path_buf());
    // 2r = 0.01 m: the runner's own threshold.
    let (loaded, _) = observables_of(
        &src,
        &LoadOptions {
            z_th_above_surface: Some(0.01),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    let c = loaded.check.as_ref().unwrap();
    assert_eq!(c.impacts, 8);
    assert!(c.logged > 0);
    // Same grains.
    assert!(c.missed.is_empty(), "missed {:?}", c.missed);
    assert!(c.extra.is_empty(), "extra {:?}", c.extra);
    assert_eq!(c.matched, c.logged);
    // Within the reported error, and to rounding in free flight.
    assert_eq!(c.outside_estimate, 0, "{c:?}");
    assert!(c.free_flight > 0);
    // Rounding: the runner solves its crossing in f64 from the step's state, the tool
    // from the samples; both exact for a parabola, so they agree to ~1e-13 s and
    // ~1e-10 m/s at most (measured: 1e-14 s, 2e-12 m/s).
    assert!(c.free_flight_max_time_diff_s < 1e-12, "{c:?}");
    assert!(c.free_flight_max_velocity_diff_m_s < 1e-9, "{c:?}");
    assert_eq!(c.rebounds_matched, c.rebounds_logged);
    // Higher threshold (1.5 d): a grain that rises through 1.5 d has risen through 1 d,
    // so per impact the grains ejected at 1.5 d are among those ejected at 1 d.
    let (high, _) = observables_of(
        &src,
        &LoadOptions {
            z_th_above_surface: Some(0.015),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    let ids = |l: &splash_tools::report::Loaded| {
        let mut m = std::collections::HashMap::new();
        for e in &l.ensembles {
            for a in &e.impacts {
                let g: std::collections::HashSet<u32> = a.ejecta.iter().map(|x| x.grain).collect();
                m.insert((a.angle_deg.to_bits(), a.impact_index), g);
            }
        }
        m
    };
    let (lo, hi) = (ids(&loaded), ids(&high));
    let mut fewer = false;
    for (k, g) in &hi {
        assert!(
            g.is_subset(&lo[k]),
            "impact {k:?}: {g:?} not within {:?}",
            lo[k]
        );
        fewer |= g.len() < lo[k].len();
    }
    assert!(fewer, "a higher threshold ejects fewer grains somewhere");
    assert!((high.threshold_height_m - 0.015).abs() < 1e-15);
    // Below the capture height (0.5 cm): grains there are not logged; refused.
    let (code, _, err) = run(&[
        "report",
        dir.to_str().unwrap(),
        "--z-th-above-surface",
        "0.002",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("capture height") && err.contains(dir.to_str().unwrap()),
        "{err}"
    );
}

/// A vertical 10 m/s impact on a 10 cm box, run until its bed settles (the 1 s cap is
/// not reached): the incident grain rebounds about 17 cm high and lands again, here and
/// there splashing a grain. Two impacts of seed 7 land twice and one later ejection
/// follows a landing.
const LANDING_JOB: &str = r#"
name = "land"
seed = 7
impacts_per_ensemble = 2
shard_size = 2
sample_interval_s = 5e-4
capture_height_above_surface_m = 0.005
speeds_m_s = [10.0]
angles_deg = [90.0]
[[bed]]
name = "rp"
kind = "rp"
grains = 300
box_cm = 10.0
[impact]
max_time_s = 1.0
"#;

#[test]
fn the_second_landing_is_where_the_logged_flight_comes_down_and_first_splashes_end_there() {
    let dir = tmp("landing");
    let job_path = dir.join("land.toml");
    std::fs::write(&job_path, LANDING_JOB).unwrap();
    let job = splash::job::Job::load(&job_path).unwrap();
    let run_dir = dir.join("run");
    let done = splash::runner::run(&job, &splash::runner::RunOptions::new(&run_dir)).unwrap();
    assert!(done.failures.is_empty() && done.interrupted.is_none());

    let (mut landed, mut after, mut ejected) = (0, 0, 0);
    for f in shards(&run_dir) {
        for li in read_shard(&f).unwrap() {
            let p = physics_of(&f, &li);
            let a = splash_tools::analyse::impact::analyze_logged(&li.record, &li.frames, &p);
            ejected += a.ejecta.len();
            let Some(t) = a.incident_lands_again_s else {
                continue;
            };
            landed += 1;
            // The incident grain's own samples show the landing, after its rebound:
            // either it falls through z_th (at or above it at the last frame up to t,
            // below at the next), or at the frame at t it is less than a radius above
            // z_th and by the next one kicked upwards (v_z up beyond gravity's change).
            let s = &li.record.setup;
            let state = |f: &splash::impact::record::TrajectoryFrame| {
                let k = f.grains.iter().position(|&g| g == s.incident_grain)?;
                Some((f.time, f.positions[k][2], f.velocities[k][2]))
            };
            let (ta, za, va) = li
                .frames
                .iter()
                .rev()
                .find(|f| f.time <= t)
                .and_then(state)
                .unwrap();
            let (tb, zb, vb) = li
                .frames
                .iter()
                .find(|f| f.time > t)
                .and_then(state)
                .unwrap();
            let fell = za >= s.z_th && zb < s.z_th;
            let kicked =
                ta == t && za < s.z_th + p.radius_m && vb - va + p.gravity_m_s2 * (tb - ta) > 0.01;
            assert!(fell || kicked, "{t}: z {za} -> {zb}, v_z {va} -> {vb}");
            assert!(t > li.record.rebound.unwrap().time);
            after += a.ejecta.iter().filter(|e| e.time_s > t).count();
        }
    }
    assert_eq!((landed, after), (2, 1));

    // --first-splash-only leaves out exactly those, in the report and its counts.
    let run_dir = run_dir.to_str().unwrap();
    let (code, text, err) = run(&["report", run_dir, "--json", "--first-splash-only"]);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["first_splash_only"]["ejecta_left_out"], after);
    assert_eq!(doc["ensembles"][0]["ejected_total"], ejected - after);
    assert_eq!(doc["ensembles"][0]["late"]["after_incident_lands"], 0);
    let (_, text, _) = run(&["report", run_dir, "--json"]);
    let all: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(all["first_splash_only"], Value::Null);
    assert_eq!(all["ensembles"][0]["late"]["incident_lands_again"], landed);
    assert_eq!(all["ensembles"][0]["late"]["after_incident_lands"], after);
}
