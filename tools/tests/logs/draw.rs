//! The figures and the pictures of one splash.

use serde_json::Value;
use splash::log::read_shard;

use crate::common::*;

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
