//! The normalised form of a job (every field, every default filled in, the names of
//! the job file), its fingerprint and the diff of two jobs.

use super::ranges::num;
use super::Job;

/// Version tag of the normalised form the fingerprint hashes.
const FINGERPRINT_VERSION: &str = "splash-job-v1";

impl Job {
    /// The normalised job as JSON: every field, every default filled in, the names of
    /// the job file. What the fingerprint hashes and what a log's metadata can carry.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self.to_file()).expect("a job serialises")
    }

    /// The normalised job as TOML (every default written out but the deprecated
    /// `impact.ke_stop_fraction`'s). Parsing it gives a job with the same fingerprint.
    pub fn to_toml(&self) -> String {
        toml::to_string(&self.to_file().without_default_ke()).expect("a job serialises")
    }

    /// 32 hex digits (FNV-1a 128) of the normalised job: equal for files that differ
    /// only in comments, layout, key order, number spelling (`25` or `25.0`) or in
    /// spelling out a default; different for any change of value. Not a security
    /// hash: it detects edits, not forgeries.
    pub fn fingerprint(&self) -> String {
        let canonical = format!(
            "{FINGERPRINT_VERSION}\n{}",
            serde_json::to_string(&self.to_file()).expect("a job serialises")
        );
        format!("{:032x}", fnv1a128(canonical.as_bytes()))
    }

    /// The fields in which `other` differs from `self`, one line each, as
    /// `` `field`: old -> new `` (`` `bed[1].grains`: 32768 -> 2000 ``); empty when the
    /// fingerprints agree. For refusing a changed job against an existing run.
    pub fn diff(&self, other: &Job) -> Vec<String> {
        let mut out = Vec::new();
        diff_values("", &self.to_json(), &other.to_json(), &mut out);
        out
    }
}

/// FNV-1a 128 (stable, written out here).
pub(super) fn fnv1a128(bytes: &[u8]) -> u128 {
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for &b in bytes {
        h ^= u128::from(b);
        h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013B);
    }
    h
}

fn render(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Null => "(absent)".into(),
        Value::Number(n) => match n.as_f64() {
            Some(f) if !n.is_u64() && !n.is_i64() => num(f),
            _ => n.to_string(),
        },
        Value::String(s) => format!("{s:?}"),
        Value::Bool(b) => b.to_string(),
        Value::Array(a) => format!("[{}]", a.iter().map(render).collect::<Vec<_>>().join(", ")),
        Value::Object(o) => format!(
            "{{{}}}",
            o.iter()
                .map(|(k, v)| format!("{k} = {}", render(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn diff_values(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value;
    if a == b {
        return;
    }
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            // Sorted, whatever serde_json's map order (it depends on a crate feature).
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                diff_values(
                    &p,
                    x.get(k).unwrap_or(&Value::Null),
                    y.get(k).unwrap_or(&Value::Null),
                    out,
                );
            }
        }
        (Value::Array(x), Value::Array(y)) if x.iter().chain(y).any(Value::is_object) => {
            for i in 0..x.len().max(y.len()) {
                diff_values(
                    &format!("{path}[{i}]"),
                    x.get(i).unwrap_or(&Value::Null),
                    y.get(i).unwrap_or(&Value::Null),
                    out,
                );
            }
        }
        _ => out.push(format!("`{path}`: {} -> {}", render(a), render(b))),
    }
}
