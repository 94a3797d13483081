//! The one chunk driver of every pass (kick-drift, force-kick, list build): the active
//! slots cut into chunks of [`CHUNK`], each chunk's slices of the arrays a pass writes
//! handed to the pass's [`ChunkBody`] with the chunk's index, one result per chunk
//! written in chunk order, serially for small worlds and on rayon's pool otherwise.
//! The instruction-set dispatch ([`Isa`]) is here too, so a pass is plain code.
//!
//! Each chunk writes only its own slices and its own result, so the bits do not
//! depend on the thread count or the schedule.

use super::cpu::Isa;
use super::{CHUNK, SERIAL_BELOW};

/// The slices a pass hands out per chunk: a slice, a row-major table of rows of
/// fixed width ([`Rows`]), or a tuple of them, all cut at the same slot.
pub(super) trait Parts: Send + Sized {
    /// The first `mid` slots, and the rest.
    fn split_at(self, mid: usize) -> (Self, Self);
}

impl<T: Send> Parts for &mut [T] {
    #[inline(always)]
    fn split_at(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

impl<T: Sync> Parts for &[T] {
    #[inline(always)]
    fn split_at(self, mid: usize) -> (Self, Self) {
        <[T]>::split_at(self, mid)
    }
}

/// Rows of `width` entries per slot, one after the other.
pub(super) struct Rows<'a, T> {
    pub(super) data: &'a mut [T],
    pub(super) width: usize,
}

impl<T: Send> Parts for Rows<'_, T> {
    #[inline(always)]
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a, b) = self.data.split_at_mut(mid * self.width);
        let width = self.width;
        (Rows { data: a, width }, Rows { data: b, width })
    }
}

macro_rules! tuple_parts {
    ($($p:ident),+) => {
        impl<$($p: Parts),+> Parts for ($($p,)+) {
            #[inline(always)]
            #[allow(non_snake_case)]
            fn split_at(self, mid: usize) -> (Self, Self) {
                let ($($p,)+) = self;
                $(let $p = $p.split_at(mid);)+
                (($($p.0,)+), ($($p.1,)+))
            }
        }
    };
}
tuple_parts!(A, B);
tuple_parts!(A, B, C);
tuple_parts!(A, B, C, D);
tuple_parts!(A, B, C, D, E);

/// One pass's work on one chunk.
pub(super) trait ChunkBody<P>: Sync {
    type Out: Send;
    /// The pass over chunk `c` (slots `c * CHUNK ..`), whose slices are `parts`.
    /// Implementations are `#[inline(always)]`, so that the x86-64-v3 compilation
    /// below compiles the pass itself.
    fn chunk(&self, c: usize, parts: P) -> Self::Out;
}

/// Runs `body` over the `n` slots `parts` holds, chunk by chunk, chunk c's result into
/// `out[c]` (`out` has `n.div_ceil(CHUNK)` entries), in the compilation `isa` picks.
pub(super) fn for_each_chunk<P: Parts, B: ChunkBody<P>>(
    isa: Isa,
    n: usize,
    parts: P,
    out: &mut [B::Out],
    body: &B,
) {
    debug_assert_eq!(out.len(), n.div_ceil(CHUNK));
    if n <= SERIAL_BELOW {
        let mut rest = parts;
        for (c, o) in out.iter_mut().enumerate() {
            let (head, tail) = rest.split_at(CHUNK.min(n - c * CHUNK));
            *o = run(isa, c, head, body);
            rest = tail;
        }
    } else {
        split(isa, 0, parts, out, body);
    }
}

/// Halves the chunks until one is left, the halves on rayon's pool.
fn split<P: Parts, B: ChunkBody<P>>(isa: Isa, c0: usize, parts: P, out: &mut [B::Out], body: &B) {
    if out.len() <= 1 {
        if let Some(o) = out.first_mut() {
            *o = run(isa, c0, parts, body);
        }
        return;
    }
    let half = out.len() / 2;
    let (pa, pb) = parts.split_at(half * CHUNK);
    let (oa, ob) = out.split_at_mut(half);
    rayon::join(
        || split(isa, c0, pa, oa, body),
        || split(isa, c0 + half, pb, ob, body),
    );
}

/// One chunk in the compilation `isa` picks.
#[inline(always)]
fn run<P, B: ChunkBody<P>>(isa: Isa, c: usize, parts: P, body: &B) -> B::Out {
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::V3 {
        // SAFETY: Isa::V3 is only detected on a CPU with every feature run_v3 enables.
        return unsafe { run_v3(c, parts, body) };
    }
    let _ = isa;
    body.chunk(c, parts)
}

/// [`ChunkBody::chunk`] compiled for x86-64-v3: the one list of the features
/// [`Isa::V3`] stands for besides `cpu::has_v3`'s check, which must name the same.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
unsafe fn run_v3<P, B: ChunkBody<P>>(c: usize, parts: P, body: &B) -> B::Out {
    body.chunk(c, parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Fill;
    impl ChunkBody<(&mut [usize], &[usize])> for Fill {
        type Out = usize;
        #[inline(always)]
        fn chunk(&self, c: usize, (a, b): (&mut [usize], &[usize])) -> usize {
            for (k, (x, y)) in a.iter_mut().zip(b).enumerate() {
                *x = c * CHUNK + k + y;
            }
            a.len()
        }
    }

    /// Serial and parallel sizes, with a short last chunk: every slot visited once
    /// with its own index, each chunk's result in its place.
    #[test]
    fn every_slot_once_in_its_chunk() {
        for n in [0, 1, CHUNK, SERIAL_BELOW + 7, 9 * CHUNK + 3] {
            let mut a = vec![0usize; n];
            let b = vec![1usize; n];
            let mut out = vec![0usize; n.div_ceil(CHUNK)];
            for_each_chunk(Isa::detect(), n, (&mut a[..], &b[..]), &mut out, &Fill);
            assert!(a.iter().enumerate().all(|(k, &x)| x == k + 1));
            assert_eq!(out.iter().sum::<usize>(), n);
            assert!(out.iter().rev().skip(1).all(|&l| l == CHUNK));
        }
    }
}
