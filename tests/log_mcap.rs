//! The MCAP shard log: exact round trip, determinism, damage reporting and salvage, the
//! temporary-name discipline, and an independent reader (Python `mcap`) when installed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use serde_json::json;
use splash::impact::record::{Crossing, ImpactRecord, ImpactSetup, StopRule, TrajectoryFrame};
use splash::log::{
    messages, partial_path, read_shard, read_shard_salvage, Container, LogError, LoggedImpact,
    ShardOptions, ShardWriter, TOPIC_EVENTS, TOPIC_META, TOPIC_TRAJECTORIES, TOPIC_VIEWER,
    WINDOW_NS,
};

/// A fresh, empty directory for one test under Cargo's per-target scratch space. Files
/// are left there afterwards for inspection (for example with the viewer).
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("log_mcap")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create scratch dir");
    dir
}

/// SplitMix64: deterministic pseudo-random bits without a dev-dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi), with all 53 bits random so every value needs 17 digits.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

const G: f64 = 10.0;
const INCIDENT: u32 = 4096;

/// A hand-made impact that looks like a splash: `n_grains - 1` bed grains thrown out of a
/// crater around the collision point plus the rebounding incident grain, sampled every
/// `dt` for `n_frames` frames. Values are full-precision randoms, with a -0.0 and a
/// subnormal slipped in, so the round trip is tested bit for bit.
fn synthetic(
    k: u32,
    n_grains: usize,
    n_frames: usize,
    dt: f64,
) -> (ImpactRecord, Vec<TrajectoryFrame>) {
    let mut r = Rng(0x5EED + u64::from(k));
    let surface = 0.1 + r.uniform(0.0, 1e-3);
    let c = [
        0.175 + r.uniform(-0.01, 0.01),
        0.175 + r.uniform(-0.01, 0.01),
    ];
    let impact_time = 0.01 + r.uniform(0.0, 1e-3);
    // Launch states: position just above the surface, outward-and-up velocity.
    let mut launch = Vec::with_capacity(n_grains);
    for i in 0..n_grains {
        let phi = r.uniform(0.0, std::f64::consts::TAU);
        let (vh, vz) = if i == 0 {
            (1.5, 2.5)
        } else {
            (r.uniform(0.2, 1.0), r.uniform(0.8, 2.0))
        };
        let grain = if i == 0 { INCIDENT } else { 37 * i as u32 + k };
        let p0 = [
            c[0] + 0.005 * phi.cos(),
            c[1] + 0.005 * phi.sin(),
            surface + 0.005,
        ];
        launch.push((grain, p0, [vh * phi.cos(), vh * phi.sin(), vz]));
    }
    let frames: Vec<TrajectoryFrame> = (0..n_frames)
        .map(|f| {
            let t = impact_time + f as f64 * dt;
            let s = t - impact_time;
            let mut fr = TrajectoryFrame {
                time: t,
                ..Default::default()
            };
            for &(g, p, v) in &launch {
                fr.grains.push(g);
                fr.positions.push([
                    p[0] + v[0] * s,
                    p[1] + v[1] * s,
                    p[2] + v[2] * s - 0.5 * G * s * s,
                ]);
                fr.velocities.push([v[0], v[1], v[2] - G * s]);
            }
            fr
        })
        .collect();
    let mut frames = frames;
    if let Some(f) = frames.first_mut() {
        if let Some(v) = f.velocities.get_mut(1) {
            v[0] = -0.0;
            v[1] = 5e-324;
        }
    }
    let z_th = surface + 0.01;
    let crossing = |r: &mut Rng, grain: u32| Crossing {
        grain,
        time: impact_time + r.uniform(1e-3, 5e-3),
        position: [r.uniform(0.1, 0.2), r.uniform(0.1, 0.2), z_th],
        velocity: [
            r.uniform(-1.0, 1.0),
            r.uniform(-1.0, 1.0),
            r.uniform(0.5, 2.0),
        ],
    };
    let mut ejections: Vec<Crossing> = (1..=3 + k as usize)
        .map(|i| crossing(&mut r, launch[i].0))
        .collect();
    ejections.sort_by(|a, b| a.time.total_cmp(&b.time));
    let record = ImpactRecord {
        setup: ImpactSetup {
            bed: "rp".into(),
            speed: 25.0,
            angle_deg: 40.0,
            impact_index: 10 + k,
            seed: u64::MAX - u64::from(k),
            collision_point: c,
            z_b: surface + 0.004,
            z_th,
            surface,
            capture_height: surface + 0.005,
            t_c: r.uniform(0.0, 0.01),
            start_position: [c[0] - 0.1, c[1], surface + 0.08],
            start_velocity: [19.151111077974452, 0.0, -16.06969024216348],
            incident_grain: INCIDENT,
        },
        impact_time: if k == 2 { None } else { Some(impact_time) },
        rebound: if k == 1 {
            None
        } else {
            Some(crossing(&mut r, INCIDENT))
        },
        ejections,
        stop_rule: if k == 0 {
            StopRule::Settled
        } else {
            StopRule::TimeCap
        },
        end_time: impact_time + n_frames as f64 * dt,
        steps: 123_456 + u64::from(k),
        mean_active_grains: r.uniform(100.0, 2000.0),
        grains_left: k,
        // The second impact as one run on past its stop rule, the rule never spent.
        run_on: (k == 1).then_some(splash::impact::record::ReachWatch {
            bed_quiet_s: Some(impact_time + 0.01),
            spent_s: None,
        }),
    };
    (record, frames)
}

