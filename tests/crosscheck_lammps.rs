//! The cross-check against LAMMPS (`splash crosscheck`, scripts/crosscheck-lammps.sh):
//! the exported initial state, Splash's traces, the shared metrics, and, where `lmp` is
//! installed, the two codes against each other on a small bed.

use crate::common::temp_dir;
use glam::DVec3;
use splash::bed::{lammps, Bed, BedKind};
use splash::lab::crosscheck::{self, Code, PrepareOptions, Traces};
use splash::model::Params;
use std::fs;
use std::path::Path;
use std::process::Command;

/// Three loose square layers of 7 x 7 grains in an 8 cm box, 0.1 mm apart, at rest: no
/// settling needed for a cross-check (both codes start from the same state).
fn lattice_bed() -> Bed {
    let params = Params {
        box_side: 0.08,
        ..Params::default()
    };
    let (r, gap) = (params.radius, 1e-4);
    let mut positions = Vec::new();
    for k in 0..3 {
        for j in 0..7 {
            for i in 0..7 {
                positions.push(DVec3::new(
                    r + 2.0 * gap + i as f64 * (2.0 * r + 0.001),
                    r + 2.0 * gap + j as f64 * (2.0 * r + 0.001),
                    r + gap + k as f64 * (2.0 * r + gap),
                ));
            }
        }
    }
    let n = positions.len();
    Bed {
        kind: BedKind::Imported,
        params,
        seed: 0,
        positions,
        velocities: vec![DVec3::ZERO; n],
        notes: "test lattice".into(),
        friction: None,
    }
}

fn options(t_end: f64) -> PrepareOptions {
    PrepareOptions {
        speed: 25.0,
        angle_deg: 90.0,
        seed: 3,
        point: Some([0.041, 0.039]),
        dt: 5e-7,
        t_end,
        every: 20,
        undamped: false,
    }
}

#[test]
fn lammps_tsuji_input_gives_splash_alpha() {
    let alpha = Params::default().alpha();
    let e = crosscheck::lammps_tsuji_input(alpha);
    // The peer's README: input 0.8621219 gives alpha = 0.07495.
    assert!((e - 0.8621219).abs() < 1e-6, "{e}");
    let back = crosscheck::lammps_tsuji_alpha(e);
    // The fit's terms cancel to 1/300 of their size: ~1e-14 relative is the floor.
    assert!((back - alpha).abs() < 1e-13 * alpha, "{back} vs {alpha}");
}

/// Copies Splash's traces into a `lammps/` folder in LAMMPS's formats (the above-set as
/// a dump), so `compare` sees two identical codes.
fn mirror_as_lammps(dir: &Path) {
    let (s, l) = (dir.join("splash"), dir.join("lammps"));
    fs::create_dir_all(&l).unwrap();
    for f in ["incident.txt", "probe.txt"] {
        fs::copy(s.join(f), l.join(f)).unwrap();
    }
    let mut dump = String::new();
    for line in fs::read_to_string(s.join("above.txt")).unwrap().lines() {
        if line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let step = it.next().unwrap();
        let ids: Vec<&str> = it.collect();
        dump += &format!(
            "ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff mm\n0 1\n0 1\n0 1\nITEM: ATOMS id\n",
            ids.len()
        );
        for id in ids {
            dump += &format!("{id}\n");
        }
    }
    fs::write(l.join("above.dump"), dump).unwrap();
}

