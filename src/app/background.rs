//! Work on a thread of its own (a sweep, a tune) whose result the panel collects once it is
//! done, polling every frame: the UI never waits on it.

/// One piece of background work and its result.
pub struct Background<T> {
    name: &'static str,
    handle: std::thread::JoinHandle<Result<T, String>>,
}

impl<T: Send + 'static> Background<T> {
    /// Starts `work` on a thread named `covtune-{name}`.
    pub fn spawn(
        name: &'static str,
        work: impl FnOnce() -> Result<T, String> + Send + 'static,
    ) -> Result<Self, String> {
        std::thread::Builder::new()
            .name(format!("covtune-{name}"))
            .spawn(work)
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