/// The paper's 35 cm roofless cube, drawn in the viewer channel.
fn boxed() -> ShardOptions {
    ShardOptions {
        container: Some(Container {
            side: 0.35,
            wall_height: 0.35,
        }),
    }
}

fn job_meta() -> serde_json::Value {
    json!({"job": "test", "bed": {"kind": "rp", "grains": 4096}, "speed": 25.0, "version": "splash 0.1.0 (test)"})
}

const DT: f64 = 1e-3;

fn write_shard(path: &Path, impacts: &[(ImpactRecord, Vec<TrajectoryFrame>)]) {
    let mut w = ShardWriter::create_with(path, &job_meta(), &boxed()).expect("create shard");
    for (rec, frames) in impacts {
        w.write_impact(rec, frames, DT).expect("write impact");
    }
    w.finish().expect("finish shard");
}

fn three() -> Vec<(ImpactRecord, Vec<TrajectoryFrame>)> {
    (0..3).map(|k| synthetic(k, 30, 20, DT)).collect()
}

/// Equality down to the bits: `{:?}` of an f64 is its shortest round-trip form, so it
/// differs for any two distinct bit patterns (other than NaNs, which are not logged).
fn assert_same(got: &[LoggedImpact], want: &[(ImpactRecord, Vec<TrajectoryFrame>)]) {
    assert_eq!(got.len(), want.len());
    for (g, (rec, frames)) in got.iter().zip(want) {
        assert_eq!(&g.record, rec);
        assert_eq!(&g.frames, frames);
        assert_eq!(format!("{:?}", g.record), format!("{rec:?}"));
        assert_eq!(format!("{:?}", g.frames), format!("{frames:?}"));
        assert_eq!(g.sample_interval.to_bits(), DT.to_bits());
        assert_eq!(g.job_meta, job_meta());
    }
}

#[test]
fn round_trip_is_bit_exact() {
    let dir = scratch("roundtrip");
    let path = dir.join("shard.mcap");
    let impacts = three();
    write_shard(&path, &impacts);
    assert_same(&read_shard(&path).expect("read shard"), &impacts);

    // One message per impact on meta, one per crossing on events, two per frame.
    let msgs = messages(&path).expect("messages");
    let count = |t: &str| msgs.iter().filter(|m| m.topic == t).count();
    assert_eq!(count(TOPIC_META), 3);
    let events: usize = impacts
        .iter()
        .map(|(r, _)| r.ejections.len() + r.rebound.is_some() as usize)
        .sum();
    assert_eq!(count(TOPIC_EVENTS), events);
    assert_eq!(count(TOPIC_TRAJECTORIES), 60);
    assert_eq!(count(TOPIC_VIEWER), 60);
    // Each impact stays inside its own window of log time.
    let mut slot = 0;
    for m in &msgs {
        if m.topic == TOPIC_META {
            assert_eq!(m.log_time, slot * WINDOW_NS);
            slot += 1;
        }
        assert!(m.log_time >= (slot - 1) * WINDOW_NS && m.log_time < slot * WINDOW_NS);
    }
    // The time mapping and the job are recorded as Metadata records too.
    let bytes = std::fs::read(&path).expect("read");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");
    let names: Vec<&str> = summary
        .metadata_indexes
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(names, ["splash.job", "splash.time_mapping"]);
    let mapping = mcap::read::metadata(&bytes, &summary.metadata_indexes[1]).expect("mapping");
    assert_eq!(mapping.metadata["window_ns"], WINDOW_NS.to_string());
    let slots: serde_json::Value =
        serde_json::from_str(&mapping.metadata["slots"]).expect("slots json");
    assert_eq!(slots.as_array().map(Vec::len), Some(3));
    assert_eq!(slots[2]["window_start_ns"], 2 * WINDOW_NS);
}

