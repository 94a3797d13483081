//! Helpers of the bed file tests.

use glam::DVec3;
use std::fs;
use std::path::PathBuf;

/// A fresh, empty folder under the system temp dir, unique to `suite`, `name` and
/// this process.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("splash-{suite}-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// Knuth's MMIX LCG: full-mantissa pseudo-random floats without the rand crate.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The exact bits of every component, for bit-for-bit comparisons.
pub fn bits(v: &[DVec3]) -> Vec<[u64; 3]> {
    v.iter().map(|p| p.to_array().map(f64::to_bits)).collect()
}
