//! The lab: experiment harnesses that measure the engine but are not part of a sweep.
//! (Speed against error is a sweep: a job's `[[setting]]` tables, tabulated by
//! `splash-tools compare RUN --baseline NAME`.) [`crosscheck`] runs the same impact as LAMMPS, [`mod@bench`] times the kernel and
//! [`memory`] reads the process's peak resident memory.

pub mod bench;
pub mod crosscheck;
pub mod memory;

/// The median of `xs` (the mean of the middle two for an even count; NaN for none),
/// sorting `xs` in place: what every table of the lab quotes.
pub(crate) fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    match xs.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => xs[n / 2],
        n => 0.5 * (xs[n / 2 - 1] + xs[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_even_and_no_values() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }
}