#[test]
fn same_inputs_give_identical_messages_and_files() {
    let dir = scratch("determinism");
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    write_shard(&a, &three());
    write_shard(&b, &three());
    let (ma, mb) = (messages(&a).expect("a"), messages(&b).expect("b"));
    assert!(!ma.is_empty());
    assert_eq!(ma, mb);
    assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
}

/// Chunk (start, end) offsets of the impacts, in file order, from the file's own index.
fn impact_chunks(bytes: &[u8]) -> Vec<(u64, u64)> {
    let summary = mcap::Summary::read(bytes)
        .expect("summary")
        .expect("has summary");
    let mut chunks: Vec<(u64, u64)> = summary
        .chunk_indexes
        .iter()
        .filter(|c| !c.message_index_offsets.is_empty())
        .map(|c| (c.chunk_start_offset, c.chunk_start_offset + c.chunk_length))
        .collect();
    chunks.sort();
    chunks
}

#[test]
fn truncation_names_the_offset_and_salvage_keeps_complete_impacts() {
    let dir = scratch("truncation");
    let path = dir.join("shard.mcap");
    let impacts = three();
    write_shard(&path, &impacts);
    let bytes = std::fs::read(&path).expect("read");
    let chunks = impact_chunks(&bytes);
    assert_eq!(chunks.len(), 3, "one chunk per impact");
    let len = bytes.len() as u64;
    let mut cuts = vec![
        0,
        4,
        8,
        12,
        chunks[0].0 - 3,
        chunks[0].0 + 40,
        chunks[0].1,
        chunks[1].0 + 1,
    ];
    cuts.extend([
        (chunks[1].0 + chunks[1].1) / 2,
        chunks[2].1 - 1,
        chunks[2].1,
        chunks[2].1 + 5,
        len - 9,
        len - 1,
    ]);
    for cut in cuts {
        let cut_path = dir.join(format!("cut-{cut}.mcap"));
        std::fs::write(&cut_path, &bytes[..cut as usize]).expect("write cut");
        let err = read_shard(&cut_path).expect_err("a truncated file must not read");
        let offset = err.offset().expect("damage has an offset");
        let text = err.to_string();
        assert!(text.contains(&cut_path.display().to_string()), "{text}");
        assert!(text.contains(&format!("byte {offset}")), "{text}");
        assert!(offset <= cut, "{text}");
        // Inside an impact's chunk the error points at the chunk's start.
        if let Some(c) = chunks.iter().find(|c| c.0 < cut && cut < c.1) {
            assert_eq!(offset, c.0, "{text}");
        }
        let (salvaged, why) = read_shard_salvage(&cut_path);
        assert!(why.is_some());
        let complete = chunks.iter().filter(|c| c.1 <= cut).count();
        assert_same(&salvaged, &impacts[..complete]);
    }
}

#[test]
fn corruption_inside_a_chunk_is_located() {
    let dir = scratch("corruption");
    let path = dir.join("shard.mcap");
    let impacts = three();
    write_shard(&path, &impacts);
    let mut bytes = std::fs::read(&path).expect("read");
    let chunks = impact_chunks(&bytes);
    let (start, end) = chunks[1];
    let mid = ((start + end) / 2) as usize;
    bytes[mid] ^= 0x5A;
    let bad = dir.join("flipped.mcap");
    std::fs::write(&bad, &bytes).expect("write");
    let err = read_shard(&bad).expect_err("a damaged file must not read");
    assert_eq!(err.offset(), Some(start), "{err}");
    assert!(matches!(err, LogError::Corrupt { .. }));
    let (salvaged, why) = read_shard_salvage(&bad);
    assert_eq!(why.and_then(|e| e.offset()), Some(start));
    assert_same(&salvaged, &impacts[..1]);
    // Not an MCAP at all.
    std::fs::write(&bad, b"hello, world").expect("write");
    assert_eq!(read_shard(&bad).expect_err("not mcap").offset(), Some(0));
}

