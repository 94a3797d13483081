//! The report: its numbers against an independent reading, other thresholds, a partial
//! run, jobs the paper did not run, a claims file.

use std::path::Path;
use std::process::Command;

use serde_json::Value;
use splash::log::read_shard;
use splash_tools::read::logs::Source;
use splash_tools::report::{observables_of, LoadOptions};

use crate::common::*;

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
    let mut with_ejecta = 0;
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
        // Both ensembles rebound (the e_R fit below is made from their two angles).
        assert!(!er.is_empty(), "{id} has no rebound");
        assert!(
            (e["e_r_mean"].as_f64().unwrap() - mean(&er)).abs() < 1e-12,
            "{id}"
        );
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
            // Three shares of one sum: only the rounding of their divisions.
            assert!((shares - 1.0).abs() < 1e-12, "{id}: {shares}");
            with_ejecta += 1;
        }
    }
    assert!(with_ejecta > 0, "no ensemble of the smoke run has ejecta");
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

/// A run with a shard not yet written says so at the top of its report and of its
/// summary, in every figure's title and in the JSON: 6 of the smoke job's 8 impacts
/// (4 shards of 2).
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
    // The summary a reader sees first (results/README.md) says so under its heading.
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    let first = summary
        .lines()
        .filter(|l| !l.is_empty())
        .nth(1)
        .unwrap_or("");
    assert!(
        first.starts_with(&format!("**This summary is {label}.**")),
        "{summary}"
    );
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
    // The related run given by its own report's report.json measures each claim as
    // its logs do: the same values, the file named as the source.
    let other_out = work.join("other-report");
    let (code, _, err) = run(&[
        "report",
        other.to_str().unwrap(),
        "--out",
        other_out.to_str().unwrap(),
        "--claims",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let published = other_out.join("report.json");
    let again = work.join("report-published");
    let (code, _, err) = run(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--claims",
        file.to_str().unwrap(),
        "--related",
        published.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let doc_again: Value =
        serde_json::from_str(&std::fs::read_to_string(again.join("report.json")).unwrap()).unwrap();
    let from_logs = related_measures(&doc);
    let from_report = related_measures(&doc_again);
    assert!(
        from_logs.iter().any(|(id, _, _)| id == "smoke-peak"),
        "{from_logs:?}"
    );
    assert_eq!(from_logs.len(), from_report.len(), "{from_report:?}");
    for (l, r) in from_logs.iter().zip(&from_report) {
        assert_eq!((&l.0, &l.2), (&r.0, &r.2));
        assert!(l.1.starts_with(other.to_str().unwrap()), "{l:?}");
        assert!(
            r.1.starts_with(&format!(
                "{} (the report of {}",
                published.display(),
                other.display()
            )),
            "{r:?}"
        );
    }
    let (code, _, err) = run(&[
        "report",
        dir.to_str().unwrap(),
        "--related",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(file.to_str().unwrap()) && err.contains("not a report.json"),
        "{err}"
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

/// The related-run cause of each of a report's differences (one related run): claim,
/// source, and what was measured on which bed.
fn related_measures(doc: &Value) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    for d in doc["differences"].as_array().expect("differences") {
        for c in d["causes"].as_array().expect("causes") {
            if !c["text"]
                .as_str()
                .unwrap()
                .starts_with("The bed: the same claim")
            {
                continue;
            }
            // One related run: the text is its one measurement.
            let how = c["evidence"]["how"].as_str().expect("measured, with how");
            let (source, rest) = how.split_once(", bed `").expect("a bed");
            out.push((
                d["claim"].as_str().unwrap().to_string(),
                source.to_string(),
                rest.to_string(),
            ));
        }
    }
    out
}
