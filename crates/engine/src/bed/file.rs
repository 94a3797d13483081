//! Bed files: a settled bed is saved once and reused by every impact run, so the file
//! must be self-describing, detect corruption, and round-trip every float bit for bit.
//!
//! A bed file is a [`frame`](crate::store::frame) (32-byte preamble, zstd payload) with
//! magic [`BED_MAGIC`] (all integers little-endian). A frictionless bed is version
//! [`BED_FORMAT_VERSION`] = 1; a bed settled with the friction option is version
//! [`BED_FORMAT_VERSION_FRICTION`] = 2, version 1 with the friction section after it,
//! so that a frictionless bed's bytes do not depend on the option.
//!
//! The payload is, in order:
//! 1. a u32 length and that many bytes of JSON header:
//!    `{kind, seed, notes, grains, param_floats, params}`, and in version 2
//!    `friction: {model, springs}` (the model there to read; its exact bits are in 5);
//! 2. `param_floats` raw f64: the exact bits of every float in `params`, in the order a
//!    walk of the JSON value visits them (object keys sorted). JSON keeps the header
//!    readable, but serde_json's default float parser may miss by one ulp, so these
//!    bits, not the JSON digits, are what the reader restores;
//! 3. positions, x y z per grain (`grains * 3` f64);
//! 4. velocities, x y z per grain (`grains * 3` f64);
//! 5. version 2 only, the friction section: the model's friction, tangential stiffness
//!    ratio and tangential damping ratio (3 f64); the angular velocity of every grain
//!    (`grains * 3` f64); then `springs` springs in grain order, each u32 grain, u32
//!    partner, x y z of xi and k_t (4 f64).
//!
//! Every f64 is stored as `to_le_bytes`, so a round trip is bit-identical.

use super::{Bed, BedKind};
use crate::model::friction::FrictionModel;
use crate::model::{ParamError, Params};
use crate::store::frame::{decode_frame_of, encode_frame, FrameError};
use crate::store::{write_atomic_with, WriteError};
use crate::world::{BadFrictionState, FrictionState, HeldSpring};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use serde_json::{Number, Value};
use std::borrow::Cow;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Version of a frictionless bed file.
pub const BED_FORMAT_VERSION: u32 = 1;

/// Version of a bed file with the friction section.
pub const BED_FORMAT_VERSION_FRICTION: u32 = 2;

/// First 8 bytes of every bed file.
pub const BED_MAGIC: [u8; 8] = *b"\x89SPLBED\n";

/// Bytes per grain per vector (x, y, z as f64).
const VEC3_BYTES: usize = 24;

/// Bytes of one spring in the friction section: grain, partner, xi, k_t.
const SPRING_BYTES: usize = 4 + 4 + VEC3_BYTES + 8;

/// Why a bed file could not be written or read. Every variant names the file.
#[derive(Debug, Error)]
pub enum BedFileError {
    #[error("bed file {}: cannot {op}: {source}", .path.display())]
    Io {
        path: PathBuf,
        op: &'static str,
        source: io::Error,
    },
    #[error(
        "bed file {}: not a bed file (starts with b\"{}\", expected b\"{}\")",
        .path.display(), .found.escape_ascii(), BED_MAGIC.escape_ascii()
    )]
    NotBedFile { path: PathBuf, found: Vec<u8> },
    #[error(
        "bed file {}: format version {found} not supported (expected {BED_FORMAT_VERSION} or \
         {BED_FORMAT_VERSION_FRICTION})",
        .path.display()
    )]
    UnsupportedVersion { path: PathBuf, found: u32 },
    #[error("bed file {}: truncated (expected {expected} bytes, found {found})", .path.display())]
    Truncated {
        path: PathBuf,
        expected: u64,
        found: u64,
    },
    #[error(
        "bed file {}: unexpected bytes after the payload (expected {expected} bytes, found {found})",
        .path.display()
    )]
    TrailingBytes {
        path: PathBuf,
        expected: u64,
        found: u64,
    },
    #[error(
        "bed file {}: checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): the file is corrupted",
        .path.display()
    )]
    Checksum {
        path: PathBuf,
        stored: u32,
        computed: u32,
    },
    #[error("bed file {}: corrupt payload: {what}", .path.display())]
    Corrupt { path: PathBuf, what: String },
    #[error("bed file {}: bad header JSON: {source}", .path.display())]
    BadHeader {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("bed file {}: grain-count mismatch: {what}", .path.display())]
    GrainCount { path: PathBuf, what: String },
    #[error("bed file {}: grain {grain} has a non-finite {quantity} {value}", .path.display())]
    NonFinite {
        path: PathBuf,
        grain: usize,
        quantity: &'static str,
        value: DVec3,
    },
    #[error("bed file {}: invalid parameters: {source}", .path.display())]
    InvalidParams { path: PathBuf, source: ParamError },
    #[error("bed file {}: {source}", .path.display())]
    BadFriction {
        path: PathBuf,
        source: BadFrictionState,
    },
}