#[test]
fn final_name_appears_only_after_finish() {
    let dir = scratch("partial");
    let path = dir.join("shard.mcap");
    let partial = partial_path(&path);
    let impacts = three();
    let mut w = ShardWriter::create(&path, &job_meta()).expect("create");
    assert!(partial.exists() && !path.exists());
    // A just-created shard is already a readable (empty) prefix.
    let (none, why) = read_shard_salvage(&partial);
    assert!(none.is_empty() && why.is_some());
    for (k, (rec, frames)) in impacts.iter().enumerate() {
        w.write_impact(rec, frames, DT).expect("write");
        assert!(partial.exists() && !path.exists());
        // What a kill right now would leave: every impact written so far.
        let (salvaged, why) = read_shard_salvage(&partial);
        let why = why.expect("unfinished file is reported");
        assert!(why.to_string().contains("footer"), "{why}");
        assert_same(&salvaged, &impacts[..=k]);
    }
    w.finish().expect("finish");
    assert!(path.exists() && !partial.exists());
    assert_same(&read_shard(&path).expect("read"), &impacts);
}

#[test]
fn a_killed_writer_leaves_a_partial_that_resume_continues() {
    let dir = scratch("resume");
    let path = dir.join("shard.mcap");
    let impacts = three();
    let mut w = ShardWriter::create_with(&path, &job_meta(), &boxed()).expect("create");
    w.write_impact(&impacts[0].0, &impacts[0].1, DT)
        .expect("write");
    w.write_impact(&impacts[1].0, &impacts[1].1, DT)
        .expect("write");
    // A kill: no finish, no drop, the process just stops writing.
    std::mem::forget(w);
    assert!(!path.exists());

    // Other job meta is refused.
    let other = json!({"job": "other"});
    assert!(ShardWriter::resume(&path, &other, &boxed()).is_err());

    let (w, recovered) = ShardWriter::resume(&path, &job_meta(), &boxed()).expect("resume");
    assert_same(&recovered, &impacts[..2]);
    assert_eq!(w.impacts_written(), 2);
    // Killed again, right after the rewrite: nothing is lost.
    std::mem::forget(w);
    let (mut w, recovered) = ShardWriter::resume(&path, &job_meta(), &boxed()).expect("resume");
    assert_same(&recovered, &impacts[..2]);
    w.write_impact(&impacts[2].0, &impacts[2].1, DT)
        .expect("write");
    w.finish().expect("finish");

    // Message for message, and byte for byte, what an uninterrupted writer produces.
    let whole = dir.join("uninterrupted.mcap");
    write_shard(&whole, &impacts);
    assert_eq!(
        messages(&path).expect("resumed"),
        messages(&whole).expect("whole")
    );
    assert_eq!(
        std::fs::read(&path).expect("resumed"),
        std::fs::read(&whole).expect("whole")
    );
}

/// A sweep stopped by one build of splash and resumed by another is the same job: the
/// build's keys of the job meta do not count, and the resumed log carries the new one.
#[test]
fn a_partial_shard_of_another_build_resumes() {
    let dir = scratch("resume-build");
    let path = dir.join("shard.mcap");
    let impacts = three();
    let built = |commit: &str| {
        let mut meta = job_meta();
        meta["splash_version"] = json!("0.5.0");
        meta["splash_commit"] = json!(commit);
        meta
    };
    let mut w = ShardWriter::create_with(&path, &built("aaaaaaaaaaaa"), &boxed()).expect("create");
    w.write_impact(&impacts[0].0, &impacts[0].1, DT)
        .expect("write");
    std::mem::forget(w);
    let (mut w, recovered) =
        ShardWriter::resume(&path, &built("bbbbbbbbbbbb"), &boxed()).expect("resume");
    assert_eq!(recovered.len(), 1);
    assert_eq!(recovered[0].record, impacts[0].0);
    assert_eq!(recovered[0].job_meta["splash_commit"], "aaaaaaaaaaaa");
    w.write_impact(&impacts[1].0, &impacts[1].1, DT)
        .expect("write");
    w.finish().expect("finish");
    let read = read_shard(&path).expect("read");
    assert_eq!(read.len(), 2);
    assert_eq!(read[0].record, impacts[0].0);
    assert_eq!(read[1].job_meta["splash_commit"], "bbbbbbbbbbbb");
}

