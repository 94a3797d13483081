//! The tables and the ParaView files.

use std::path::Path;
use std::process::Command;

use serde_json::Value;
use splash::log::read_shard;

use crate::common::*;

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