impl BedFileError {
    fn write(path: &Path, f: WriteError) -> BedFileError {
        BedFileError::Io {
            path: path.to_owned(),
            op: f.op,
            source: f.source,
        }
    }
}

/// The JSON header. `notes` borrows when writing; `params` is a JSON value so its
/// floats can be patched with their exact bits before it becomes a [`Params`].
#[derive(Serialize, Deserialize)]
struct Header<'a> {
    kind: BedKind,
    seed: u64,
    notes: Cow<'a, str>,
    grains: u64,
    param_floats: u64,
    params: Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    friction: Option<FrictionHeader>,
}

/// The version-2 header's account of the friction section.
#[derive(Serialize, Deserialize)]
struct FrictionHeader {
    model: FrictionModel,
    springs: u64,
}

/// Writes `bed` to `path` atomically: readers see the old file or the whole new one,
/// never a partial write, even if this process dies midway.
pub fn write_bed(path: &Path, bed: &Bed) -> Result<(), BedFileError> {
    check_bed(path, bed)?;
    let bytes = encode(bed).map_err(|e| match e {
        EncodeError::Json(source) => BedFileError::BadHeader {
            path: path.to_owned(),
            source,
        },
        EncodeError::Io(op, source) => BedFileError::Io {
            path: path.to_owned(),
            op,
            source,
        },
    })?;
    write_atomic_with(path, |w| w.write_all(&bytes)).map_err(|f| BedFileError::write(path, f))
}

/// Reads a bed written by [`write_bed`], checking magic, version, size, checksum, header,
/// grain count, finiteness and parameter ranges, so a bad file fails here, not mid-run.
pub fn read_bed(path: &Path) -> Result<Bed, BedFileError> {
    let bytes = fs::read(path).map_err(|source| BedFileError::Io {
        path: path.to_owned(),
        op: "read",
        source,
    })?;
    decode(path, &bytes)
}

/// Refuses beds that could not be read back: a file must never hold a bad bed.
fn check_bed(path: &Path, bed: &Bed) -> Result<(), BedFileError> {
    bed.params
        .validate()
        .map_err(|source| BedFileError::InvalidParams {
            path: path.to_owned(),
            source,
        })?;
    if bed.positions.len() != bed.velocities.len() {
        return Err(BedFileError::GrainCount {
            path: path.to_owned(),
            what: format!(
                "{} positions but {} velocities",
                bed.positions.len(),
                bed.velocities.len()
            ),
        });
    }
    check_finite(path, &bed.positions, "position")?;
    check_finite(path, &bed.velocities, "velocity")?;
    match &bed.friction {
        Some(f) => f
            .check(bed.positions.len())
            .map_err(|source| BedFileError::BadFriction {
                path: path.to_owned(),
                source,
            }),
        None => Ok(()),
    }
}

fn check_finite(path: &Path, v: &[DVec3], quantity: &'static str) -> Result<(), BedFileError> {
    match v.iter().position(|p| !p.is_finite()) {
        None => Ok(()),
        Some(grain) => Err(BedFileError::NonFinite {
            path: path.to_owned(),
            grain,
            quantity,
            value: v[grain],
        }),
    }
}

