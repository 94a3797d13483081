//! The mutation operators and their deterministic random source: bit flips, byte
//! writes, truncations, insertions, deletions, duplicated and zeroed ranges, huge
//! length fields (binary and decimal), applied one to four at a time.

/// SplitMix64: small, fast and the same on every platform, so a seed reproduces.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`n > 0`; the modulo bias is irrelevant here).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// A short length, 1 to 64 bytes, small ones likelier.
    fn span(&mut self) -> usize {
        let top = 1 + self.below(64);
        1 + self.below(top)
    }
}

/// Values a lying length field takes: the extremes, powers of two around the 32-bit
/// boundary, and near the file's own size (off by one, doubled).
fn huge_value(rng: &mut Rng, len: usize) -> u64 {
    let len = len as u64;
    let choices = [
        u64::MAX,
        u64::MAX / 2,
        u32::MAX as u64,
        1 << 31,
        1 << 32,
        1 << 40,
        1 << 62,
        len + 1,
        len.saturating_mul(2),
        len.saturating_mul(1 << 20),
        0,
    ];
    choices[rng.below(choices.len())]
}

/// Decimal replacements of a number in a text file.
const HUGE_TEXT: [&str; 9] = [
    "18446744073709551615",
    "18446744073709551616",
    "4294967296",
    "999999999999999999999999999",
    "1e308",
    "1e400",
    "-1",
    "nan",
    "0",
];

/// Offsets where a known or likely length field starts: `known` ones, and every
/// offset whose little-endian u32 is a plausible length of something in the file.
pub fn length_candidates(bytes: &[u8], known: &[usize]) -> Vec<usize> {
    let mut out: Vec<usize> = known.iter().copied().filter(|&k| k < bytes.len()).collect();
    for (i, w) in bytes.windows(4).enumerate() {
        let v = u32::from_le_bytes([w[0], w[1], w[2], w[3]]) as usize;
        if v >= 1 && v <= bytes.len() {
            out.push(i);
        }
    }
    out
}

/// Overwrites `width` bytes at `at` (clipped to the file) with `v`, little-endian.
fn put(bytes: &mut [u8], at: usize, v: u64, width: usize) {
    let end = (at + width).min(bytes.len());
    bytes[at..end].copy_from_slice(&v.to_le_bytes()[..end - at]);
}

/// One mutant of `seed`: one to four operators applied in turn.
pub fn mutant(seed: &[u8], lengths: &[usize], rng: &mut Rng) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        apply(&mut b, lengths, rng);
    }
    b
}

fn apply(b: &mut Vec<u8>, lengths: &[usize], rng: &mut Rng) {
    if b.is_empty() {
        b.push(rng.next() as u8);
        return;
    }
    let at = rng.below(b.len());
    let n = rng.span().min(b.len() - at);
    match rng.below(10) {
        0 => b[at] ^= 1 << rng.below(8),
        1 => b[at] = [0, 0xff, rng.next() as u8][rng.below(3)],
        2 => b.truncate(rng.below(b.len())),
        3 => {
            let fresh: Vec<u8> = (0..rng.span()).map(|_| rng.next() as u8).collect();
            b.splice(at..at, fresh);
        }
        4 => {
            b.drain(at..at + n);
        }
        5 => {
            let copy = b[at..at + n].to_vec();
            let to = rng.below(b.len() + 1);
            b.splice(to..to, copy);
        }
        6 => b[at..at + n].fill(0),
        7 | 8 => {
            // A huge length: at a length field most of the time, else aligned anywhere.
            let width = [4, 8][rng.below(2)];
            let at = if !lengths.is_empty() && rng.below(4) != 0 {
                lengths[rng.below(lengths.len())]
            } else {
                at & !(width - 1)
            };
            let v = huge_value(rng, b.len());
            let at = at.min(b.len() - 1);
            put(b, at, v, width);
        }
        _ => huge_number(b, at, rng),
    }
}

/// Replaces the run of digits at or after `at` with a huge or odd decimal.
fn huge_number(b: &mut Vec<u8>, at: usize, rng: &mut Rng) {
    let Some(start) = b[at..].iter().position(u8::is_ascii_digit).map(|p| p + at) else {
        return;
    };
    let end = b[start..]
        .iter()
        .position(|c| !c.is_ascii_digit())
        .map_or(b.len(), |p| p + start);
    let text = HUGE_TEXT[rng.below(HUGE_TEXT.len())].as_bytes().to_vec();
    b.splice(start..end, text);
}
