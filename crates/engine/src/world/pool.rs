//! The worker pool a world is stepped in.
//!
//! Each step hands its passes to rayon. Called from a thread outside the pool, every
//! pass is a hand-off to the pool's workers and back (two futex waits a step, thousands
//! a second); called from inside the pool, the calling thread is a worker and takes
//! its share of the work itself. So every loop that steps a world runs whole inside
//! [`in_pool`].

/// A pool of worker threads could not be started.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct PoolError(#[from] rayon::ThreadPoolBuildError);

/// Runs `op` inside a new pool of `threads` worker threads (named `splash-<i>`) and
/// returns its result; `threads == 0` takes rayon's default (`RAYON_NUM_THREADS`, else
/// one per core). A loop that steps a [`World`](super::World) runs whole inside it: a
/// step called from outside a pool hands each of its passes to the workers and waits.
pub fn in_pool<R: Send>(threads: usize, op: impl FnOnce() -> R + Send) -> Result<R, PoolError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("splash-{i}"))
        .build()?;
    Ok(pool.install(op))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_on_a_worker_of_a_pool_of_the_asked_size() {
        let (threads, on_worker) = in_pool(3, || {
            (
                rayon::current_num_threads(),
                rayon::current_thread_index().is_some(),
            )
        })
        .unwrap();
        assert_eq!((threads, on_worker), (3, true));
    }
}