enum EncodeError {
    Json(serde_json::Error),
    /// The step that failed and why.
    Io(&'static str, io::Error),
}

/// The whole file image: preamble then compressed payload. No checks (see [`check_bed`]),
/// so tests can craft bad files with it.
fn encode(bed: &Bed) -> Result<Vec<u8>, EncodeError> {
    let mut params = serde_json::to_value(&bed.params).map_err(EncodeError::Json)?;
    let param_bits: Vec<f64> = float_slots(&mut params)
        .into_iter()
        .filter_map(|slot| slot.as_f64())
        .collect();
    let grains = bed.positions.len();
    let header = Header {
        kind: bed.kind,
        seed: bed.seed,
        notes: Cow::Borrowed(&bed.notes),
        grains: grains as u64,
        param_floats: param_bits.len() as u64,
        params,
        friction: bed.friction.as_ref().map(|f| FrictionHeader {
            model: f.model,
            springs: f.springs.len() as u64,
        }),
    };

    // Length prefix first as a placeholder, patched once the JSON length is known,
    // so the header is serialised straight into the payload buffer.
    let floats = param_bits.len() + 6 * grains;
    let mut payload = Vec::with_capacity(4 + 512 + bed.notes.len() + 8 * floats);
    payload.extend_from_slice(&[0; 4]);
    serde_json::to_writer(&mut payload, &header).map_err(EncodeError::Json)?;
    let json_len = u32::try_from(payload.len() - 4).map_err(|_| {
        EncodeError::Io(
            "store the JSON header",
            io::Error::new(io::ErrorKind::InvalidInput, "longer than 4 GiB"),
        )
    })?;
    payload[..4].copy_from_slice(&json_len.to_le_bytes());
    for x in &param_bits {
        payload.extend_from_slice(&x.to_le_bytes());
    }
    for v in bed.positions.iter().chain(&bed.velocities) {
        put_vec3(&mut payload, *v);
    }
    let version = match &bed.friction {
        None => BED_FORMAT_VERSION,
        Some(f) => {
            put_friction(&mut payload, f);
            BED_FORMAT_VERSION_FRICTION
        }
    };
    encode_frame(BED_MAGIC, version, &payload)
        .map_err(|e| EncodeError::Io("compress the payload", e))
}

fn put_vec3(out: &mut Vec<u8>, v: DVec3) {
    for c in v.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
}

/// The friction section (item 5 of the module's layout).
fn put_friction(out: &mut Vec<u8>, f: &FrictionState) {
    let m = &f.model;
    for x in [
        m.friction,
        m.tangential_stiffness_ratio,
        m.tangential_damping_ratio,
    ] {
        out.extend_from_slice(&x.to_le_bytes());
    }
    for w in &f.omega {
        put_vec3(out, *w);
    }
    for s in &f.springs {
        out.extend_from_slice(&s.grain.to_le_bytes());
        out.extend_from_slice(&s.partner.to_le_bytes());
        put_vec3(out, s.xi);
        out.extend_from_slice(&s.stiffness.to_le_bytes());
    }
}

fn decode(path: &Path, bytes: &[u8]) -> Result<Bed, BedFileError> {
    let versions = [BED_FORMAT_VERSION, BED_FORMAT_VERSION_FRICTION];
    let (version, payload) = decode_frame_of(bytes, BED_MAGIC, &versions).map_err(|e| {
        let path = path.to_owned();
        match e {
            FrameError::Magic { found } => BedFileError::NotBedFile { path, found },
            FrameError::Truncated { expected, found } => BedFileError::Truncated {
                path,
                expected,
                found,
            },
            FrameError::Version { found } => BedFileError::UnsupportedVersion { path, found },
            FrameError::Trailing { expected, found } => BedFileError::TrailingBytes {
                path,
                expected,
                found,
            },
            FrameError::Checksum { stored, computed } => BedFileError::Checksum {
                path,
                stored,
                computed,
            },
            FrameError::Decompress(source) => BedFileError::Corrupt {
                path,
                what: format!("zstd decompression failed: {source}"),
            },
            FrameError::Length {
                decompressed,
                announced,
            } => BedFileError::Corrupt {
                path,
                what: format!(
                    "payload decompresses to {decompressed}{} bytes, preamble says {announced}",
                    if decompressed > announced { "+" } else { "" },
                ),
            },
        }
    })?;
    decode_payload(path, version, &payload)
}

fn decode_payload(path: &Path, version: u32, payload: &[u8]) -> Result<Bed, BedFileError> {
    let (header, floats) = split_header(path, payload)?;
    let springs = friction_springs(path, version, &header)?;
    let sizes = Sizes::of(&header, springs);
    if sizes.total() != Some(floats.len()) {
        return Err(BedFileError::GrainCount {
            path: path.to_owned(),
            what: format!(
                "header says {} grains, {} parameter floats and {} springs, but the payload \
                 holds {} bytes after the header",
                header.grains,
                header.param_floats,
                springs.unwrap_or(0),
                floats.len()
            ),
        });
    }
    let grains = header.grains as usize;
    let (param_bytes, rest) = floats.split_at(8 * header.param_floats as usize);
    let (state, friction_bytes) = rest.split_at(2 * grains * VEC3_BYTES);
    let params = exact_params(path, header.params, param_bytes)?;
    let (pos_bytes, vel_bytes) = state.split_at(grains * VEC3_BYTES);
    let positions = vec3s(pos_bytes);
    let velocities = vec3s(vel_bytes);
    check_finite(path, &positions, "position")?;
    check_finite(path, &velocities, "velocity")?;
    let friction = match springs {
        None => None,
        Some(_) => Some(friction_section(path, grains, friction_bytes)?),
    };
    Ok(Bed {
        kind: header.kind,
        params,
        seed: header.seed,
        positions,
        velocities,
        notes: header.notes.into_owned(),
        friction,
    })
}

fn corrupt(path: &Path, what: String) -> BedFileError {
    BedFileError::Corrupt {
        path: path.to_owned(),
        what,
    }
}

fn bad_header(path: &Path) -> impl FnOnce(serde_json::Error) -> BedFileError + '_ {
    move |source| BedFileError::BadHeader {
        path: path.to_owned(),
        source,
    }
}

