//! The readers under test, each with the real files its mutants start from and the
//! rule for its errors' byte offsets (see the crate doc).

use super::harness::{digest, Offsets, Outcome, Reader, Seed, Wrap};
use super::seeds::Fixture;
use splash::bed;
use splash::impact::{ImpactRun, IMPACT_STATE};
use splash::store::{read_state, StateKind};
use std::path::Path;

/// Every reader of the project's files.
pub fn all() -> Vec<Reader<Fixture>> {
    vec![
        JOB, BED, LAMMPS, IMPACT, PREP, CHECKPOINT, MANIFEST, SHARD, SALVAGE,
    ]
}

const JOB: Reader<Fixture> = Reader {
    name: "job toml",
    seeds: job_seeds,
    file_name: "job.toml",
    read: |_, p| Outcome::of(splash::job::Job::load(p)),
    offsets: Offsets::No,
};

const BED: Reader<Fixture> = Reader {
    name: "bed file",
    seeds: bed_seeds,
    file_name: "bed.bed",
    read: |_, p| Outcome::of(bed::file::read_bed(p)),
    offsets: Offsets::No,
};

const LAMMPS: Reader<Fixture> = Reader {
    name: "lammps data",
    seeds: |f| vec![raw("data file", &f.lammps, false)],
    file_name: "bed.data",
    read: |f, p| Outcome::of(bed::lammps::read_lammps_data(p, &f.bed.params)),
    offsets: Offsets::No,
};

const IMPACT: Reader<Fixture> = Reader {
    name: "impact state",
    seeds: |f| state_seeds(IMPACT_STATE, &f.impact_state),
    file_name: "shard-000.impact-state",
    read: read_impact_state,
    offsets: Offsets::Codec,
};

const PREP: Reader<Fixture> = Reader {
    name: "bed prep state",
    seeds: |f| state_seeds(bed::BED_PREP_STATE, &f.prep_state),
    file_name: "rp.prep-state",
    read: read_prep_state,
    offsets: Offsets::Codec,
};

const CHECKPOINT: Reader<Fixture> = Reader {
    name: "checkpoint",
    seeds: checkpoint_seeds,
    file_name: "shard-000.ckpt",
    read: |_, p| Outcome::of(splash::checkpoint::Checkpoint::read(p)),
    offsets: Offsets::No,
};

const MANIFEST: Reader<Fixture> = Reader {
    name: "manifest",
    seeds: |f| vec![raw("manifest", &f.run.join("manifest.json"), false)],
    file_name: "manifest.json",
    read: |_, p| {
        let dir = splash::rundir::RunDir::new(p.parent().unwrap());
        Outcome::of(splash::rundir::Manifest::read(&dir))
    },
    offsets: Offsets::No,
};

const SHARD: Reader<Fixture> = Reader {
    name: "shard",
    seeds: shard_seeds,
    file_name: "shard-000.mcap",
    read: |_, p| match splash::log::read_shard(p) {
        Ok(impacts) => Outcome {
            items: impacts.iter().map(digest).collect(),
            error: None,
        },
        Err(e) => Outcome {
            items: Vec::new(),
            error: Some(e.to_string()),
        },
    },
    offsets: Offsets::Always,
};

const SALVAGE: Reader<Fixture> = Reader {
    name: "shard salvage",
    seeds: shard_seeds,
    file_name: "shard-000.mcap.partial",
    read: |_, p| {
        let (impacts, error) = splash::log::read_shard_salvage(p);
        Outcome {
            items: impacts.iter().map(digest).collect(),
            error: error.map(|e| e.to_string()),
        }
    },
    offsets: Offsets::Always,
};

fn raw(what: &'static str, path: &Path, checked: bool) -> Seed {
    Seed {
        what,
        bytes: std::fs::read(path).unwrap(),
        wrap: Wrap::Raw,
        lengths: Vec::new(),
        checked,
    }
}

/// Offsets of a frame's two u64 lengths and of the zstd frame header's content size.
const FRAME_LENGTHS: [usize; 5] = [12, 24, 36, 37, 38];