#[test]
fn unloggable_input_is_refused_and_the_shard_stays_valid() {
    let dir = scratch("refuse");
    let path = dir.join("shard.mcap");
    let impacts = three();
    let mut w = ShardWriter::create(&path, &job_meta()).expect("create");
    let (rec, frames) = &impacts[0];

    let mut nan = rec.clone();
    nan.ejections[0].velocity[2] = f64::NAN;
    let e = w
        .write_impact(&nan, frames, DT)
        .expect_err("NaN in an event");
    assert!(e.to_string().contains("shard.mcap.partial"), "{e}");

    let mut late = frames.clone();
    late[3].time = 11.0;
    assert!(w.write_impact(rec, &late, DT).is_err());

    let mut ragged = frames.clone();
    ragged[2].velocities.pop();
    assert!(w.write_impact(rec, &ragged, DT).is_err());

    w.write_impact(rec, frames, DT).expect("good impact");
    w.finish().expect("finish");
    assert_same(&read_shard(&path).expect("read"), &impacts[..1]);
}

/// An independent reader: Python `mcap` + `mcap-protobuf-support` decode every message of
/// every channel from the embedded schemas.
#[test]
#[ignore = "needs Python's mcap and mcap-protobuf-support (pip install); .ci/run runs it"]
fn python_mcap_reader_decodes_every_channel() {
    let available = Command::new("python3")
        .args(["-c", "import mcap, mcap_protobuf"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        available,
        "python3 with mcap and mcap-protobuf-support not available (pip install mcap mcap-protobuf-support)"
    );
    let dir = scratch("python");
    let path = dir.join("shard.mcap");
    write_shard(&path, &three());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/py/check_mcap.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&path)
        .output()
        .expect("run python");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(out.status.success(), "check_mcap.py failed:\n{text}");
    assert!(text.contains("/impact/trajectories: 60"), "{text}");

    // And it fails on a truncated file.
    let bytes = std::fs::read(&path).expect("read");
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&cut)
        .output()
        .expect("run python");
    assert!(!out.status.success());
}

/// Size and speed for a realistic impact: 60 logged grains, 0.1 s at 1 ms (100 frames).
/// Prints the figures (run with --nocapture) and guards against a regression in size.
#[test]
fn realistic_impact_size_and_write_speed() {
    let dir = scratch("size");
    let path = dir.join("shard.mcap");
    let n = 20;
    let impacts: Vec<_> = (0..n).map(|k| synthetic(k, 60, 100, 1e-3)).collect();
    let empty = dir.join("empty.mcap");
    ShardWriter::create(&empty, &job_meta())
        .expect("create")
        .finish()
        .expect("finish");
    let base = std::fs::metadata(&empty).expect("stat").len();

    let mut w = ShardWriter::create_with(&path, &job_meta(), &boxed()).expect("create");
    let t0 = Instant::now();
    for (rec, frames) in &impacts {
        w.write_impact(rec, frames, 1e-3).expect("write");
    }
    let write_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    w.finish().expect("finish");
    let finish_s = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let back = read_shard(&path).expect("read");
    let read_s = t2.elapsed().as_secs_f64();
    assert_eq!(back.len(), impacts.len());
    let size = std::fs::metadata(&path).expect("stat").len();
    let per_impact = (size - base) as f64 / f64::from(n);
    let raw = 100.0 * 60.0 * 52.0;
    println!(
        "realistic impact (60 grains x 100 frames): {per_impact:.0} bytes/impact in the file \
         ({:.2} x the {raw:.0} bytes of raw states); write_impact {:.2} ms/impact, \
         finish (summary, fsync, rename) {:.2} ms/shard, read_shard {:.2} ms/impact",
        per_impact / raw,
        1e3 * write_s / f64::from(n),
        1e3 * finish_s,
        1e3 * read_s / f64::from(n)
    );
    let msgs = messages(&path).expect("messages");
    for topic in [TOPIC_META, TOPIC_EVENTS, TOPIC_TRAJECTORIES, TOPIC_VIEWER] {
        let bytes: usize = msgs
            .iter()
            .filter(|m| m.topic == topic)
            .map(|m| m.data.len())
            .sum();
        println!(
            "  {topic}: {:.0} uncompressed payload bytes/impact",
            bytes as f64 / f64::from(n)
        );
    }
    // A regression guard: 400 kB is 1.28 x the raw states, room for the viewer's
    // channel and the framing; synthetic noise compresses little.
    assert!(per_impact < 400_000.0, "{per_impact} bytes per impact");
}

/// The runner moves writers between rayon worker threads.
#[test]
fn writer_and_results_are_send() {
    fn send<T: Send>() {}
    send::<ShardWriter>();
    send::<LoggedImpact>();
    send::<LogError>();
}
