//! The generic loop: for each reader, its real seed files, mutated; every mutant is
//! written where the reader looks, read under `catch_unwind` with the allocation
//! counted and the time taken, and its outcome checked against the reader's rules.

use super::alloc::{measure, Usage, CURRENT, LIMIT};
use super::mutate::{length_candidates, mutant, Rng};
use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Mutants per reader unless `SPLASH_FUZZ_MUTANTS` says otherwise.
pub const DEFAULT_MUTANTS: usize = 10_000;

/// The seed unless `SPLASH_FUZZ_SEED` says otherwise.
pub const DEFAULT_SEED: u64 = 0x5eed_2026_1224;

/// Most bytes one mutant may have live at once, or ask for at once. The seeds are at
/// most a few hundred kB and their reads allocate a few MB; what the readers are
/// allowed by design is below it: a framed payload preallocates at most 64 MiB of its
/// announced length, and a shard chunk decompresses to at most 256 MiB. So 320 MiB
/// catches a length read unchecked (gigabytes) and stays far below a CI machine's RAM.
pub const ALLOC_BOUND: usize = 320 << 20;

/// Most CPU time one mutant may take (the thread's, so that the other tests running
/// beside it on a loaded machine do not count). A seed reads in milliseconds, the
/// slowest valid mutants (a new restitution coefficient, whose damping constant is
/// solved from an ODE) in about 0.15 s; a second is a loop or an unbounded
/// decompression.
pub const TIME_BOUND: Duration = Duration::from_secs(1);

/// Longer than this in wall time and the watchdog ends the process (a mutant that
/// never returns cannot fail its own assertion).
const HANG_ABORT: Duration = Duration::from_secs(30);

/// How a mutated seed becomes the file the reader reads.
#[derive(Clone)]
pub enum Wrap {
    /// The mutant is the file.
    Raw,
    /// The mutant is a payload, framed (with a correct checksum) under this magic
    /// and version, so that the payload's own decoder meets the damage.
    Frame { magic: [u8; 8], version: u32 },
    /// The mutant is a checkpoint's JSON body, under a header line `first` and a
    /// checksum line made for it.
    Checkpoint { first: Vec<u8> },
}

/// One file the mutants of a reader start from.
pub struct Seed {
    pub what: &'static str,
    pub bytes: Vec<u8>,
    pub wrap: Wrap,
    /// Offsets of known length fields, for the huge-length operator.
    pub lengths: Vec<usize>,
    /// The file carries a checksum over everything it says: a mutant that reads
    /// must read as the seed did (or a prefix of it, for salvage).
    pub checked: bool,
}

/// What a read gave: a digest of each thing it returned, and its error's message.
pub struct Outcome {
    pub items: Vec<u64>,
    pub error: Option<String>,
}

impl Outcome {
    pub fn of<T: std::fmt::Debug, E: std::fmt::Display>(r: Result<T, E>) -> Outcome {
        match r {
            Ok(v) => Outcome {
                items: vec![digest(&v)],
                error: None,
            },
            Err(e) => Outcome {
                items: Vec::new(),
                error: Some(e.to_string()),
            },
        }
    }
}

/// A stable digest of a value's debug form (floats print exactly).
pub fn digest<T: std::fmt::Debug>(v: &T) -> u64 {
    let mut h = DefaultHasher::new();
    format!("{v:?}").hash(&mut h);
    h.finish()
}

/// Where an error must say the byte offset of the damage.
#[derive(Clone, Copy)]
pub enum Offsets {
    /// Never (text formats place errors by line, or name the field).
    No,
    /// Every error (the shard scan knows where each record starts).
    Always,
    /// Errors of the exact payload codec (`CodecError`): they say `offset` or `byte`.
    Codec,
}

/// A reader under test: its name, the real files its mutants start from, the file
/// name it reads, and the read itself.
pub struct Reader<F> {
    pub name: &'static str,
    pub seeds: fn(&F) -> Vec<Seed>,
    pub file_name: &'static str,
    pub read: fn(&F, &Path) -> Outcome,
    pub offsets: Offsets,
}

/// `SPLASH_FUZZ_ONLY=K`: run mutant K alone (to reproduce a failure), else all.
fn only() -> Option<usize> {
    let v = std::env::var("SPLASH_FUZZ_ONLY").ok()?;
    Some(
        v.trim()
            .parse()
            .unwrap_or_else(|_| panic!("SPLASH_FUZZ_ONLY={v} is not an index")),
    )
}

