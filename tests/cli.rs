//! The `splash` binary's face: validate's JSON document, bad input, bed files.

use crate::common::{splash, temp_dir};
use std::path::Path;

/// `splash bed fcc --layers 3 --box 8` written to `dir/name`.
fn small_fcc_bed(dir: &Path, name: &str) -> std::path::PathBuf {
    let bed = dir.join(name);
    let st = splash()
        .args(["bed", "fcc", "--layers", "3", "--box", "8", "--out"])
        .arg(&bed)
        .status()
        .unwrap();
    assert!(st.success());
    bed
}

/// The JSON document a successful command printed; its stderr if it failed.
fn json_stdout(out: &std::process::Output) -> serde_json::Value {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {err}"))
}

/// A closed pipe on stdout ends the command by SIGPIPE, as it ends `cat`, not with a
/// panic's backtrace on stderr.
#[test]
fn a_reader_that_stops_reading_ends_the_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = splash()
        .args(["slurm", "jobs/smoke.toml"])
        .stdout(writer)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.signal(), Some(libc::SIGPIPE), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn validate_json_lists_cases() {
    let out = splash()
        .args(["validate", "--quick", "--json"])
        .output()
        .unwrap();
    let doc = json_stdout(&out);
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() >= 40);
    for c in cases {
        for key in ["name", "measured", "expected", "tolerance", "pass"] {
            assert!(c.get(key).is_some(), "case lacks {key}: {c}");
        }
    }
    assert!(cases
        .iter()
        .any(|c| c["name"].as_str().unwrap().contains("restitution")));
}

#[test]
fn small_bed_round_trips_through_a_bed_file_and_lammps() {
    let dir = temp_dir("bed");
    let bed = dir.join("small.bed");
    let out = splash()
        .args([
            "bed", "fcc", "--layers", "4", "--box", "6", "--json", "--out",
        ])
        .arg(&bed)
        .output()
        .unwrap();
    let doc = json_stdout(&out);
    assert!(doc["stats"]["grains"].as_u64().unwrap() > 100);
    let data = dir.join("small.data");
    assert!(splash()
        .args(["bed", "export-lammps"])
        .arg(&bed)
        .arg("--out")
        .arg(&data)
        .status()
        .unwrap()
        .success());
    let back = dir.join("back.bed");
    let st = splash()
        .args(["bed", "import-lammps"])
        .arg(&data)
        .args(["--box", "6", "--out"])
        .arg(&back)
        .status()
        .unwrap();
    assert!(st.success());
    let a = splash::bed::file::read_bed(&bed).unwrap();
    let b = splash::bed::file::read_bed(&back).unwrap();
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.velocities, b.velocities);
}

