//! Work on a thread of its own (a sweep, a tune) whose result the panel collects once it is
//! done, polling every frame: the UI never waits on it. The work runs on a pool of one thread
//! fewer than the machine's cores (at least one), every one of its threads at a lower
//! scheduling priority ([`lower_priority`]), so that the UI, the simulation and the viewer keep
//! a core however much the background work asks for.

use std::sync::OnceLock;

/// The nice value the app's background threads run at (the UI's stays 0).
pub const BACKGROUND_NICE: i32 = 10;

/// Lowers the calling thread's scheduling priority to [`BACKGROUND_NICE`] (Linux: the nice
/// value is a thread's own). A platform without it runs the thread as it is.
pub fn lower_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority has no memory effects; who = 0 is the calling thread on Linux.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, BACKGROUND_NICE);
    }
}

/// How many threads the background pool has: one fewer than the cores covtune may use, at
/// least one.
pub fn pool_threads(cores: usize) -> usize {
    cores.saturating_sub(1).max(1)
}

/// The background work's pool, made on first use.
fn pool() -> Result<&'static rayon::ThreadPool, String> {
    static POOL: OnceLock<Result<rayon::ThreadPool, String>> = OnceLock::new();
    POOL.get_or_init(|| {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        rayon::ThreadPoolBuilder::new()
            .num_threads(pool_threads(cores))
            .thread_name(|i| format!("covtune-work-{i}"))
            .start_handler(|_| lower_priority())
            .build()
            .map_err(|e| format!("cannot start the background pool: {e}"))
    })
    .as_ref()
    .map_err(Clone::clone)
}

/// One piece of background work and its result.
pub struct Background<T> {
    name: &'static str,
    handle: std::thread::JoinHandle<Result<T, String>>,
}

impl<T: Send + 'static> Background<T> {
    /// Starts `work` on a thread named `covtune-{name}` (its parallel parts on the background
    /// pool), at the background priority.
    pub fn spawn(
        name: &'static str,
        work: impl FnOnce() -> Result<T, String> + Send + 'static,
    ) -> Result<Self, String> {
        let pool = pool()?;
        std::thread::Builder::new()
            .name(format!("covtune-{name}"))
            .spawn(move || {
                lower_priority();
                pool.install(work)
            })
            .map(|handle| Self { name, handle })
            .map_err(|e| format!("cannot start the {name} thread: {e}"))
    }

    /// Whether the work has ended.
    pub fn is_finished(&self) -> bool {
        self.handle.is_finished()
    }

    /// Its result (waiting for it if it has not ended); a panic is an error naming the work.
    pub fn join(self) -> Result<T, String> {
        let name = self.name;
        self.handle
            .join()
            .unwrap_or_else(|_| Err(format!("the {name} thread panicked")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pool_leaves_the_ui_a_core_and_never_has_none() {
        assert_eq!(pool_threads(1), 1);
        assert_eq!(pool_threads(2), 1);
        assert_eq!(pool_threads(8), 7);
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn background_work_runs_at_the_background_priority() {
        // The nice value of the thread the work runs on, and of a pool thread.
        fn nice() -> i32 {
            // SAFETY: getpriority has no memory effects; who = 0 is the calling thread.
            unsafe { libc::getpriority(libc::PRIO_PROCESS, 0) }
        }
        let before = nice();
        let job = Background::spawn("test", || {
            let pool_nice = rayon::join(nice, nice);
            Ok((nice(), pool_nice))
        })
        .unwrap();
        let (own, (a, b)) = job.join().unwrap();
        assert!(own >= BACKGROUND_NICE, "{own}");
        assert!(a >= BACKGROUND_NICE && b >= BACKGROUND_NICE, "{a} {b}");
        // The spawning (UI) thread keeps its own.
        assert_eq!(nice(), before);
    }
}