/// `SPLASH_FUZZ_SEED` and `SPLASH_FUZZ_MUTANTS`, or their defaults.
pub fn settings() -> (u64, usize) {
    let var = |name: &str| std::env::var(name).ok().map(|v| v.trim().to_string());
    let seed = var("SPLASH_FUZZ_SEED").map_or(DEFAULT_SEED, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("SPLASH_FUZZ_SEED={v} is not a u64"))
    });
    let mutants = var("SPLASH_FUZZ_MUTANTS").map_or(DEFAULT_MUTANTS, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("SPLASH_FUZZ_MUTANTS={v} is not a count"))
    });
    (seed, mutants)
}

/// A fresh scratch folder for one reader: in /dev/shm when there is one (mutants are
/// written thousands of times), else the temp dir.
fn scratch(name: &str) -> PathBuf {
    let shm = Path::new("/dev/shm");
    let base = if shm.is_dir() {
        shm.to_path_buf()
    } else {
        std::env::temp_dir()
    };
    let d = base.join(format!(
        "splash-fuzz-{}-{}",
        std::process::id(),
        name.replace(' ', "-")
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn wrap(w: &Wrap, bytes: &[u8]) -> Vec<u8> {
    match w {
        Wrap::Raw => bytes.to_vec(),
        Wrap::Frame { magic, version } => {
            splash::store::frame::encode_frame(*magic, *version, bytes).unwrap()
        }
        Wrap::Checkpoint { first } => {
            let mut out = first.clone();
            out.push(b'\n');
            let sums = format!("crc32={:08x} len={}\n", crc32fast::hash(bytes), bytes.len());
            out.extend_from_slice(sums.as_bytes());
            out.extend_from_slice(bytes);
            out
        }
    }
}

/// Ends the process when one mutant runs past [`HANG_ABORT`], naming it.
struct Watchdog {
    /// Milliseconds since `epoch` at which the running mutant started; 0 when idle.
    started: Arc<AtomicU64>,
    label: Arc<Mutex<String>>,
    epoch: Instant,
}

impl Watchdog {
    fn start() -> Watchdog {
        let started = Arc::new(AtomicU64::new(0));
        let label = Arc::new(Mutex::new(String::new()));
        let epoch = Instant::now();
        let (s, l) = (started.clone(), label.clone());
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(500));
            let t = s.load(Ordering::Relaxed);
            if Arc::strong_count(&s) == 1 {
                return;
            }
            if t != 0 && epoch.elapsed().as_millis() as u64 - t > HANG_ABORT.as_millis() as u64 {
                eprintln!("fuzz: {} hangs (over {HANG_ABORT:?})", l.lock().unwrap());
                std::process::exit(101);
            }
        });
        Watchdog {
            started,
            label,
            epoch,
        }
    }

    fn enter(&self, label: String) {
        CURRENT.with(|c| c.borrow_mut().clone_from(&label));
        *self.label.lock().unwrap() = label;
        let now = self.epoch.elapsed().as_millis() as u64;
        self.started.store(now.max(1), Ordering::Relaxed);
    }

    fn leave(&self) {
        self.started.store(0, Ordering::Relaxed);
    }
}

/// What one reader's run saw.
pub struct Tally {
    pub mutants: usize,
    pub ok: usize,
    pub refused: usize,
    pub wall: Duration,
    pub worst: Duration,
    pub peak: usize,
}