/// The payload's JSON header (after its u32 length) and the bytes after it.
fn split_header<'p>(
    path: &Path,
    payload: &'p [u8],
) -> Result<(Header<'p>, &'p [u8]), BedFileError> {
    let (len, rest) = payload
        .split_first_chunk::<4>()
        .ok_or_else(|| corrupt(path, "payload shorter than its JSON length prefix".into()))?;
    let json_len = u32::from_le_bytes(*len) as usize;
    if rest.len() < json_len {
        return Err(corrupt(
            path,
            format!(
                "JSON header of {json_len} bytes overruns the {}-byte payload",
                payload.len()
            ),
        ));
    }
    let (json, floats) = rest.split_at(json_len);
    let header: Header = serde_json::from_slice(json).map_err(bad_header(path))?;
    Ok((header, floats))
}

/// The spring count of a version-2 file's friction header, `None` for version 1; a
/// version and header that disagree are corrupt.
fn friction_springs(
    path: &Path,
    version: u32,
    header: &Header,
) -> Result<Option<u64>, BedFileError> {
    match (version, &header.friction) {
        (BED_FORMAT_VERSION, None) => Ok(None),
        (BED_FORMAT_VERSION_FRICTION, Some(f)) => Ok(Some(f.springs)),
        (_, f) => {
            let with = if f.is_some() { "with" } else { "without" };
            Err(corrupt(
                path,
                format!("a version-{version} file {with} a friction header"),
            ))
        }
    }
}