#[test]
fn bad_input_is_named_and_exits_2() {
    let dir = temp_dir("bad-bed-file");
    let out = splash()
        .args(["bed", "rp", "--grains", "0", "--out"])
        .arg(dir.join("x.bed"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--grains 0"));
    assert!(!dir.join("x.bed").exists());
    // A corrupted bed file is refused, naming the file.
    let junk = dir.join("junk.bed");
    std::fs::write(&junk, b"not a bed").unwrap();
    let out = splash().args(["bed", "info"]).arg(&junk).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("junk.bed"));
}

/// `splash bed rp --normal hooke` settles the bed under the spring law and says so in
/// the bed's notes; the law's flags out of place or range are refused, exit 2, no file.
#[test]
fn a_bed_for_the_hooke_law_is_made_with_its_flags() {
    let dir = temp_dir("hooke-bed");
    let bed = dir.join("h.bed");
    let refused = [
        (vec!["--normal", "hooke"], "needs --normal-stiffness"),
        (
            vec!["--normal-stiffness", "1e6"],
            "belongs to --normal hooke",
        ),
        (
            vec!["--normal", "hooke", "--normal-stiffness", "1e12"],
            "outside the allowed range [1, 1000000000] N/m",
        ),
    ];
    for (flags, says) in refused {
        let out = splash()
            .args(["bed", "rp", "--grains", "100", "--box", "5", "--out"])
            .arg(&bed)
            .args(&flags)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{flags:?}: {err}");
        assert!(!bed.exists());
    }
    let out = splash()
        .args([
            "bed", "rp", "--grains", "100", "--box", "5", "--json", "--out",
        ])
        .arg(&bed)
        .args(["--normal", "hooke", "--normal-stiffness", "1e6"])
        .output()
        .unwrap();
    let json = json_stdout(&out);
    let notes = json["notes"].as_str().unwrap();
    assert!(
        notes.contains("settled last under the Hooke law (k = 1e6 N/m)"),
        "{notes}"
    );
}

/// `splash speed-vs-error` is retired: it refuses (exit 2) with the way to the job that
/// replaces it, and that job plans the archived table's ensembles.
#[test]
fn speed_vs_error_points_to_its_job() {
    let out = splash()
        .args(["speed-vs-error", "--bed", "x.bed", "--dir", "d"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("jobs/speed-vs-error-9k.toml") && err.contains("--baseline reference"),
        "{err}"
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("jobs/speed-vs-error-9k.toml");
    let plan = splash::job::Job::load(&path).unwrap().plan();
    let ids: Vec<&str> = plan.ensembles.iter().map(|e| e.id.as_str()).collect();
    let names = [
        "reference",
        "default",
        "default-run-on",
        "mixed-contacts",
        "half-skin-rebuilds",
        "multirate",
    ];
    let want: Vec<String> = ["10", "90"]
        .iter()
        .flat_map(|a| names.iter().map(move |n| format!("rp_v25_a{a}_s-{n}")))
        .collect();
    assert_eq!(ids, want);
    assert_eq!(plan.impact_count(), 360);
}

/// A job that sets the deprecated `impact.ke_stop_fraction` is read, with one warning
/// naming the file and the field.
#[test]
fn a_deprecated_field_is_read_with_a_warning() {
    let dir = temp_dir("deprecated");
    let job = crate::common::smoke_job(
        &dir,
        "ke",
        &[("[impact]\n", "[impact]\nke_stop_fraction = 1e-3\n")],
    );
    let out = splash().arg("slurm").arg(&job).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.matches("warning").count(), 1, "{err}");
    assert!(
        err.contains("ke.toml: field `impact.ke_stop_fraction` is deprecated"),
        "{err}"
    );
    let plain = crate::common::smoke_job(&dir, "plain", &[]);
    let out = splash().arg("slurm").arg(&plain).output().unwrap();
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
}

/// A bed read from a file has its box in the file: a launch that cannot start inside it
/// is refused when the job is loaded (exit 2, naming the field, the file and the launch),
/// before a run directory is made; the launches that fit are accepted.
#[test]
fn a_file_bed_too_small_for_a_launch_is_refused_before_the_run() {
    let dir = temp_dir("file-bed-launch");
    small_fcc_bed(&dir, "small.bed");
    let edits = |angles: &'static str| {
        [
            ("angles_deg = [40.0, 90.0]", angles),
            ("kind = \"rp\"", "kind = \"file\""),
            ("grains = 300 ", "path = \"small.bed\" "),
            ("seed = 1 ", "# seed = 1 "),
            ("box_cm = 10.0 ", "# box_cm = 10.0 "),
        ]
    };
    // The 8 cm box has room for a vertical launch (3 d from the centre) but not for the
    // run-up of one at 40 deg (4.2 cm against 3.5 cm of room).
    let both = crate::common::smoke_job(&dir, "both", &edits("angles_deg = [40.0, 90.0]"));
    let run_dir = dir.join("run");
    let out = crate::common::splash_run(&both, &run_dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for want in ["both.toml", "bed[0].path", "small.bed", "theta_I = 40 deg"] {
        assert!(err.contains(want), "{want:?} not in {err}");
    }
    assert!(
        !run_dir.exists(),
        "a refused job made {}",
        run_dir.display()
    );
    let vertical = crate::common::smoke_job(&dir, "vertical", &edits("angles_deg = [90.0]"));
    let out = splash().arg("slurm").arg(&vertical).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Exit 2 is for bad input only, with one error line naming the flag, the value and the
/// allowed range; an output that cannot be written after the work is done is a failure
/// of the run (exit 1), naming the path.
#[test]
fn a_bad_flag_exits_2_and_an_unwritable_output_exits_1() {
    let dir = temp_dir("exit");
    let bed = small_fcc_bed(&dir, "small.bed");
    let stderr = |out: &std::process::Output| String::from_utf8_lossy(&out.stderr).to_string();
    let impact = |flags: &'static [&'static str], want| ("impact", flags, want);
    for (command, flags, want) in [
        impact(&["--speed", "0", "--angle", "90"], "--speed 0 m/s"),
        impact(&["--speed", "25", "--angle", "91"], "--angle 91 deg"),
        impact(
            &["--speed", "25", "--angle", "90", "--steps-per-contact", "5"],
            "--steps-per-contact 5",
        ),
        // The job files' ranges: `impact.max_time_s` (0, 10] s, `sleep_speed_m_s` (0, 1].
        impact(
            &["--speed", "25", "--angle", "90", "--max-time", "20"],
            "--max-time 20 s is outside the allowed range (0, 10] s",
        ),
        impact(
            &["--speed", "25", "--angle", "90", "--sleep-speed", "2"],
            "--sleep-speed 2 m/s is outside the allowed range (0, 1] m/s",
        ),
        // `--multirate` out of its range is bad input to `impact` and `bench` alike.
        impact(
            &["--speed", "25", "--angle", "90", "--multirate", "9"],
            "`--multirate` = 9 is outside the allowed range [1, 4]",
        ),
        (
            "bench",
            &["--multirate", "9"],
            "`--multirate` = 9 is outside the allowed range [1, 4]",
        ),
    ] {
        let out = splash()
            .args([command, "--bed"])
            .arg(&bed)
            .args(flags)
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{command} {flags:?}: {err}");
        assert!(
            err.contains(want) && err.contains("allowed range"),
            "{command} {flags:?}: {err}"
        );
        assert_eq!(err.matches("splash: error:").count(), 1, "{err}");
    }
    // A folder that was never prepared is bad input to `crosscheck run`.
    let out = splash()
        .args(["crosscheck", "run"])
        .arg(dir.join("never-prepared"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("setup.json"), "{}", stderr(&out));
    // The output's folder is a file: the data file cannot be written.
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let out = splash()
        .args(["bed", "export-lammps"])
        .arg(&bed)
        .arg("--out")
        .arg(file.join("small.data"))
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("a-file/small.data"), "{err}");
    assert_eq!(err.matches("splash: error:").count(), 1, "{err}");
}

/// Help states today's defaults: the numbers it names are the code's.
#[test]
fn impact_help_names_the_accelerated_modes_defaults() {
    let out = splash().args(["impact", "--help"]).output().unwrap();
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout);
    let mode = splash::impact::Shortcuts::default_mode();
    for want in [
        format!("the accelerated mode's is {}", mode.steps_per_contact),
        format!("the accelerated mode's, {}", mode.sleep_speed),
    ] {
        assert!(help.contains(&want), "help lacks {want:?}:\n{help}");
    }
}

/// `splash impact --threads N` gives the same impact on 1 and 2 threads, and
/// `splash impact` and `splash bench` report the process's peak resident memory.
#[test]
fn impact_and_bench_report_their_peak_memory_and_impact_its_threads_agree() {
    let dir = temp_dir("threads");
    let bed = small_fcc_bed(&dir, "fcc.bed");
    let impact = |threads: &str| {
        let out = splash()
            .args(["impact", "--bed"])
            .arg(&bed)
            .args(["--speed", "25", "--angle", "90", "--max-time", "0.002"])
            .args(["--threads", threads, "--json"])
            .output()
            .unwrap();
        (out.status.code(), serde_json::from_slice(&out.stdout).ok())
    };
    let peak_of = |v: &serde_json::Value| v["peak_rss_bytes"].as_u64();
    let (code, one) = impact("1");
    let mut one: serde_json::Value = one.unwrap_or_else(|| panic!("exit {code:?}, no JSON"));
    let (_, two) = impact("2");
    let mut two: serde_json::Value = two.unwrap();
    // Linux gives the peak (/proc/self/status); elsewhere it is reported unavailable.
    assert_eq!(
        peak_of(&one).is_some_and(|b| b > 0),
        cfg!(target_os = "linux"),
        "{one}"
    );
    for v in [&mut one, &mut two] {
        let o = v.as_object_mut().unwrap();
        o.remove("wall_seconds");
        o.remove("peak_rss_bytes");
    }
    assert_eq!(one, two);
    assert_eq!(impact("0").0, Some(2));
    let out = splash()
        .arg("bench")
        .arg("--bed")
        .arg(&bed)
        .args([
            "--threads",
            "1",
            "--steps",
            "20",
            "--repeats",
            "1",
            "--json",
        ])
        .output()
        .unwrap();
    let v = json_stdout(&out);
    assert_eq!(v["rows"].as_array().map(Vec::len), Some(1), "{v}");
    // Linux gives the peak (/proc/self/status); elsewhere it is reported unavailable.
    assert_eq!(
        peak_of(&v).is_some_and(|b| b > 0),
        cfg!(target_os = "linux"),
        "{v}"
    );
    // With --friction: the frictionless row, then one row per coefficient.
    let bench = |mu: &str| {
        splash()
            .arg("bench")
            .arg("--bed")
            .arg(&bed)
            .args(["--threads", "1", "--steps", "20", "--repeats", "1"])
            .args(["--friction", mu, "--json"])
            .output()
            .unwrap()
    };
    let out = bench("0.5");
    let v = json_stdout(&out);
    let mus: Vec<_> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["friction"].as_f64())
        .collect();
    assert_eq!(mus, vec![None, Some(0.5)], "{v}");
    let out = bench("0");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--friction") && err.contains("(0, 2]"),
        "{err}"
    );
}