/// Runs `mutants` mutants of `reader` (spread over its seeds) from `seed`; panics
/// with every failure found, each naming the reader, seed and mutant index.
pub fn fuzz<F>(fixture: &F, reader: &Reader<F>, seed: u64, mutants: usize) -> Tally {
    let started = Instant::now();
    let dir = scratch(reader.name);
    let path = dir.join(reader.file_name);
    let seeds = (reader.seeds)(fixture);
    assert!(!seeds.is_empty(), "{}: no seed files", reader.name);
    let lengths: Vec<Vec<usize>> = seeds
        .iter()
        .map(|s| length_candidates(&s.bytes, &s.lengths))
        .collect();
    let baseline: Vec<Outcome> = seeds
        .iter()
        .map(|s| {
            std::fs::write(&path, wrap(&s.wrap, &s.bytes)).unwrap();
            let o = (reader.read)(fixture, &path);
            assert!(
                o.error.is_none(),
                "{}: the unmutated {} does not read: {:?}",
                reader.name,
                s.what,
                o.error
            );
            o
        })
        .collect();
    // Two bounds' worth at once is refused before it is granted (see `alloc`).
    LIMIT.store(2 * ALLOC_BOUND, Ordering::Relaxed);
    let dog = Watchdog::start();
    let mut failures = Vec::new();
    let mut tally = Tally {
        mutants,
        ok: 0,
        refused: 0,
        wall: Duration::ZERO,
        worst: Duration::ZERO,
        peak: 0,
    };
    let indices = match only() {
        Some(k) => k..k + 1,
        None => 0..mutants,
    };
    for index in indices {
        // One stream per mutant, so that any index reproduces alone.
        let mut rng = Rng::new(seed ^ (index as u64).wrapping_mul(0xa076_1d64_78bd_642f));
        let k = index % seeds.len();
        let s = &seeds[k];
        let bytes = wrap(&s.wrap, &mutant(&s.bytes, &lengths[k], &mut rng));
        std::fs::write(&path, &bytes).unwrap();
        let label = format!(
            "reader `{}`, {} mutant {index} (SPLASH_FUZZ_SEED={seed} SPLASH_FUZZ_ONLY={index}; file {})",
            reader.name,
            s.what,
            path.display()
        );
        dog.enter(label.clone());
        let t = cpu_now();
        let (result, usage) =
            measure(|| catch_unwind(AssertUnwindSafe(|| (reader.read)(fixture, &path))));
        let took = cpu_now().saturating_sub(t);
        dog.leave();
        tally.worst = tally.worst.max(took);
        tally.peak = tally.peak.max(usage.peak.max(usage.largest));
        let verdict = match result {
            Err(p) => Err(format!("panicked: {}", panic_text(&p))),
            Ok(o) => judge(reader, s, &baseline[k], &o, &path, took, usage),
        };
        match verdict {
            Ok(true) => tally.ok += 1,
            Ok(false) => tally.refused += 1,
            Err(why) => {
                let keep = dir.join(format!("mutant-{index}"));
                let _ = std::fs::write(&keep, &bytes);
                failures.push(format!("{label}: {why} (kept as {})", keep.display()));
                eprintln!("{}", failures.last().unwrap());
            }
        }
    }
    tally.wall = started.elapsed();
    eprintln!(
        "fuzz {:<18} {:>6} mutants ({} read, {} refused) in {:>6.2} s, slowest {:.1} ms CPU, peak {:.1} MiB",
        reader.name,
        tally.mutants,
        tally.ok,
        tally.refused,
        tally.wall.as_secs_f64(),
        tally.worst.as_secs_f64() * 1e3,
        tally.peak as f64 / (1 << 20) as f64
    );
    if failures.is_empty() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let shown: Vec<&String> = failures.iter().take(20).collect();
    assert!(
        failures.is_empty(),
        "{} of {mutants} mutants failed; the first:\n{}",
        failures.len(),
        shown
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    );
    tally
}

/// This thread's CPU time.
fn cpu_now() -> Duration {
    let s = splash::clock::thread_cpu_seconds().expect("the thread CPU clock");
    Duration::from_secs_f64(s)
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

/// Checks one mutant's outcome; `Ok(true)` when it read, `Ok(false)` when it was
/// refused as it should be.
fn judge<F>(
    reader: &Reader<F>,
    seed: &Seed,
    base: &Outcome,
    o: &Outcome,
    path: &Path,
    took: Duration,
    usage: Usage,
) -> Result<bool, String> {
    if took > TIME_BOUND {
        return Err(format!("took {took:?} (bound {TIME_BOUND:?})"));
    }
    if usage.peak > ALLOC_BOUND || usage.largest > ALLOC_BOUND {
        return Err(format!(
            "allocated {} B at peak, {} B at once (bound {ALLOC_BOUND} B)",
            usage.peak, usage.largest
        ));
    }
    if seed.checked && !base.items.starts_with(&o.items) {
        return Err(format!(
            "read {} item(s) that are not the seed's: a damaged checksummed file read as valid ({:?})",
            o.items.len(),
            o.error
        ));
    }
    let Some(msg) = &o.error else {
        if seed.checked && o.items != base.items {
            return Err(format!(
                "read {} of the seed's {} items without an error",
                o.items.len(),
                base.items.len()
            ));
        }
        return Ok(true);
    };
    let name = path.file_name().unwrap().to_string_lossy();
    if !msg.contains(name.as_ref()) {
        return Err(format!("the error does not name the file: {msg}"));
    }
    let names_offset = names_offset(msg);
    let needs_offset = match reader.offsets {
        Offsets::No => false,
        Offsets::Always => true,
        Offsets::Codec => is_codec_error(msg),
    };
    if needs_offset && !names_offset {
        return Err(format!("the error names no byte offset: {msg}"));
    }
    Ok(false)
}

/// Whether `msg` says "offset N" or "byte N".
fn names_offset(msg: &str) -> bool {
    ["offset ", "byte "].iter().any(|word| {
        msg.match_indices(word).any(|(i, _)| {
            msg[i + word.len()..]
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
        })
    })
}

/// Whether `msg` carries a codec error (see `splash::store::CodecError`'s messages).
fn is_codec_error(msg: &str) -> bool {
    [
        "payload ends at",
        "unread bytes",
        "not a boolean",
        "exceeds what the payload",
        "not UTF-8",
    ]
    .iter()
    .any(|m| msg.contains(m))
}