/// The header's params with every JSON float replaced by its stored bits
/// (`param_bytes`, in the order [`float_slots`] walks them), type-checked and validated.
fn exact_params(path: &Path, mut value: Value, param_bytes: &[u8]) -> Result<Params, BedFileError> {
    let slots = float_slots(&mut value);
    if slots.len() != param_bytes.len() / 8 {
        return Err(corrupt(
            path,
            format!(
                "params hold {} floats but {} exact values are stored",
                slots.len(),
                param_bytes.len() / 8
            ),
        ));
    }
    for (slot, bits) in slots.into_iter().zip(param_bytes.chunks_exact(8)) {
        let x = f64::from_le_bytes(bits.try_into().expect("chunks of 8"));
        let stored = Number::from_f64(x)
            .ok_or_else(|| corrupt(path, format!("parameter value {x} stored")))?;
        *slot = Value::Number(stored);
    }
    let params: Params = serde_json::from_value(value).map_err(bad_header(path))?;
    params
        .validate()
        .map_err(|source| BedFileError::InvalidParams {
            path: path.to_owned(),
            source,
        })?;
    Ok(params)
}

/// The byte sizes of a payload's parts after its JSON header, as the header gives
/// them (`None` where they overflow).
struct Sizes {
    params: Option<usize>,
    state: Option<usize>,
    friction: Option<usize>,
}

impl Sizes {
    fn of(header: &Header, springs: Option<u64>) -> Sizes {
        let grains = usize::try_from(header.grains).ok();
        let friction = match springs {
            None => Some(0),
            Some(k) => usize::try_from(k)
                .ok()
                .and_then(|k| k.checked_mul(SPRING_BYTES))
                .zip(grains.and_then(|g| g.checked_mul(VEC3_BYTES)))
                .and_then(|(a, b)| a.checked_add(b))
                .and_then(|f| f.checked_add(3 * 8)),
        };
        Sizes {
            params: usize::try_from(header.param_floats)
                .ok()
                .and_then(|p| p.checked_mul(8)),
            state: grains.and_then(|g| g.checked_mul(2 * VEC3_BYTES)),
            friction,
        }
    }

    fn total(&self) -> Option<usize> {
        self.params?
            .checked_add(self.state?)?
            .checked_add(self.friction?)
    }
}

/// Reads the friction section (sizes already checked) and checks it fits the bed.
fn friction_section(
    path: &Path,
    grains: usize,
    bytes: &[u8],
) -> Result<FrictionState, BedFileError> {
    let f64_at = |at: usize| f64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    let model = FrictionModel {
        friction: f64_at(0),
        tangential_stiffness_ratio: f64_at(8),
        tangential_damping_ratio: f64_at(16),
        // A bed keeps the springs, not the rolling displacements (they start unstretched
        // when the bed is loaded; the job names the rolling law).
        rolling: None,
    };
    model
        .validate()
        .map_err(|source| BedFileError::InvalidParams {
            path: path.to_owned(),
            source,
        })?;
    let (omega_bytes, spring_bytes) = bytes[24..].split_at(grains * VEC3_BYTES);
    let springs = spring_bytes
        .chunks_exact(SPRING_BYTES)
        .map(|c| HeldSpring {
            grain: u32::from_le_bytes(c[0..4].try_into().expect("4 bytes")),
            partner: u32::from_le_bytes(c[4..8].try_into().expect("4 bytes")),
            xi: vec3s(&c[8..32])[0],
            stiffness: f64::from_le_bytes(c[32..40].try_into().expect("8 bytes")),
        })
        .collect();
    let state = FrictionState {
        model,
        omega: vec3s(omega_bytes),
        springs,
    };
    state
        .check(grains)
        .map_err(|source| BedFileError::BadFriction {
            path: path.to_owned(),
            source,
        })?;
    Ok(state)
}

/// Decodes packed little-endian x y z triples.
fn vec3s(bytes: &[u8]) -> Vec<DVec3> {
    let f = |c: &[u8], i: usize| f64::from_le_bytes(c[i..i + 8].try_into().expect("24-byte chunk"));
    bytes
        .chunks_exact(VEC3_BYTES)
        .map(|c| DVec3::new(f(c, 0), f(c, 8), f(c, 16)))
        .collect()
}

