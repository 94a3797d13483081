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
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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

#[test]
fn speed_vs_error_resumes_without_redoing_and_prints_a_paired_table() {
    let dir = temp_dir("sve");
    let bed = small_fcc_bed(&dir, "fcc.bed");
    let results = dir.join("sve");
    // One invocation on the small ensemble: 2 impacts at 90 deg, 2 ms each.
    let sve = |folder: &Path, settings: &str, extra: &[&str]| {
        splash()
            .args(["speed-vs-error", "--bed"])
            .arg(&bed)
            .arg("--dir")
            .arg(folder)
            .args(["--angles", "90", "--impacts", "2", "--max-time", "0.002"])
            .args(["--threads", "1", "--settings", settings])
            .args(extra)
            .output()
            .unwrap()
    };
    let run = |settings: &str| sve(&results, settings, &[]);
    // An unknown setting is refused before anything runs, naming the allowed ones.
    let out = run("reference,warp drive");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("warp drive") && err.contains("allowed: reference, default"));
    assert!(!results.exists());

    let out = run("reference,default");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = splash::lab::speed_vs_error::read_rows(&results).unwrap();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        assert_eq!(r.threads, Some(1));
        assert!(r.cpu_seconds.unwrap() > 0.0 && r.grain_steps().unwrap() > 0.0);
    }
    // A torn last line (a kill mid-write) is skipped with a warning and redone, and
    // the redone row does not run into it.
    let file = results.join("results.jsonl");
    let mut text = std::fs::read_to_string(&file).unwrap();
    let last = text.trim_end().rfind('\n').unwrap() + 1;
    text.truncate(last + 20);
    std::fs::write(&file, &text).unwrap();
    let out = run("reference,default");
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 4: unreadable"));
    assert_eq!(
        splash::lab::speed_vs_error::read_rows(&results)
            .unwrap()
            .len(),
        4
    );
    // A second run finds everything done: nothing is run twice.
    let out = run("reference,default");
    assert!(out.status.success());
    assert_eq!(
        splash::lab::speed_vs_error::read_rows(&results)
            .unwrap()
            .len(),
        4
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| default | 90 | 2 |"), "{table}");
    // Another speed into the same folder is refused (its rows would be taken as done),
    // naming the pin file and the field, and the rows are left as they were.
    let before = std::fs::read(&file).unwrap();
    let out = splash()
        .args(["speed-vs-error", "--bed"])
        .arg(&bed)
        .arg("--dir")
        .arg(&results)
        .args([
            "--angles",
            "90",
            "--impacts",
            "2",
            "--max-time",
            "0.002",
            "--speed",
            "10",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("ensemble.json") && err.contains("speed_m_s = 25"),
        "{err}"
    );
    assert_eq!(std::fs::read(&file).unwrap(), before);
    // The folder pins what each setting's name meant: rows of 'default' from a splash
    // whose default was another model are not topped up by this one's.
    let pin = results.join("ensemble.json");
    let pinned = std::fs::read_to_string(&pin).unwrap();
    let mut other: serde_json::Value = serde_json::from_str(&pinned).unwrap();
    let spc = other["settings"]["default"]["steps_per_contact"]
        .as_f64()
        .unwrap();
    assert_eq!(
        spc,
        splash::impact::Shortcuts::default_mode().steps_per_contact
    );
    other["settings"]["default"]["steps_per_contact"] = serde_json::json!(spc + 10.0);
    std::fs::write(&pin, serde_json::to_string_pretty(&other).unwrap()).unwrap();
    let out = run("reference,default");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("rows of setting 'default'"), "{err}");
    assert_eq!(std::fs::read(&file).unwrap(), before);
    std::fs::write(&pin, pinned).unwrap();
    // --first-impact runs only the last impacts (a second process's share of an angle),
    // and one past the last is refused naming the range.
    let split = dir.join("split");
    let share = |first: &str| sve(&split, "default", &["--first-impact", first]);
    let out = share("2");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("allowed range [0, 1]"));
    let out = share("1");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let split_rows = splash::lab::speed_vs_error::read_rows(&split).unwrap();
    assert_eq!(split_rows.len(), 1);
    assert_eq!(split_rows[0].index, 1);
    // The same impact as the full run's: the seed is the impact's, not the process's.
    let full = rows
        .iter()
        .find(|r| r.setting == "default" && r.index == 1)
        .unwrap();
    assert_eq!(split_rows[0].e_r, full.e_r);
    assert_eq!(split_rows[0].steps, full.steps);
    // The reference integrates every grain at a fixed step: more work than the default.
    let lines = splash::lab::speed_vs_error::table(&rows);
    let default = lines.iter().find(|l| l.setting == "default").unwrap();
    assert!(default.speedup_work > 1.0, "{default:?}");
}

/// Exit 2 is for bad input only, with one error line naming the flag, the value and the
/// allowed range; an output that cannot be written after the work is done is a failure
/// of the run (exit 1), naming the path.
#[test]
fn a_bad_flag_exits_2_and_an_unwritable_output_exits_1() {
    let dir = temp_dir("exit");
    let bed = small_fcc_bed(&dir, "small.bed");
    let stderr = |out: &std::process::Output| String::from_utf8_lossy(&out.stderr).to_string();
    for (flags, want) in [
        (&["--speed", "0", "--angle", "90"][..], "--speed 0 m/s"),
        (&["--speed", "25", "--angle", "91"], "--angle 91 deg"),
        (
            &["--speed", "25", "--angle", "90", "--steps-per-contact", "5"],
            "--steps-per-contact 5",
        ),
        // The job files' ranges: `impact.max_time_s` (0, 10] s, `sleep_speed_m_s` (0, 1].
        (
            &["--speed", "25", "--angle", "90", "--max-time", "20"],
            "--max-time 20 s is outside the allowed range (0, 10] s",
        ),
        (
            &["--speed", "25", "--angle", "90", "--sleep-speed", "2"],
            "--sleep-speed 2 m/s is outside the allowed range (0, 1] m/s",
        ),
    ] {
        let out = splash()
            .args(["impact", "--bed"])
            .arg(&bed)
            .args(flags)
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {err}");
        assert!(
            err.contains(want) && err.contains("allowed range"),
            "{flags:?}: {err}"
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
    if cfg!(target_os = "linux") {
        assert!(peak_of(&one).is_some_and(|b| b > 0), "{one}");
    }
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
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["rows"].as_array().map(Vec::len), Some(1), "{v}");
    if cfg!(target_os = "linux") {
        assert!(peak_of(&v).is_some_and(|b| b > 0), "{v}");
    }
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
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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
