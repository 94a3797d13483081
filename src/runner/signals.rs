//! SIGTERM, SIGINT and SIGUSR1: save the impacts in flight, checkpoint, exit.
//!
//! The handlers only record the signal. A running impact looks at [`Stop::requested`]
//! every few hundred steps, saves its state and stops; a shard looks before each
//! impact. A watchdog thread gives the run [`GRACE`] to stop by itself and then exits
//! the process (the backstop for bed preparation, which has no state file yet: what it
//! had done is redone on resume, exactly as after SIGKILL), so the exit comes within
//! 5 s of the signal. A second signal exits at once.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use signal_hook::consts::{SIGINT, SIGTERM, SIGUSR1};

/// Exit status of a run stopped by a signal after checkpointing (resume by re-running).
pub const EXIT_INTERRUPTED: u8 = 3;

/// How long the impacts in flight may take to finish after a signal.
pub const GRACE: Duration = Duration::from_secs(4);

/// The signal received, if any (shared with the handlers).
#[derive(Clone, Debug)]
pub struct Stop {
    /// What the handlers write: the number of the latest signal.
    raw: Arc<AtomicUsize>,
    /// The first signal, once the watchdog has seen it.
    first: Arc<AtomicUsize>,
}

/// The name of a signal number the runner handles.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        SIGTERM => "SIGTERM",
        SIGINT => "SIGINT",
        SIGUSR1 => "SIGUSR1",
        _ => "a signal",
    }
}

impl Stop {
    /// A flag no handler sets (for library use and tests).
    pub fn never() -> Stop {
        Stop {
            raw: Arc::new(AtomicUsize::new(0)),
            first: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Installs the handlers for SIGTERM, SIGINT and SIGUSR1.
    pub fn install() -> std::io::Result<Stop> {
        let stop = Stop::never();
        for sig in [SIGTERM, SIGINT, SIGUSR1] {
            signal_hook::flag::register_usize(sig, Arc::clone(&stop.raw), sig as usize)?;
        }
        Ok(stop)
    }

    /// The signal received, if any.
    pub fn requested(&self) -> Option<i32> {
        match self.first.load(Ordering::SeqCst) {
            0 => match self.raw.load(Ordering::SeqCst) {
                0 => None,
                s => Some(s as i32),
            },
            s => Some(s as i32),
        }
    }

    /// Starts the watchdog: once a signal has come, it waits [`GRACE`] for the run to
    /// stop by itself, then calls `on_timeout` (which prints) and exits with
    /// [`EXIT_INTERRUPTED`]. A second signal while waiting exits at once.
    pub fn watchdog(&self, on_timeout: impl Fn(i32) + Send + 'static) {
        let (raw, first) = (Arc::clone(&self.raw), Arc::clone(&self.first));
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(20));
            let sig = raw.load(Ordering::SeqCst);
            if sig == 0 {
                continue;
            }
            first.store(sig, Ordering::SeqCst);
            raw.store(0, Ordering::SeqCst);
            let since = Instant::now();
            while since.elapsed() < GRACE && raw.load(Ordering::SeqCst) == 0 {
                std::thread::sleep(Duration::from_millis(20));
            }
            on_timeout(sig as i32);
            std::process::exit(i32::from(EXIT_INTERRUPTED));
        });
    }
}