/// Every float number in a JSON value, in a fixed walk order (arrays in order, object
/// keys sorted: serde_json's map is a BTreeMap without `preserve_order`). Writer and
/// reader walk the same structure, so the stored bits line up with the slots.
fn float_slots(value: &mut Value) -> Vec<&mut Value> {
    fn walk<'v>(value: &'v mut Value, out: &mut Vec<&'v mut Value>) {
        if value.as_number().is_some_and(Number::is_f64) {
            out.push(value);
            return;
        }
        match value {
            Value::Array(items) => items.iter_mut().for_each(|v| walk(v, out)),
            Value::Object(map) => map.values_mut().for_each(|v| walk(v, out)),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(value, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bed::test_support::{bits, Lcg};

    fn scratch(name: &str) -> PathBuf {
        crate::bed::test_support::scratch("bedfile", name)
    }

    fn sample_bed(grains: usize) -> Bed {
        let mut rng = Lcg(12345);
        let params = Params {
            // Floats whose shortest decimal forms defeat serde_json's fast float parser.
            k_n: 1.0e9 * (1.0 + 3.0 * f64::EPSILON),
            box_side: 0.1 + 0.2 + 0.05,
            ..Params::default()
        };
        let side = params.box_side;
        let mut positions: Vec<DVec3> = (0..grains)
            .map(|_| DVec3::new(rng.unit() * side, rng.unit() * side, rng.unit() * 0.1))
            .collect();
        let mut velocities: Vec<DVec3> = (0..grains)
            .map(|_| {
                DVec3::new(
                    rng.unit() - 0.5,
                    rng.unit() - 0.5,
                    (rng.unit() - 0.5) * 1e-7,
                )
            })
            .collect();
        // Edge values that a lossy round trip would change.
        velocities[0] = DVec3::new(-0.0, f64::MIN_POSITIVE / 8.0, f64::MAX);
        positions[1] = DVec3::new(0.0, 1.0e-300, 0.3 - 0.1);
        Bed {
            kind: BedKind::Rp,
            params,
            seed: u64::MAX - 7,
            positions,
            velocities,
            notes: "poured, settled until KE < 1e-9 J\n\"quoted\" ünïcode".into(),
            friction: None,
        }
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let dir = scratch("roundtrip");
        let path = dir.join("bed.bed");
        let bed = sample_bed(300);
        write_bed(&path, &bed).unwrap();
        let back = read_bed(&path).unwrap();
        assert_eq!(bits(&back.positions), bits(&bed.positions));
        assert_eq!(bits(&back.velocities), bits(&bed.velocities));
        assert_eq!(back.params.k_n.to_bits(), bed.params.k_n.to_bits());
        assert_eq!(back, bed);
        // No temporary file is left behind.
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1);
        // Overwriting an existing file works (rename onto it).
        write_bed(&path, &sample_bed(3)).unwrap();
        assert_eq!(read_bed(&path).unwrap().positions.len(), 3);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// `sample_bed` with a friction section whose floats a lossy trip would change.
    fn frictional_bed(grains: usize) -> Bed {
        let mut bed = sample_bed(grains);
        let springs = (0..grains as u32)
            .flat_map(|g| {
                let partner = [(g + 1) % grains as u32, FrictionState::FLOOR + g % 5];
                partner.map(|partner| HeldSpring {
                    grain: g,
                    partner,
                    xi: DVec3::new(1e-9 * g as f64, -0.0, f64::MIN_POSITIVE),
                    stiffness: 3.0e4 * (1.0 + f64::EPSILON),
                })
            })
            .collect();
        bed.friction = Some(FrictionState {
            model: FrictionModel::with_friction(0.1 + 0.2),
            omega: bed.velocities.iter().map(|v| *v * 0.5).collect(),
            springs,
        });
        bed
    }

    #[test]
    fn a_frictional_bed_round_trips_bit_for_bit_as_version_2() {
        let dir = scratch("friction");
        let path = dir.join("bed.bed");
        let bed = frictional_bed(50);
        write_bed(&path, &bed).unwrap();
        let bytes = fs::read(&path).unwrap();
        assert_eq!(bytes[8..12], BED_FORMAT_VERSION_FRICTION.to_le_bytes());
        let back = read_bed(&path).unwrap();
        let (a, b) = (
            back.friction.as_ref().unwrap(),
            bed.friction.as_ref().unwrap(),
        );
        assert_eq!(bits(&a.omega), bits(&b.omega));
        let xi = |f: &FrictionState| f.springs.iter().map(|s| s.xi).collect::<Vec<_>>();
        assert_eq!(bits(&xi(a)), bits(&xi(b)));
        assert_eq!(back, bed);
        // A frictionless bed is still version 1.
        write_bed(&path, &sample_bed(5)).unwrap();
        assert_eq!(
            fs::read(&path).unwrap()[8..12],
            BED_FORMAT_VERSION.to_le_bytes()
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_friction_section_is_refused_on_write_and_named_on_read() {
        let dir = scratch("badfriction");
        let path = dir.join("bed.bed");
        let mut bed = frictional_bed(10);
        bed.friction.as_mut().unwrap().springs[3].partner = 99;
        let err = write_bed(&path, &bed).unwrap_err();
        assert!(err.to_string().contains("partner not in the bed"), "{err}");
        assert!(!path.exists());
        // Cut one spring from a good file's section: the sizes no longer add up.
        let mut cut = frictional_bed(10);
        cut.friction.as_mut().unwrap().springs.pop();
        let Ok(image) = encode(&cut) else {
            panic!("the cut bed encodes")
        };
        let mut payload = decode_frame_of(&image, BED_MAGIC, &[2]).unwrap().1;
        // The header says 19 springs; make it claim the good file's 20 (same length).
        let json_len = u32::from_le_bytes(payload[..4].try_into().unwrap()) as usize;
        let json = String::from_utf8(payload[4..4 + json_len].to_vec()).unwrap();
        let claimed = json.replace("\"springs\":19", "\"springs\":20");
        assert_ne!(claimed, json, "the header names its spring count");
        payload[4..4 + json_len].copy_from_slice(claimed.as_bytes());
        let image = encode_frame(BED_MAGIC, 2, &payload).unwrap();
        fs::write(&path, &image).unwrap();
        let err = read_bed(&path).unwrap_err();
        assert!(matches!(err, BedFileError::GrainCount { .. }), "{err:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn empty_bed_round_trips() {
        let dir = scratch("empty");
        let path = dir.join("empty.bed");
        let bed = Bed {
            kind: BedKind::Fcc,
            params: Params::default(),
            seed: 0,
            positions: vec![],
            velocities: vec![],
            notes: String::new(),
            friction: None,
        };
        write_bed(&path, &bed).unwrap();
        assert_eq!(read_bed(&path).unwrap(), bed);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Writes a good bed, lets `damage` alter the bytes, and returns the read error.
    fn damaged(name: &str, damage: impl FnOnce(&mut Vec<u8>)) -> (PathBuf, BedFileError) {
        let dir = scratch(name);
        let path = dir.join("bed.bed");
        write_bed(&path, &sample_bed(200)).unwrap();
        let mut bytes = fs::read(&path).unwrap();
        damage(&mut bytes);
        fs::write(&path, &bytes).unwrap();
        let err = read_bed(&path).unwrap_err();
        fs::remove_dir_all(&dir).unwrap();
        (path, err)
    }

    #[test]
    fn flipped_payload_byte_is_a_checksum_error() {
        let (path, err) = damaged("flip", |b| {
            let i = b.len() / 2;
            b[i] ^= 0x10;
        });
        assert!(matches!(err, BedFileError::Checksum { .. }), "{err:?}");
        let msg = err.to_string();
        assert!(msg.contains("checksum mismatch"), "{msg}");
        assert!(msg.contains("corrupted"), "{msg}");
        assert!(msg.contains(&path.display().to_string()), "{msg}");
    }

    #[test]
    fn truncated_file_is_reported_with_sizes() {
        let mut full = 0;
        let (_, err) = damaged("truncated", |b| {
            full = b.len();
            b.truncate(b.len() - 100);
        });
        match &err {
            BedFileError::Truncated {
                expected, found, ..
            } => {
                assert_eq!(*expected, full as u64);
                assert_eq!(*found, full as u64 - 100);
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains("truncated (expected"), "{err}");

        let (_, err) = damaged("truncated-preamble", |b| b.truncate(12));
        assert!(matches!(
            err,
            BedFileError::Truncated {
                expected: 32,
                found: 12,
                ..
            }
        ));
        let (_, err) = damaged("trailing", |b| b.push(0));
        assert!(matches!(err, BedFileError::TrailingBytes { .. }), "{err:?}");
    }

    #[test]
    fn other_version_is_refused_naming_both() {
        let (_, err) = damaged("version", |b| b[8..12].copy_from_slice(&7u32.to_le_bytes()));
        assert!(
            matches!(err, BedFileError::UnsupportedVersion { found: 7, .. }),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("version 7 not supported (expected 1 or 2)"),
            "{msg}"
        );
    }

    #[test]
    fn bad_magic_is_not_a_bed_file() {
        let (_, err) = damaged("magic", |b| b[1] = b'X');
        assert!(matches!(err, BedFileError::NotBedFile { .. }), "{err:?}");
        assert!(err.to_string().contains("not a bed file"), "{err}");

        let dir = scratch("text");
        let path = dir.join("notes.txt");
        fs::write(&path, "LAMMPS data file via write_data\n").unwrap();
        let err = read_bed(&path).unwrap_err();
        assert!(
            err.to_string()
                .contains("not a bed file (starts with b\"LAMMPS d\""),
            "{err}"
        );
        fs::write(&path, "").unwrap();
        assert!(matches!(
            read_bed(&path).unwrap_err(),
            BedFileError::Truncated { .. }
        ));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn missing_file_names_it() {
        let path = std::env::temp_dir().join("splash-no-such-dir/none.bed");
        let err = read_bed(&path).unwrap_err();
        assert!(matches!(err, BedFileError::Io { op: "read", .. }));
        assert!(err.to_string().contains("none.bed: cannot read"), "{err}");
    }

    /// Bad content with a valid envelope (crafted with the unchecked encoder).
    fn crafted(name: &str, bed: &Bed) -> BedFileError {
        let dir = scratch(name);
        let path = dir.join("bed.bed");
        fs::write(&path, encode(bed).ok().unwrap()).unwrap();
        let err = read_bed(&path).unwrap_err();
        fs::remove_dir_all(&dir).unwrap();
        err
    }

    #[test]
    fn bad_content_is_refused() {
        let mut bed = sample_bed(10);
        bed.params.restitution = 1.5;
        let err = crafted("params", &bed);
        assert!(matches!(err, BedFileError::InvalidParams { .. }), "{err:?}");
        assert!(err.to_string().contains("restitution"), "{err}");
        assert!(matches!(
            write_bed(&std::env::temp_dir().join("never.bed"), &bed),
            Err(BedFileError::InvalidParams { .. })
        ));

        let mut bed = sample_bed(10);
        bed.positions[4].y = f64::NAN;
        let err = crafted("nan", &bed);
        assert!(
            matches!(
                err,
                BedFileError::NonFinite {
                    grain: 4,
                    quantity: "position",
                    ..
                }
            ),
            "{err:?}"
        );

        let mut bed = sample_bed(10);
        bed.velocities.pop();
        let err = crafted("count", &bed);
        assert!(matches!(err, BedFileError::GrainCount { .. }), "{err:?}");
        assert!(matches!(
            write_bed(&std::env::temp_dir().join("never.bed"), &bed),
            Err(BedFileError::GrainCount { .. })
        ));
    }
}
