//! The thread pool the time step runs on.
//!
//! A parallel loop started from a thread outside rayon's pool is handed to the pool and waited
//! for: a few microseconds of latency per loop, and a step has dozens of loops (the PPE's
//! preconditioner alone has several per CG iteration on every multigrid level). So a step
//! moves onto a pool thread once, and its loops start there directly. Measured back to back on
//! the 2.25·10⁴-particle dam break of benches/compare, 52 steps on one thread: 9.1 s instead of
//! 12.5 s with IC(0), 6.5 s instead of 9.6 s with AMG; on two threads 4.1 s instead of 5.6 s.

use std::sync::OnceLock;

use rayon::{ThreadPool, ThreadPoolBuilder};

/// rayon's own default: RAYON_NUM_THREADS, or one thread per core.
static POOL: OnceLock<Option<ThreadPool>> = OnceLock::new();

/// Runs `f` on a thread of a rayon pool: the caller's pool if it is on one (so a pool of a
/// chosen size, as the thread-count tests build, is kept), else the solver's own.
pub fn install<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    if rayon::current_thread_index().is_some() {
        return f();
    }
    match POOL.get_or_init(|| ThreadPoolBuilder::new().thread_name(|i| format!("cmps-{i}")).build().ok()) {
        Some(pool) => pool.install(f),
        None => f(),
    }
}