/// A framed file as written, and its payload framed afresh after each mutation.
fn framed(what: [&'static str; 2], path: &Path, magic: [u8; 8]) -> [Seed; 2] {
    let bytes = std::fs::read(path).unwrap();
    let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    let payload = splash::store::frame::decode_frame(&bytes, magic, version).unwrap();
    [
        Seed {
            what: what[0],
            bytes,
            wrap: Wrap::Raw,
            lengths: FRAME_LENGTHS.to_vec(),
            checked: true,
        },
        Seed {
            what: what[1],
            bytes: payload,
            wrap: Wrap::Frame { magic, version },
            // The u32 length of the JSON header.
            lengths: vec![0],
            checked: false,
        },
    ]
}

fn job_seeds(f: &Fixture) -> Vec<Seed> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    // Launches that start inside the bed file's 10 cm box (loading the job checks them).
    let file_bed = format!(
        "name = \"from-file\"\nseed = 7\nimpacts_per_ensemble = 3\nshard_size = 2\n\
         speeds_m_s = [10.0, 25.0]\nangles_deg = [60.0, 90.0]\n\n[[bed]]\nname = \"mine\"\n\
         kind = \"file\"\npath = \"{}\"\n\n[impact]\nmax_time_s = 0.01\n",
        f.bed_file.display()
    );
    let mut seeds = vec![
        raw("tiny job", &f.job, false),
        raw("run's job", &f.run.join("job.toml"), false),
        raw("paper job", &repo.join("jobs/paper.toml"), false),
        raw("friction job", &repo.join("jobs/friction.toml"), false),
        raw("fcc job", &repo.join("jobs/fcc-turned.toml"), false),
    ];
    seeds.push(Seed {
        what: "file-bed job",
        bytes: file_bed.into_bytes(),
        ..raw("", &f.job, false)
    });
    seeds
}

fn bed_seeds(f: &Fixture) -> Vec<Seed> {
    let [a, b] = framed(
        ["bed file", "bed payload"],
        &f.bed_file,
        bed::file::BED_MAGIC,
    );
    let [c, d] = framed(
        ["friction bed file", "friction bed payload"],
        &f.friction_bed_file,
        bed::file::BED_MAGIC,
    );
    vec![a, b, c, d]
}

/// A state file as written, and its payload framed afresh after each mutation.
fn state_seeds(kind: StateKind, payload: &[u8]) -> Vec<Seed> {
    let bytes = splash::store::frame::encode_frame(kind.magic, kind.version, payload).unwrap();
    vec![
        Seed {
            what: "state file",
            bytes,
            wrap: Wrap::Raw,
            lengths: FRAME_LENGTHS.to_vec(),
            checked: true,
        },
        Seed {
            what: "state payload",
            bytes: payload.to_vec(),
            wrap: Wrap::Frame {
                magic: kind.magic,
                version: kind.version,
            },
            // The u64 length of the options text that opens both payloads.
            lengths: vec![0],
            checked: false,
        },
    ]
}

/// What the runner does with an impact's state file: read it, tell its impact,
/// resume it (the runner names the file in the last two errors, as here).
fn read_impact_state(f: &Fixture, path: &Path) -> Outcome {
    let r = read_state(path, IMPACT_STATE)
        .map_err(|e| e.to_string())
        .and_then(|p| {
            let payload = p.expect("the mutant was written");
            let named = |e: splash::impact::ImpactError| format!("{}: {e}", path.display());
            ImpactRun::saved_impact_index(&payload).map_err(named)?;
            ImpactRun::resume(&f.bed, &f.impact, &payload).map_err(named)?;
            Ok(payload)
        });
    Outcome::of(r)
}

/// What the runner does with a bed preparation's state file: read it, then decode
/// and check it as resuming does (without running the preparation on).
fn read_prep_state(f: &Fixture, path: &Path) -> Outcome {
    let r = read_state(path, bed::BED_PREP_STATE)
        .map_err(|e| e.to_string())
        .and_then(|p| {
            let payload = p.expect("the mutant was written");
            bed::check_pour_state(&f.prep, &payload)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(payload)
        });
    Outcome::of(r)
}

fn checkpoint_seeds(f: &Fixture) -> Vec<Seed> {
    let file = raw("checkpoint", &f.checkpoint, true);
    let mut parts = file.bytes.splitn(3, |&b| b == b'\n');
    let first = parts.next().unwrap().to_vec();
    let body = parts.nth(1).unwrap().to_vec();
    let body = Seed {
        what: "checkpoint body",
        bytes: body,
        wrap: Wrap::Checkpoint { first },
        lengths: Vec::new(),
        checked: false,
    };
    vec![file, body]
}

/// The shard log, with the offsets of its records' lengths and, in each chunk, of its
/// uncompressed size, compression name length and records length.
fn shard_seeds(f: &Fixture) -> Vec<Seed> {
    let mut s = raw("shard log", &f.shard, true);
    let b = &s.bytes;
    let u64_at = |at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    let mut pos = 8;
    while pos + 9 <= b.len() {
        s.lengths.push(pos + 1);
        let body = pos + 9;
        if b[pos] == 0x06 {
            // Chunk: start, end, uncompressed size, uncompressed CRC, compression.
            let name_len = u32::from_le_bytes(b[body + 28..body + 32].try_into().unwrap());
            s.lengths
                .extend([body + 16, body + 28, body + 32 + name_len as usize]);
        }
        pos = body + u64_at(pos + 1);
    }
    vec![s]
}
