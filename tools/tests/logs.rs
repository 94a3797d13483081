//! splash-tools against real logs: the runner's smoke job (jobs/smoke.toml, 8 impacts in
//! 4 shards, a few seconds) run once per test binary through the splash library.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;
use splash::log::read_shard;
use splash::meta::{JobMeta, MetaError};
use splash_tools::read::job::Physics;
use splash_tools::read::logs::Source;
use splash_tools::report::{observables_of, LoadOptions};

const TOOLS: &str = env!("CARGO_BIN_EXE_splash-tools");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("splash-tools-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The smoke run directory, made once.
fn smoke() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let job_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../jobs/smoke.toml");
        let job = splash::job::Job::load(&job_path).expect("jobs/smoke.toml loads");
        let dir = tmp("smoke");
        let mut opts = splash::runner::RunOptions::new(&dir);
        opts.threads = 2;
        let report = splash::runner::run(&job, &opts).expect("the smoke job runs");
        assert!(report.failures.is_empty() && report.interrupted.is_none());
        dir
    })
}

fn shards(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_dir() && e.file_name() != "beds")
        .flat_map(|e| {
            std::fs::read_dir(e.path())
                .unwrap()
                .flatten()
                .map(|f| f.path())
        })
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    v.sort();
    v
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(TOOLS)
        .args(args)
        .output()
        .expect("splash-tools runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The grain of the log `path`'s impact `li`, from its typed job meta.
fn physics_of(path: &Path, li: &splash::log::LoggedImpact) -> Physics {
    Physics::of_log(path, &splash_tools::read::job::job_meta(path, li).unwrap()).unwrap()
}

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
    let k = logged[1].record.setup.impact_index;
    let (code, out, _) = run(&["replay", f, "--impact", &k.to_string(), "--json"]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    let rec = &logged[1].record;
    let ejecta = v["analysis"]["ejecta"].as_array().unwrap();
    assert_eq!(ejecta.len(), rec.ejections.len());
    let groups = splash::impact::timing_groups(rec);
    for ((e, c), g) in ejecta.iter().zip(&rec.ejections).zip(&groups) {
        assert_eq!(e["grain"].as_u64(), Some(u64::from(c.grain)));
        assert_eq!(e["time_s"].as_f64(), Some(c.time));
        assert_eq!(e["group"].as_u64(), Some(*g as u64 + 1));
    }
    if !rec.ejections.is_empty() {
        let sum: f64 = (0..3)
            .filter_map(|i| v["analysis"]["groups"][i]["energy_share"].as_f64())
            .sum();
        assert!((sum - 1.0).abs() < 1e-12);
    }
    assert_eq!(v["setup"]["seed"].as_u64(), Some(rec.setup.seed));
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
fn report_json_matches_an_independent_reading_of_the_logs() {
    let dir = smoke();
    let (code, out, err) = run(&["report", dir.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let ens = v["ensembles"].as_array().unwrap();
    assert_eq!(ens.len(), 2);
    assert_eq!(v["impacts"].as_u64(), Some(8));
    // Recompute mean n and mean e_R per ensemble straight from the records.
    for e in ens {
        let id = e["id"].as_str().unwrap();
        let angle = e["angle_deg"].as_f64().unwrap();
        let mut n = Vec::new();
        let mut er = Vec::new();
        for f in shards(dir) {
            for li in read_shard(&f).unwrap() {
                let s = &li.record.setup;
                if s.angle_deg == angle {
                    n.push(li.record.ejections.len() as f64);
                    if let Some(r) = li.record.rebound {
                        let v = r.velocity;
                        er.push((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / s.speed);
                    }
                }
            }
        }
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        // Sums of a few values in another order: equal to ~1e-15.
        assert!(
            (e["n_mean"].as_f64().unwrap() - mean(&n)).abs() < 1e-12,
            "{id}"
        );
        if !er.is_empty() {
            assert!(
                (e["e_r_mean"].as_f64().unwrap() - mean(&er)).abs() < 1e-12,
                "{id}"
            );
        }
        assert_eq!(e["trapped"].as_u64(), Some((n.len() - er.len()) as u64));
        for key in [
            "theta_e_mean_deg",
            "g1_energy_share",
            "g2_energy_share",
            "g3_energy_share",
        ] {
            assert!(e.get(key).is_some(), "{id} lacks {key}");
        }
        let shares: f64 = ["g1_energy_share", "g2_energy_share", "g3_energy_share"]
            .iter()
            .filter_map(|k| e[k].as_f64())
            .sum();
        if e["ejected_total"].as_u64().unwrap() > 0 {
            assert!((shares - 1.0).abs() < 1e-12);
        }
    }
    // Fits report their uncertainty or why they were not made: the smoke job has one
    // speed, so the ejection law cannot be fitted; two angles give the e_R fit.
    let bed = &v["beds"][0];
    assert!(bed["ejection_number"]["not_fitted"]
        .as_str()
        .unwrap()
        .contains("speeds"));
    let r = &bed["restitution_by_speed"][0];
    assert!(r["a"]["value"].is_f64() && r["b"]["stderr"].is_f64(), "{r}");
    // The smoke bed (300 grains, 10 cm box) is not the paper's: every claim of the
    // claims file is listed, none comparable, each with its reason.
    let claims = v["claims"].as_array().unwrap();
    assert!(claims.len() >= 30, "{}", claims.len());
    for c in claims {
        assert_eq!(c["outcome"]["status"], "not_comparable", "{c}");
    }
    assert!(claims[0]["outcome"]["reason"]
        .as_str()
        .unwrap()
        .contains("10 cm box; the paper's is 35 cm"));
    let (code, md, _) = run(&["report", dir.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(
        md.contains("None of the paper's") && !md.contains("## Against the paper"),
        "{md}"
    );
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

/// The report's law at other thresholds: a row per height, each the fits a report
/// re-read at that height gives (the same computation, so the same bits).
#[test]
fn report_gives_the_law_at_other_thresholds_as_reports_there_do() {
    let dir = smoke();
    let (code, out, err) = run(&["report", dir.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    let rows = doc["thresholds"].as_array().unwrap();
    let heights: Vec<f64> = rows
        .iter()
        .map(|r| r["height_above_surface_m"].as_f64().unwrap())
        .collect();
    // The logged height is z_th - surface, 2r to the rounding of that subtraction.
    assert!((heights[0] - 0.01).abs() < 1e-15, "{heights:?}");
    assert_eq!(heights[1..], [0.015, 0.02]);
    assert_eq!(rows[0]["energy_ratio"], doc["beds"][0]["energy_ratio"]);
    let src = Source::RunDir(dir.to_path_buf());
    for (row, h) in rows[1..].iter().zip([0.015, 0.02]) {
        let at = LoadOptions {
            z_th_above_surface: Some(h),
            ..LoadOptions::default()
        };
        let (_, o) = observables_of(&src, &at).unwrap();
        let there = serde_json::to_value(&o.beds[0]).unwrap();
        assert_eq!(row["energy_ratio"], there["energy_ratio"], "at {h} m");
        assert_eq!(row["ejection_number"], there["ejection_number"], "at {h} m");
    }
    // Heights differ, so do the fits: a row copied from another height would not.
    assert_ne!(rows[0]["energy_ratio"], rows[2]["energy_ratio"]);
    // A report re-read at a height of its own leaves the table to the report at the
    // logged height.
    let (code, out, err) = run(&[
        "report",
        dir.to_str().unwrap(),
        "--json",
        "--z-th-above-surface",
        "0.015",
    ]);
    assert_eq!(code, 0, "{err}");
    let doc: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(doc["thresholds"].as_array().unwrap().len(), 0);
}

/// `splash-tools COMMAND RUN_DIR --out OUT`, which must succeed.
fn run_into(command: &str, run_dir: &Path, out: &Path) {
    let (code, _, err) = run(&[
        command,
        run_dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
}

/// `splash-tools report RUN_DIR --out OUT`, which must succeed.
fn report_into(run_dir: &Path, out: &Path) {
    run_into("report", run_dir, out);
}

/// The files of figure `n` under `out` ending in `ext` (`figNN_*.ext`).
fn figure_files(out: &Path, n: u32, ext: &str) -> Vec<PathBuf> {
    std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            name.starts_with(&format!("fig{n:02}_")) && name.ends_with(ext)
        })
        .collect()
}

#[test]
fn report_draws_the_figures_and_splash_function_writes_its_schema() {
    let dir = smoke();
    let out = tmp("figures");
    report_into(dir, &out);
    for n in 2..=11 {
        let pngs = figure_files(&out, n, ".png");
        assert_eq!(pngs.len(), 1, "figure {n}");
        let png = std::fs::read(&pngs[0]).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(pngs[0].with_extension("svg")).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains(&format!("Fig. {n}")),
            "figure {n}"
        );
    }
    assert!(out.join("report.md").exists() && out.join("report.json").exists());
    // The distribution tests and the ejection directions, in both documents.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for section in [
        "## G1's V_z tail",
        "## The Gaussian and log-normal forms",
        "## Horizontal ejection directions",
    ] {
        assert!(md.contains(section), "{section}");
    }
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let dist = &doc["distributions"];
    assert!(dist["tests"]["g1_vz_tail"].is_array() && dist["directions"].is_array());
    // A complete run is not labelled partial.
    assert!(!std::fs::read_to_string(out.join("report.md"))
        .unwrap()
        .contains("partial ("));
    let sf = out.join("splash.json");
    let (code, _, err) = run(&[
        "splash-function",
        dir.to_str().unwrap(),
        "--out",
        sf.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sf).unwrap()).unwrap();
    assert_eq!(v["format"], "splash.splash_function");
    assert_eq!(v["version"], 1);
    assert_eq!(v["first_splash_only"], false);
    let bed = &v["beds"][0];
    assert_eq!(bed["kind"], "rp");
    assert!(bed["restitution"]["by_speed"][0]["a"]["value"].is_f64());
    assert!(bed["ejection_velocity"]["vz"]["law"] == "lognormal");
    assert!(
        bed["ejection_angle"]["density_per_deg"]
            .as_array()
            .unwrap()
            .len()
            == 18
    );
    assert_eq!(bed["ensembles"].as_array().unwrap().len(), 2);
    // A missing run directory is bad input.
    let (code, _, err) = run(&["report", "/nonexistent/run"]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/run"), "{err}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// The header and rows of a `.csv.zst` table, fields split at commas (the export quotes
/// nothing: no value holds a comma).
fn csv_table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let bytes = zstd::decode_all(std::fs::File::open(path).unwrap()).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>());
    let header = lines.next().unwrap();
    let rows: Vec<Vec<String>> = lines.collect();
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{}: {r:?}", path.display());
    }
    (header, rows)
}

/// The value of column `name` in `row`.
fn cell<'a>(header: &[String], row: &'a [String], name: &str) -> &'a str {
    &row[header.iter().position(|h| h == name).unwrap()]
}

#[test]
fn export_writes_a_row_per_impact_and_per_ejected_grain_from_the_logs() {
    use splash_tools::export::tables::{EJECTION_COLUMNS, IMPACT_COLUMNS};
    let dir = smoke();
    let out = tmp("export");
    run_into("export", dir, &out);
    let (eh, ejections) = csv_table(&out.join("ejections.csv.zst"));
    let (ih, impacts) = csv_table(&out.join("impacts.csv.zst"));
    assert_eq!(eh, EJECTION_COLUMNS);
    assert_eq!(ih, IMPACT_COLUMNS);

    // As many rows as `replay --json` lists impacts and ejected grains.
    let (mut n_impacts, mut n_ejected) = (0, 0);
    for f in shards(dir) {
        let (code, text, err) = run(&["replay", f.to_str().unwrap(), "--json"]);
        assert_eq!(code, 0, "{err}");
        let doc: Value = serde_json::from_str(&text).unwrap();
        for imp in doc["impacts"].as_array().unwrap() {
            n_impacts += 1;
            n_ejected += imp["analysis"]["ejecta"].as_array().unwrap().len();
        }
    }
    assert_eq!((impacts.len(), ejections.len()), (n_impacts, n_ejected));
    assert!(n_ejected > 0);

    // One impact's rows against its record: floats read back bit for bit.
    let logged = read_shard(&shards(dir)[0]).unwrap();
    let li = logged
        .iter()
        .find(|l| !l.record.ejections.is_empty())
        .unwrap();
    let (r, s) = (&li.record, &li.record.setup);
    let ensemble = splash::job::ensemble_id(&s.bed, s.speed, s.angle_deg);
    let index = s.impact_index.to_string();
    let row = impacts
        .iter()
        .find(|row| {
            cell(&ih, row, "ensemble") == ensemble && cell(&ih, row, "impact_index") == index
        })
        .unwrap();
    let f = |name: &str| cell(&ih, row, name).parse::<f64>().unwrap();
    assert_eq!(cell(&ih, row, "seed"), s.seed.to_string());
    assert_eq!(f("collision_x_m"), s.collision_point[0]);
    assert_eq!(f("start_vz_m_s"), s.start_velocity[2]);
    assert_eq!(f("z_th_m"), s.z_th);
    assert_eq!(f("end_time_s"), r.end_time);
    assert_eq!(cell(&ih, row, "steps"), r.steps.to_string());
    assert_eq!(cell(&ih, row, "n_ejected"), r.ejections.len().to_string());
    let physics = physics_of(&shards(dir)[0], li);
    let analysis = splash_tools::analyse::impact::analyze_logged(r, &li.frames, &physics);
    // The second landing, from the trajectories; empty where the grain did not land.
    let lands = analysis.incident_lands_again_s.map(|t| t.to_string());
    assert_eq!(
        cell(&ih, row, "incident_lands_again_s"),
        lands.as_deref().unwrap_or("")
    );
    match r.rebound {
        Some(c) => {
            assert_eq!(cell(&ih, row, "outcome"), "rebound");
            assert_eq!(f("rebound_vx_m_s"), c.velocity[0]);
            assert_eq!(f("e_r"), analysis.e_r.unwrap());
        }
        None => assert_eq!(cell(&ih, row, "outcome"), "trapped"),
    }
    assert_eq!(f("e_e_exact_j"), analysis.energy_exact_j);
    // The costs come from the shard's checkpoint (one process ran every impact). A
    // thread cannot use more CPU than the wall time; its clock runs on past the wall
    // clock only while the finished impact's frames are gathered (0.5 s is far more).
    let (wall, cpu) = (f("wall_s"), f("cpu_s"));
    assert!(cpu > 0.0 && cpu <= wall + 0.5, "cpu {cpu} wall {wall}");
    let first = &r.ejections[0];
    let erow = ejections
        .iter()
        .find(|row| {
            cell(&eh, row, "ensemble") == ensemble
                && cell(&eh, row, "impact_index") == index
                && cell(&eh, row, "grain") == first.grain.to_string()
        })
        .unwrap();
    let g = |name: &str| cell(&eh, erow, name).parse::<f64>().unwrap();
    assert_eq!(g("time_s"), first.time);
    assert_eq!([g("x_m"), g("y_m"), g("z_m")], first.position);
    assert_eq!([g("vx_m_s"), g("vy_m_s"), g("vz_m_s")], first.velocity);
    assert_eq!(g("theta_e_deg"), analysis.ejecta[0].theta_e_deg);
    let group = format!("G{}", analysis.ejecta[0].group);
    assert_eq!(cell(&eh, erow, "group"), group);

    // The same logs give the same bytes.
    let again = tmp("export-again");
    run_into("export", dir, &again);
    for name in ["ejections.csv.zst", "impacts.csv.zst"] {
        assert_eq!(
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(again.join(name)).unwrap(),
            "{name} differs between two exports"
        );
    }
}

/// The impact of the smoke run with the most ejected grains, and its shard.
fn busiest_impact() -> (PathBuf, splash::log::LoggedImpact) {
    shards(smoke())
        .into_iter()
        .flat_map(|f| {
            read_shard(&f)
                .unwrap()
                .into_iter()
                .map(move |li| (f.clone(), li))
        })
        .max_by_key(|(_, li)| li.record.ejections.len())
        .unwrap()
}

fn bits_of(v: &Value) -> Vec<u64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect()
}

fn python_has(module: &str) -> bool {
    Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// export-vtk of the busiest impact into `tmp(name)`: the impact, the folder and its
/// `.pvd` collection, checked to hold a data set per logged frame and the container.
fn export_vtk(
    name: &str,
) -> (
    splash::log::LoggedImpact,
    std::path::PathBuf,
    std::path::PathBuf,
) {
    let (file, li) = busiest_impact();
    let out = tmp(name);
    let k = li.record.setup.impact_index.to_string();
    let args = ["export-vtk", file.to_str().unwrap(), "--impact", &k];
    let (code, _, err) = run(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{err}");
    let stem = splash_tools::export::vtk::stem(&li.record);
    let pvd = out.join(format!("{stem}.pvd"));
    let text = std::fs::read_to_string(&pvd).unwrap();
    assert_eq!(text.matches("<DataSet ").count(), li.frames.len());
    assert!(out.join(format!("{stem}_container.vtp")).exists());
    // An impact the file does not hold: bad input, naming the file.
    let (code, _, err) = run(&[&args[..2], &["--impact", "999", "--out", "/tmp"]].concat());
    assert_eq!(code, 2);
    assert!(err.contains("no impact 999"), "{err}");
    (li, out, pvd)
}

/// export-vtk writes a data set per logged frame and the container; a missing impact
/// is bad input.
#[test]
fn export_vtk_writes_a_data_set_per_frame() {
    let (_, out, _) = export_vtk("vtk");
    std::fs::remove_dir_all(&out).unwrap();
}

/// export-vtk, read back by VTK's own XML reader (Python `vtk`): every frame of the log,
/// each grain's position, velocity, speed, radius, group and id bit for bit, and the
/// container's 12 edges.
#[test]
#[ignore = "needs Python's vtk (pip install vtk); .ci/run runs it"]
fn export_vtk_is_read_back_by_vtk_as_the_log_holds_it() {
    assert!(
        python_has("vtk"),
        "python3 with vtk not available (pip install vtk)"
    );
    let (li, out, pvd) = export_vtk("vtk-read");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/read_vtk.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(&pvd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    check_vtk_frames(&li, &doc);
    let box_bits = bits_of(&doc["container"]["positions_bits"]);
    assert_eq!(box_bits.len(), 24);
    assert_eq!(doc["container"]["lines"].as_array().unwrap().len(), 24);
    let side = f64::from_bits(box_bits.iter().copied().fold(0, u64::max));
    assert_eq!(side, 0.35, "the wall height is the largest coordinate");
    std::fs::remove_dir_all(&out).unwrap();
}

/// export-vtk opened by ParaView (`pvpython`): one time step per logged frame, each with
/// the logged grain count.
#[test]
#[ignore = "needs ParaView's pvpython (apt-get install paraview python3-paraview); .ci/run runs it"]
fn export_vtk_is_opened_by_paraview_with_every_frame() {
    let (li, out, pvd) = export_vtk("vtk-paraview");
    let counter = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/pv_count.py");
    let o = Command::new("pvpython")
        .arg(&counter)
        .arg(&pvd)
        .output()
        .expect("pvpython not found (apt-get install paraview python3-paraview)");
    assert!(
        o.status.success(),
        "pvpython failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = String::from_utf8_lossy(&o.stdout);
    let line = text.lines().rev().find(|l| l.starts_with('{')).unwrap();
    let doc: Value = serde_json::from_str(line).unwrap();
    assert_eq!(doc["timesteps"].as_u64(), Some(li.frames.len() as u64));
    let counts: Vec<u64> = doc["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .collect();
    let logged: Vec<u64> = li.frames.iter().map(|f| f.grains.len() as u64).collect();
    assert_eq!(counts, logged, "ParaView's point count per time step");
    std::fs::remove_dir_all(&out).unwrap();
}

/// Every frame the independent reader returned against the logged frame.
fn check_vtk_frames(li: &splash::log::LoggedImpact, doc: &Value) {
    let frames = doc["frames"].as_array().unwrap();
    assert_eq!(frames.len(), li.frames.len());
    let groups = splash::impact::timing_groups(&li.record);
    let incident = li.record.setup.incident_grain;
    let group_of = |g: u32| -> i64 {
        if g == incident {
            return -1;
        }
        li.record
            .ejections
            .iter()
            .zip(&groups)
            .find(|(c, _)| c.grain == g)
            .map_or(0, |(_, k)| *k as i64 + 1)
    };
    let mut grouped = 0;
    for (f, v) in li.frames.iter().zip(frames) {
        assert_eq!(v["time_bits"].as_u64(), Some(f.time.to_bits()));
        assert_eq!(v["points"].as_u64(), Some(f.grains.len() as u64));
        assert_eq!(v["verts"].as_u64(), Some(f.grains.len() as u64));
        let flat =
            |xs: &[[f64; 3]]| -> Vec<u64> { xs.iter().flatten().map(|x| x.to_bits()).collect() };
        assert_eq!(bits_of(&v["positions_bits"]), flat(&f.positions));
        let a = &v["arrays"];
        assert_eq!(bits_of(&a["velocity"]), flat(&f.velocities));
        assert_eq!(a["velocity:components"], 3);
        let speeds: Vec<u64> = f
            .velocities
            .iter()
            .map(|w| glam::DVec3::from(*w).length().to_bits())
            .collect();
        assert_eq!(bits_of(&a["speed"]), speeds);
        assert!(bits_of(&a["radius"])
            .iter()
            .all(|r| f64::from_bits(*r) == 0.005));
        let ids: Vec<u32> = a["grain_id"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as u32)
            .collect();
        assert_eq!(ids, f.grains);
        assert_eq!(a["grain_id:type"], "unsigned int");
        let got: Vec<i64> = a["group"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_i64().unwrap())
            .collect();
        let want: Vec<i64> = f.grains.iter().map(|g| group_of(*g)).collect();
        assert_eq!(got, want);
        grouped += got.iter().filter(|g| **g > 0).count();
    }
    assert!(grouped > 0, "some frames hold ejected grains");
}

#[test]
fn picture_draws_one_impact_and_the_report_one_per_ensemble_closest_to_its_mean_n() {
    let (file, li) = busiest_impact();
    let out = tmp("picture");
    let k = li.record.setup.impact_index.to_string();
    for ext in ["png", "svg"] {
        let target = out.join(format!("one.{ext}"));
        let (code, _, err) = run(&[
            "picture",
            file.to_str().unwrap(),
            "--impact",
            &k,
            "--out",
            target.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let bytes = std::fs::read(&target).unwrap();
        if ext == "png" {
            assert_eq!(&bytes[1..4], b"PNG");
            assert!(bytes.len() > 10_000, "png of {} bytes", bytes.len());
        } else {
            let svg = String::from_utf8(bytes).unwrap();
            for text in [
                "side view",
                "top view",
                "height over time",
                "incident grain",
                "z_th",
                "first contact",
                "box walls",
            ] {
                assert!(svg.contains(text), "{text}");
            }
            assert!(svg.contains(&format!("n = {}", li.record.ejections.len())));
        }
    }
    let (code, _, err) = run(&[
        "picture",
        file.to_str().unwrap(),
        "--impact",
        &k,
        "--out",
        "x.jpg",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("x.jpg") && err.contains(".png or .svg"),
        "{err}"
    );

    // The report: per ensemble, the impact whose n is closest to the mean (lowest index
    // on a tie), found here from the logs directly.
    report_into(smoke(), &out);
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let pictures = doc["pictures"].as_array().unwrap();
    assert_eq!(pictures.len(), 2);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for p in pictures {
        let ensemble = p["ensemble"].as_str().unwrap();
        let mut impacts: Vec<(u32, usize)> = shards(smoke())
            .iter()
            .filter(|f| f.to_string_lossy().contains(&format!("/{ensemble}/")))
            .flat_map(|f| read_shard(f).unwrap())
            .map(|li| (li.record.setup.impact_index, li.record.ejections.len()))
            .collect();
        impacts.sort();
        let mean = impacts.iter().map(|x| x.1).sum::<usize>() as f64 / impacts.len() as f64;
        let d = |n: usize| (n as f64 - mean).abs();
        let best = impacts
            .iter()
            .fold(impacts[0], |b, x| if d(x.1) < d(b.1) { *x } else { b });
        assert_eq!(
            p["impact_index"].as_u64(),
            Some(u64::from(best.0)),
            "{ensemble}"
        );
        assert_eq!(p["n_mean"].as_f64(), Some(mean));
        let png = out.join(format!("splash_{ensemble}.png"));
        assert!(png.exists() && png.with_extension("svg").exists());
        assert!(md.contains(&format!("![splash_{ensemble}.png](splash_{ensemble}.png)")));
        assert!(md.contains(&format!(
            "{ensemble}: impact {} of {}",
            best.0,
            impacts.len()
        )));
        assert!(md.contains("closest to the ensemble's mean n"));
    }
    std::fs::remove_dir_all(&out).unwrap();
}

/// A run with a shard not yet written says so at the top of its report, in every
/// figure's title and in the JSON: 6 of the smoke job's 8 impacts (4 shards of 2).
#[test]
fn report_of_a_partial_run_is_labelled_partial_everywhere() {
    let run_dir = tmp("partial-run");
    let copied = Command::new("cp")
        .arg("-a")
        .arg(format!("{}/.", smoke().display()))
        .arg(&run_dir)
        .status()
        .unwrap();
    assert!(copied.success());
    let gone = shards(&run_dir)[0].clone();
    std::fs::remove_file(&gone).unwrap();
    let out = tmp("partial-out");
    report_into(&run_dir, &out);
    let label = "partial: 6 of 8 planned impacts";
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains(&format!("**This report is {label}.**")), "{md}");
    let ensemble = gone
        .parent()
        .unwrap()
        .file_name()
        .unwrap()
        .to_string_lossy();
    let line =
        format!("- Not written yet: 1 shard (2 impacts planned); by ensemble: {ensemble} 1.");
    assert!(md.contains(&line), "{md}");
    for n in 2..=11 {
        let svg = &figure_files(&out, n, ".svg")[0];
        assert!(
            std::fs::read_to_string(svg).unwrap().contains(label),
            "{}",
            svg.display()
        );
    }
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["partial"]["impacts"], 6);
    assert_eq!(json["partial"]["planned"], 8);
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&run_dir).unwrap();
}

/// The smoke job with another job seed: the same ensembles, other impacts.
fn smoke_reseeded() -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../jobs/smoke.toml");
    let text = std::fs::read_to_string(&src).unwrap();
    assert!(text.contains("\nseed = 42\n"));
    let dir = tmp("reseeded");
    let job_path = dir.join("smoke43.toml");
    std::fs::write(&job_path, text.replace("\nseed = 42\n", "\nseed = 43\n")).unwrap();
    let job = splash::job::Job::load(&job_path).unwrap();
    let run_dir = dir.join("run");
    let report = splash::runner::run(&job, &splash::runner::RunOptions::new(&run_dir)).unwrap();
    assert!(report.failures.is_empty() && report.interrupted.is_none());
    run_dir
}

#[test]
fn compare_pairs_the_impacts_of_two_runs_and_refuses_runs_of_other_seeds() {
    let dir = smoke();
    let out = tmp("compare-out");
    let args = ["compare", dir.to_str().unwrap(), dir.to_str().unwrap()];
    let (code, _, err) = run(&[&args[..], &["--json", "--out", out.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{err}");
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(v["unpaired"], 0);
    let ens = v["ensembles"].as_array().unwrap();
    assert_eq!(ens.len(), 2);
    for e in ens {
        assert_eq!(e["pairs"], 4);
        let angle: f64 = e["ensemble"]
            .as_str()
            .unwrap()
            .rsplit("_a")
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let n: Vec<f64> = shards(dir)
            .iter()
            .flat_map(|f| read_shard(f).unwrap())
            .filter(|li| li.record.setup.angle_deg == angle)
            .map(|li| li.record.ejections.len() as f64)
            .collect();
        let row = |name: &str| {
            e["rows"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| r["observable"].as_str().unwrap().starts_with(name))
                .unwrap()
                .clone()
        };
        let n_row = row("n ");
        // A mean of 4 counts summed in another order: equal to ~1e-15.
        let mean = n.iter().sum::<f64>() / n.len() as f64;
        assert!(
            (n_row["a"]["value"].as_f64().unwrap() - mean).abs() < 1e-12,
            "{e}"
        );
        // A run against itself: every difference is zero, with no spread.
        for r in e["rows"].as_array().unwrap() {
            if r["difference"].is_object() {
                assert_eq!(r["difference"]["value"], 0.0, "{r}");
                assert!(
                    r["difference"]["stderr"].as_f64().is_none_or(|s| s == 0.0),
                    "{r}"
                );
            }
        }
    }
    assert!(std::fs::read_to_string(out.join("compare.md"))
        .unwrap()
        .contains("| e_R |"));
    // A shard's 2 impacts missing from B are left out, and counted.
    let part = tmp("compare-part");
    assert!(Command::new("cp")
        .arg("-a")
        .arg(format!("{}/.", dir.display()))
        .arg(&part)
        .status()
        .unwrap()
        .success());
    std::fs::remove_file(&shards(&part)[0]).unwrap();
    let (code, md, err) = run(&["compare", dir.to_str().unwrap(), part.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(
        md.contains("2 impacts have no counterpart") && md.contains("(2 pairs)"),
        "{md}"
    );
    // Other seeds are other impacts: refused as bad input, naming both seeds.
    let other = smoke_reseeded();
    let (code, _, err) = run(&["compare", dir.to_str().unwrap(), other.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("seed") && err.contains("same job seed"),
        "{err}"
    );
    for d in [out, part, other] {
        let _ = std::fs::remove_dir_all(d);
    }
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

/// Runs the job `toml` (written to a file named `name`.toml) in a fresh run directory
/// on one thread.
fn run_job(name: &str, toml: &str) -> PathBuf {
    let dir = tmp(name);
    let job_path = dir.join(format!("{name}.toml"));
    std::fs::write(&job_path, toml).unwrap();
    let job = splash::job::Job::load(&job_path).expect("the test job loads");
    let run_dir = dir.join("run");
    let mut opts = splash::runner::RunOptions::new(&run_dir);
    opts.threads = 1;
    let report = splash::runner::run(&job, &opts).expect("the test job runs");
    assert!(report.failures.is_empty() && report.interrupted.is_none());
    run_dir
}

/// A tiny job's text: 300 grains in a 10 cm box, 2 impacts per ensemble of 20 ms,
/// at `speeds` and `angles`, with `model` appended.
fn tiny_job(name: &str, speeds: &str, angles: &str, model: &str) -> String {
    format!(
        "name = \"{name}\"\nseed = 5\nimpacts_per_ensemble = 2\nshard_size = 2\ncheckpoint_every_s = 10\n\
         sample_interval_s = 5e-4\ncapture_height_above_surface_m = 0.005\nspeeds_m_s = {speeds}\nangles_deg = {angles}\n\
         [[bed]]\nname = \"rp\"\nkind = \"rp\"\ngrains = 300\nseed = 1\nbox_cm = 10.0\n\
         [impact]\nmax_time_s = 0.02\nke_stop_fraction = 1e-3\nmode = \"accelerated\"\n{model}"
    )
}

/// The report of `run_dir` written to a fresh folder: report.md, report.json, summary.md.
fn report_texts(run_dir: &Path, name: &str) -> (String, Value, String) {
    let out = tmp(name);
    report_into(run_dir, &out);
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let doc = serde_json::from_str(&read("report.json")).unwrap();
    (read("report.md"), doc, read("summary.md"))
}

/// No verdict against the paper anywhere in a report.
fn assert_no_verdicts(md: &str, doc: &Value) {
    assert!(
        !md.contains("## Against the paper") && !md.contains("## Where we differ"),
        "{md}"
    );
    assert!(
        !md.contains("| agrees") && !md.contains("differs by"),
        "{md}"
    );
    for c in doc["claims"].as_array().unwrap() {
        assert_eq!(c["outcome"]["status"], "not_comparable", "{c}");
    }
}

/// A frictional job: the report states the frictional model and the bed, compares no
/// claim of the paper (its model is frictionless) and fits the e_R law at its one speed,
/// but not the laws that need two speeds.
#[test]
fn a_frictional_job_is_reported_with_its_set_up_and_no_paper_verdicts() {
    let run_dir = run_job(
        "friction-job",
        &tiny_job(
            "friction-job",
            "[20.0]",
            "[45.0, 80.0]",
            "[model]\nfriction = 0.3\n",
        ),
    );
    let (md, doc, summary) = report_texts(&run_dir, "friction-report");
    let setup = md.find("## Set-up").expect("a set-up section");
    assert!(
        setup < md.find("## Ensembles").unwrap(),
        "the set-up comes first"
    );
    assert!(md.contains("Job: `friction-job`"), "{md}");
    assert!(
        md.contains("frictional: the Hertz normal law") && md.contains("mu = 0.3"),
        "{md}"
    );
    assert!(
        md.contains("Bed `rp` (RP): 300 grains, 10 cm box, poured at random"),
        "{md}"
    );
    assert!(
        md.contains("Incident speeds [20.0] m/s, angles [45.0, 80.0] deg, 2 impacts per ensemble"),
        "{md}"
    );
    assert!(md.contains("Mode `accelerated`, its pins: "), "{md}");
    assert_no_verdicts(&md, &doc);
    let reason = "this run is frictional, mu = 0.3; the paper's model is frictionless";
    assert!(md.contains(reason) && summary.contains(reason), "{summary}");
    assert_eq!(doc["setup"]["model"]["friction"]["friction"], 0.3);
    assert_eq!(doc["setup"]["beds"][0]["grains"], 300);
    assert!(doc["setup"]["beds"][0]["volume_fraction"]
        .as_f64()
        .is_some_and(|v| v > 0.3 && v < 0.8));
    // The laws: e_R at 20 m/s over two angles; n and r need two speeds or ensembles.
    assert!(
        md.contains("| rp | e_R = a - b sin theta_I at V_I = 20 m/s | a = "),
        "{md}"
    );
    assert!(
        md.contains("| rp | ejection-number law | not fitted: needs two speeds |"),
        "{md}"
    );
    assert!(md.contains("| rp | E_E = r E_b | r = "), "{md}");
}

/// A job at speeds and angles of its own (12 and 18 m/s, 50 and 75 deg): the report
/// fits all three laws to them and compares nothing (its bed is not the paper's).
#[test]
fn a_job_at_other_speeds_and_angles_gets_its_own_fits_and_no_paper_verdicts() {
    let run_dir = run_job(
        "other-job",
        &tiny_job("other-job", "[12.0, 18.0]", "[50.0, 75.0]", ""),
    );
    let (md, doc, summary) = report_texts(&run_dir, "other-report");
    assert!(
        md.contains(
            "the paper's frictionless law: Hertz repulsion (Eq. 2) with Tsuji damping (Eq. 4)"
        ),
        "{md}"
    );
    assert!(
        md.contains("Incident speeds [12.0, 18.0] m/s, angles [50.0, 75.0] deg"),
        "{md}"
    );
    assert_no_verdicts(&md, &doc);
    assert!(
        summary.contains("No claim of the paper is comparable"),
        "{summary}"
    );
    assert!(
        summary.contains("10 cm box; the paper's is 35 cm"),
        "{summary}"
    );
    for v in ["12", "18"] {
        assert!(
            md.contains(&format!("e_R = a - b sin theta_I at V_I = {v} m/s | a = ")),
            "{md}"
        );
    }
    let bed = &doc["beds"][0];
    assert!(bed["ejection_number"]["n0"]["value"].is_f64(), "{bed}");
    assert_eq!(bed["ejection_number"]["speeds"], 2);
    assert!(bed["energy_ratio"]["r"]["value"].is_f64(), "{bed}");
    // The splash function carries the same set-up block.
    let sf = run_dir.parent().unwrap().join("splash.json");
    let (code, _, err) = run(&[
        "splash-function",
        run_dir.to_str().unwrap(),
        "--out",
        sf.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&sf).unwrap()).unwrap();
    assert_eq!(v["setup"], doc["setup"]);
}

/// A claims file for the smoke job's set-up (300 grains in a 10 cm box, 25 m/s at 40
/// and 90 deg): `--claims` evaluates it like the paper's.
const SMOKE_CLAIMS: &str = r#"
[paper]
mass_kg = 1e-4
radius_m = 0.005
gravity_m_s2 = 10.0
k_n = 1e9
restitution = 0.9
box_cm = 10.0
[[paper.bed]]
kind = "rp"
where = "test"
says = "300 grains"
grains = [300]
[[paper.bed]]
kind = "fcc"
where = "test"
says = "24 layers"
layers = [24]
[[claim]]
id = "smoke-restitution-a"
where = "Sect. 3.1"
says = "A ≈ 0.86"
observable = "restitution_a"
beds = ["rp"]
speeds_m_s = [25.0]
angles_deg = [40.0, 90.0]
kind = "value"
value = 0.86
precision = 0.005
precision_why = "two significant figures"
[[claim]]
id = "smoke-energy-ratio"
where = "Sect. 3.5"
says = "r ≈ 0.12"
observable = "energy_ratio"
beds = ["rp"]
speeds_m_s = [25.0]
angles_deg = [40.0, 90.0]
kind = "value"
value = 0.12
precision = 0.005
precision_why = "two significant figures"
[[claim]]
id = "smoke-peak"
where = "Sect. 3.3"
says = "a peak near 10 deg, which no splash has"
observable = "theta_e_peak"
beds = ["rp"]
speeds_m_s = [25.0]
angles_deg = [40.0, 90.0]
kind = "value"
value = 10.0
precision = 0.5
precision_why = "a made-up value"
[[claim]]
id = "smoke-fcc"
where = "Sect. 3.2"
says = "n0 ≈ 18"
observable = "ejection_n0"
beds = ["fcc"]
speeds_m_s = [25.0]
kind = "value"
value = 18.0
precision = 0.5
precision_why = "two significant figures"
"#;

/// `--claims FILE`: the claims of the file are evaluated in their scope with verdicts,
/// bands and readings, and the summary tabulates them; a malformed file is bad input
/// that names the claim and the field.
#[test]
fn report_evaluates_a_claims_file_in_its_scope_and_refuses_a_malformed_one() {
    let dir = smoke();
    let work = tmp("claims");
    let file = work.join("claims.toml");
    std::fs::write(&file, SMOKE_CLAIMS).unwrap();
    let out = work.join("report");
    // The smoke job again with another seed, as the run that measures a cause.
    let smoke_job = Path::new(env!("CARGO_MANIFEST_DIR")).join("../jobs/smoke.toml");
    let text = std::fs::read_to_string(smoke_job).unwrap();
    let other = run_job("related", &text.replace("\nseed = 42\n", "\nseed = 44\n"));
    let (code, _, err) = run(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--claims",
        file.to_str().unwrap(),
        "--related",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Against the paper"), "{md}");
    for id in ["smoke-restitution-a", "smoke-energy-ratio"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {id} |")))
            .expect(id);
        assert!(
            row.contains("agrees") || row.contains("differs by"),
            "{row}"
        );
        // Each value carries the threshold's other readings (3r and 4r).
        assert!(
            row.contains("z_th 1.5 cm above the surface: ")
                && row.contains("z_th 2.0 cm above the surface: "),
            "{row}"
        );
    }
    assert!(
        md.contains("- smoke-fcc (FCC; V_I 25 m/s): this run has no FCC bed."),
        "{md}"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("| claim | where | ours ± stat ± sys | paper | verdict |"),
        "{summary}"
    );
    assert!(
        summary.contains("| smoke-restitution-a | Sect. 3.1 |"),
        "{summary}"
    );
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let a = &doc["claims"][0]["outcome"];
    assert_eq!(a["status"], "evaluated", "{a}");
    assert!(
        a["band"]["systematic"].as_f64().is_some() && a["ours"]["stderr"].as_f64().is_some(),
        "{a}"
    );
    // A claim without its precision: bad input naming the file, the claim and the field.
    let bad = work.join("bad.toml");
    std::fs::write(&bad, SMOKE_CLAIMS.replacen("precision = 0.005\n", "", 1)).unwrap();
    let (code, _, err) = run(&[
        "report",
        dir.to_str().unwrap(),
        "--claims",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(bad.to_str().unwrap())
            && err.contains("claim `smoke-restitution-a`")
            && err.contains("field `precision`"),
        "{err}"
    );
    std::fs::remove_dir_all(&work).unwrap();
}