#[test]
fn prepare_exports_the_exact_initial_state_and_run_writes_the_traces() {
    let dir = temp_dir("prepare");
    let bed = lattice_bed();
    let setup = crosscheck::prepare(&bed, "lattice", &options(1e-3), &dir).unwrap();
    assert_eq!(setup.bed_grains, 147);
    assert_eq!(setup.incident_id(), 148);
    assert_eq!(setup.collision_point, [0.041, 0.039]);
    assert_eq!(setup.steps, 2000);
    // The data file holds the bed and, last, the incident grain, bit for bit.
    let back = lammps::read_lammps_data(&dir.join("initial.data"), &setup.params).unwrap();
    assert_eq!(back.positions.len(), 148);
    assert_eq!(&back.positions[..147], &bed.positions[..]);
    assert_eq!(back.positions[147], DVec3::from(setup.start_position));
    assert_eq!(back.velocities[147], DVec3::from(setup.start_velocity));
    assert_eq!(back.velocities[147].z, -25.0);
    // The start is the paper's: z_b + 2r above the collision point.
    let z_b = bed.positions.iter().map(|p| p.z).fold(0.0, f64::max) + 0.005;
    assert!((setup.start_position[2] - (z_b + 0.01)).abs() < 1e-15);
    assert_eq!(setup.start_position[0], 0.041);
    let env = fs::read_to_string(dir.join("setup.env")).unwrap();
    for key in [
        "inc=148\n",
        "nsteps=2000\n",
        "every=20\n",
        "damp_model=tsuji\n",
    ] {
        assert!(env.contains(key), "{key} not in {env}");
    }

    crosscheck::run_splash(&dir).unwrap();
    let t = crosscheck::read_traces(&dir, Code::Splash).unwrap();
    assert_eq!(t.incident.len(), 2001);
    assert_eq!(t.probes.len(), 101);
    assert_eq!(t.above.len(), 101);
    let [x, y, z, vx, vy, vz] = t.incident[0].1;
    assert_eq!([x, y, z], setup.start_position);
    assert_eq!([vx, vy, vz], setup.start_velocity);
    let ke0 = 0.5 * 1e-4 * 625.0;
    assert!(
        (t.probes[0].1 - ke0).abs() < 1e-12 * ke0,
        "{}",
        t.probes[0].1
    );
    // The grain starts r above contact with a grain beneath (z_b + 2r): it hits after a
    // fall of r to 2r, and has lost energy to the bed by 1 ms.
    let m = crosscheck::metrics(&setup, &t);
    let hit = m
        .first_contact_time
        .expect("the incident grain hits the bed");
    assert!(hit > 0.005 / 25.0 && hit < 0.01 / 25.0, "{hit}");
    assert!(t.probes.last().unwrap().1 < 0.9 * ke0);

    // Against a copy of itself, every row agrees exactly.
    mirror_as_lammps(&dir);
    let r = crosscheck::compare(std::slice::from_ref(&dir), &[5e-4, 1e-3], &[], 0.0, 0.0).unwrap();
    assert!(r.pass, "{}", crosscheck::format_report(&r, 0.0, 0.0));
    assert_eq!(r.max_rel_diff, 0.0);
    assert_eq!(r.impacts[0].rows.len(), 2 * 9);
    // A probe time off the probe grid is refused, naming the interval.
    let err =
        crosscheck::compare(std::slice::from_ref(&dir), &[5.05e-4], &[], 0.0, 0.0).unwrap_err();
    assert!(format!("{err:#}").contains("every 20 steps"), "{err:#}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn rebound_is_the_free_flight_crossing_after_first_contact() {
    // A synthetic incident trace: falls freely through z_th, is turned around by one
    // kick at step 10, then flies up through z_th.
    let bed = lattice_bed();
    let dir = temp_dir("rebound");
    let mut setup = crosscheck::prepare(&bed, "lattice", &options(1e-3), &dir).unwrap();
    fs::remove_dir_all(&dir).unwrap();
    let (dt, g) = (1e-4, 10.0);
    setup.params.dt = dt;
    setup.z_th = 0.0;
    setup.speed = 2.0;
    let mut t = Traces::default();
    let (mut z, mut vz) = (0.0005, -1.0);
    for step in 0..40u64 {
        t.incident.push((step, [0.0, 0.0, z, 0.0, 0.0, vz]));
        if step == 10 {
            vz = 1.5; // the contact
        } else {
            vz -= g * dt;
        }
        z += vz * dt;
    }
    t.above.push((0, vec![5, 7]));
    t.above.push((20, vec![7, 9]));
    let m = crosscheck::metrics(&setup, &t);
    assert_eq!(m.first_contact_time, Some(11.0 * dt));
    assert_eq!(m.n_ejected, 3);
    // The crossing from the last state below z_th, exactly in free fall.
    let (s0, a) = t
        .incident
        .windows(2)
        .find(|w| w[0].0 > 10 && w[0].1[2] < 0.0 && w[1].1[2] >= 0.0)
        .map(|w| w[0])
        .unwrap();
    let (z0, v0) = (a[2], a[5]);
    let tc = (v0 - (v0 * v0 + 2.0 * g * z0).sqrt()) / g;
    let expect = (v0 - g * tc).abs() / 2.0;
    assert!((m.rebound_time.unwrap() - (s0 as f64 * dt + tc)).abs() < 1e-15);
    assert!(
        (m.e_r.unwrap() - expect).abs() < 1e-14,
        "{:?} {expect}",
        m.e_r
    );
}

#[test]
fn ensemble_rows_use_standard_errors() {
    let (m, se) = crosscheck::mean_se(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!(m, 2.5);
    assert!((se - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
}

/// The CLI names the subcommands the README documents; a bad data file is refused.
#[test]
fn cli_has_the_lammps_doors_and_refuses_foreign_files() {
    let exe = env!("CARGO_BIN_EXE_splash");
    for args in [
        &["bed", "export-lammps", "--help"][..],
        &["bed", "import-lammps", "--help"],
        &["crosscheck", "prepare", "--help"],
        &["crosscheck", "run", "--help"],
        &["crosscheck", "compare", "--help"],
    ] {
        let out = Command::new(exe).args(args).output().unwrap();
        assert!(out.status.success(), "{args:?}");
    }
    let dir = temp_dir("foreign");
    let data = dir.join("glass.data");
    // Glass beads (density 2500): not this model's grains.
    fs::write(
        &data,
        "title\n\n1 atoms\n1 atom types\n0 0.35 xlo xhi\n0 0.35 ylo yhi\n0 0.35 zlo zhi\n\n\
         Atoms # sphere\n\n1 1 0.01 2500 0.1 0.1 0.005\n",
    )
    .unwrap();
    for args in [
        vec!["bed", "import-lammps", data.to_str().unwrap(), "--out"],
        vec![
            "crosscheck",
            "prepare",
            "--bed",
            data.to_str().unwrap(),
            "--out",
        ],
    ] {
        let out = Command::new(exe)
            .args(&args)
            .arg(dir.join("x"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("line 11") && err.contains("density 2500"),
            "{err}"
        );
    }
    assert!(!dir.join("x").exists());
    fs::remove_dir_all(&dir).unwrap();
}

/// The two codes on the same small scene, where LAMMPS is installed: undamped they must
/// agree to round-off; with the model's damping to the O(dt) difference of the damping
/// velocity (LAMMPS's half step against Splash's prediction).
#[test]
#[ignore = "needs LAMMPS's lmp (apt-get install lammps); .ci/run runs it"]
fn splash_agrees_with_lammps_when_installed() {
    assert!(
        Command::new("lmp").arg("-h").output().is_ok(),
        "lmp not found (apt-get install lammps)"
    );
    let dir = temp_dir("lmp");
    let bed_path = dir.join("lattice.bed");
    splash::bed::file::write_bed(&bed_path, &lattice_bed()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/crosscheck-lammps.sh");
    for (extra, dt, tol) in [
        (&["--undamped"][..], "5e-7", "1e-9"),
        (&[][..], "1.25e-7", "1e-3"),
    ] {
        let out = Command::new("bash")
            .arg(&script)
            .args([
                "--bed",
                bed_path.to_str().unwrap(),
                "--point",
                "0.041,0.039",
            ])
            .args(["--t-end", "1e-3", "--times", "5e-4,1e-3", "--dt", dt])
            .args(["--tolerance", tol, "--count-tolerance", "0", "--dir"])
            .arg(dir.join(format!("run-{dt}")))
            .args(extra)
            .env("SPLASH_BIN", env!("CARGO_BIN_EXE_splash"))
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains("PASS"), "{text}");
    }
    fs::remove_dir_all(&dir).unwrap();
}
