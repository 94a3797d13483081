//! CPU clocks: what an impact costs on the machine that ran it (never part of a
//! record: the same impact costs other seconds on another machine or another day).

/// Seconds of CPU used by this process so far (every thread), or `None` where the
/// clock is not available.
pub fn process_cpu_seconds() -> Option<f64> {
    cpu_seconds(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// Seconds of CPU used by the calling thread so far, or `None` where the clock is not
/// available. A runner thread steps one impact at a time, so the difference over an
/// impact is its cost; while it waits inside a parallel pass it may also run chunks of
/// another thread's impact, so with several threads the figure is approximate (the
/// sum over a run's impacts is still the run's CPU).
pub fn thread_cpu_seconds() -> Option<f64> {
    cpu_seconds(libc::CLOCK_THREAD_CPUTIME_ID)
}

fn cpu_seconds(clock: libc::clockid_t) -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; clock_gettime only writes into it.
    let rc = unsafe { libc::clock_gettime(clock, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Spins until the thread clock has advanced; the process clock must have advanced
    /// at least as far (it counts this thread too).
    #[test]
    fn the_thread_clock_advances_with_work_and_the_process_clock_with_it() {
        let (p0, t0) = (
            process_cpu_seconds().unwrap(),
            thread_cpu_seconds().unwrap(),
        );
        let mut x = 0u64;
        while thread_cpu_seconds().unwrap() - t0 < 0.01 {
            x = x.wrapping_add(std::hint::black_box(1));
        }
        let (p1, t1) = (
            process_cpu_seconds().unwrap(),
            thread_cpu_seconds().unwrap(),
        );
        assert!(x > 0);
        // Both clocks count in nanoseconds; the process's includes this thread's 10 ms.
        assert!(
            p1 - p0 >= (t1 - t0) - 1e-6,
            "process {} thread {}",
            p1 - p0,
            t1 - t0
        );
    }
}
