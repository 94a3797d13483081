//! A counting global allocator: while a thread has armed it, every allocation that
//! thread makes is added to its live total, its peak and its largest single request,
//! so a mutant that makes a reader allocate more than the bound fails, not the machine.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, RefCell};
use std::sync::atomic::{AtomicUsize, Ordering};

thread_local! {
    /// The mutant this thread reads, for the message of an allocation over [`LIMIT`]
    /// (set before counting is armed, so the allocator never initialises it).
    pub static CURRENT: RefCell<String> = const { RefCell::new(String::new()) };
}

/// A single armed request above this many bytes ends the process at once, naming
/// [`CURRENT`]: granting it could take the machine down before the mutant returns.
pub static LIMIT: AtomicUsize = AtomicUsize::new(usize::MAX);

/// The system allocator, counting per thread.
pub struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static LIVE: Cell<usize> = const { Cell::new(0) };
    static PEAK: Cell<usize> = const { Cell::new(0) };
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

/// What one armed stretch allocated: the peak of live bytes above where it started
/// and the largest single request.
#[derive(Clone, Copy, Debug)]
pub struct Usage {
    pub peak: usize,
    pub largest: usize,
}

fn grew(bytes: usize) {
    // `try_with`: the allocator also runs while thread locals are torn down.
    let _ = ARMED.try_with(|armed| {
        if armed.get() {
            if bytes > LIMIT.load(Ordering::Relaxed) {
                refuse(bytes);
            }
            LARGEST.with(|l| l.set(l.get().max(bytes)));
            LIVE.with(|live| {
                let now = live.get() + bytes;
                live.set(now);
                PEAK.with(|p| p.set(p.get().max(now)));
            });
        }
    });
}

/// Writes which mutant asked for `bytes` and aborts; then, disarmed, where it asked
/// (allocating again from inside the allocator is safe: `System` holds no lock here).
fn refuse(bytes: usize) -> ! {
    let mut line = *b"fuzz: an allocation of 0x0000000000000000 bytes, over the bound, by ";
    let hex = b"0123456789abcdef";
    for i in 0..16 {
        line[25 + i] = hex[(bytes >> (60 - 4 * i)) & 15];
    }
    let write = |b: &[u8]| {
        // SAFETY: writes an initialised buffer to stderr.
        unsafe { libc::write(2, b.as_ptr().cast(), b.len()) };
    };
    write(&line);
    let _ = CURRENT.try_with(|c| {
        if let Ok(label) = c.try_borrow() {
            write(label.as_bytes());
        }
    });
    write(b"\n");
    let _ = ARMED.try_with(|a| a.set(false));
    eprintln!("{}", std::backtrace::Backtrace::force_capture());
    std::process::abort();
}

fn shrank(bytes: usize) {
    let _ = ARMED.try_with(|armed| {
        if armed.get() {
            // Memory allocated before arming may be freed while armed.
            LIVE.with(|live| live.set(live.get().saturating_sub(bytes)));
        }
    });
}

// SAFETY: every call is forwarded to `System` unchanged; the counting touches only
// const-initialised thread locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grew(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        grew(layout.size());
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        shrank(layout.size());
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        shrank(layout.size());
        grew(new_size);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` with this thread's counting armed and returns what it allocated.
pub fn measure<T>(f: impl FnOnce() -> T) -> (T, Usage) {
    LIVE.with(|c| c.set(0));
    PEAK.with(|c| c.set(0));
    LARGEST.with(|c| c.set(0));
    ARMED.with(|a| a.set(true));
    let out = f();
    ARMED.with(|a| a.set(false));
    let usage = Usage {
        peak: PEAK.with(Cell::get),
        largest: LARGEST.with(Cell::get),
    };
    (out, usage)
}
