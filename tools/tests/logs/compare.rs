//! Pairing the impacts of two runs.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use splash::log::read_shard;

use crate::common::*;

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
        let rows = e["rows"].as_array().unwrap();
        let differences: Vec<_> = rows
            .iter()
            .filter(|r| r["difference"].is_object())
            .collect();
        assert!(!differences.is_empty(), "{e}");
        for r in differences {
            assert_eq!(r["difference"]["value"], 0.0, "{r}");
            assert!(
                r["difference"]["stderr"].as_f64().is_none_or(|s| s == 0.0),
                "{r}"
            );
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
