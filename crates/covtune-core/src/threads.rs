//! How many threads a many-run command (sweep, tune, compare, study, `bench --sweep`) runs on:
//! the number it was given. Beside the pipeline: the front ends ask it once, before the first
//! run, and size rayon's pool with it.
//!
//! In order: an explicit `--threads N`; else Slurm's `SLURM_CPUS_PER_TASK` (set when a job
//! asks for `--cpus-per-task`); else what the operating system lets the process use,
//! `std::thread::available_parallelism()`, which on Linux is the affinity mask
//! (`sched_getaffinity`: `taskset`, cpusets) capped by the cgroup CPU quota (a container's
//! `--cpus`, Kubernetes' CPU limit), rounded down and at least 1.

use std::fmt;
use std::num::NonZeroUsize;

/// The environment variable Slurm sets to a job's `--cpus-per-task`.
pub const SLURM_CPUS_PER_TASK: &str = "SLURM_CPUS_PER_TASK";

/// Where the number of threads came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// The command line's `--threads`.
    Flag,
    /// `SLURM_CPUS_PER_TASK`, with its text as set.
    Slurm(String),
    /// `available_parallelism()`: the CPUs this process may use.
    Available,
    /// `available_parallelism()` failed (with its error): one thread.
    Unknown(String),
}

/// How many threads to run on, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Threads {
    /// The number of threads, at least 1.
    pub count: NonZeroUsize,
    /// Where it came from.
    pub source: Source,
}

/// A `SLURM_CPUS_PER_TASK` that is not a positive integer.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{SLURM_CPUS_PER_TASK}={value:?}: expected a positive integer (the CPUs Slurm gave each \
     task); unset it or give --threads N"
)]
pub struct ThreadsError {
    /// The variable's text.
    pub value: String,
}

impl Threads {
    /// The number of threads from the flag, else the environment (`env` looks a variable up),
    /// else `detected` (what `available_parallelism()` returned).
    pub fn resolve(
        flag: Option<NonZeroUsize>,
        env: impl Fn(&str) -> Option<String>,
        detected: std::io::Result<NonZeroUsize>,
    ) -> Result<Threads, ThreadsError> {
        if let Some(count) = flag {
            return Ok(Threads {
                count,
                source: Source::Flag,
            });
        }
        if let Some(value) = env(SLURM_CPUS_PER_TASK) {
            // Slurm writes a plain decimal number; anything else is a broken environment.
            let count = value.parse::<NonZeroUsize>().map_err(|_| ThreadsError {
                value: value.clone(),
            })?;
            return Ok(Threads {
                count,
                source: Source::Slurm(value),
            });
        }
        Ok(match detected {
            Ok(count) => Threads {
                count,
                source: Source::Available,
            },
            Err(e) => Threads {
                count: NonZeroUsize::MIN,
                source: Source::Unknown(e.to_string()),
            },
        })
    }

    /// [`Threads::resolve`] for this process: its environment and its CPUs.
    pub fn of_process(flag: Option<NonZeroUsize>) -> Result<Threads, ThreadsError> {
        Threads::resolve(
            flag,
            |name| std::env::var(name).ok(),
            std::thread::available_parallelism(),
        )
    }
}

impl fmt::Display for Threads {
    /// `1 thread (SLURM_CPUS_PER_TASK=1)`, `4 threads (--threads 4)`, `2 threads (the CPUs
    /// available to this process)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.count.get();
        write!(f, "{n} thread{}", if n == 1 { "" } else { "s" })?;
        match &self.source {
            Source::Flag => write!(f, " (--threads {n})"),
            Source::Slurm(value) => write!(f, " ({SLURM_CPUS_PER_TASK}={value})"),
            Source::Available => write!(f, " (the CPUs available to this process)"),
            Source::Unknown(e) => write!(f, " (the CPUs available are unknown: {e})"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn n(count: usize) -> NonZeroUsize {
        NonZeroUsize::new(count).unwrap()
    }

    fn slurm(value: &'static str) -> impl Fn(&str) -> Option<String> {
        move |name| (name == SLURM_CPUS_PER_TASK).then(|| value.to_owned())
    }

    fn unset(_: &str) -> Option<String> {
        None
    }

    #[test]
    fn the_flag_wins_over_slurm_and_the_detected_cpus() {
        let t = Threads::resolve(Some(n(3)), slurm("1"), Ok(n(8))).unwrap();
        assert_eq!((t.count, &t.source), (n(3), &Source::Flag));
        assert_eq!(t.to_string(), "3 threads (--threads 3)");
        // Even a broken Slurm variable does not matter when the flag is given.
        let t = Threads::resolve(Some(n(1)), slurm("x"), Ok(n(8))).unwrap();
        assert_eq!(t.to_string(), "1 thread (--threads 1)");
    }

    #[test]
    fn slurm_cpus_per_task_wins_over_the_detected_cpus() {
        let t = Threads::resolve(None, slurm("1"), Ok(n(8))).unwrap();
        assert_eq!(t.count, n(1));
        assert_eq!(t.to_string(), "1 thread (SLURM_CPUS_PER_TASK=1)");
        let t = Threads::resolve(None, slurm("16"), Ok(n(2))).unwrap();
        assert_eq!(t.count, n(16));
    }

    #[test]
    fn a_slurm_value_that_is_not_a_positive_integer_is_an_error_naming_it() {
        for bad in ["0", "-2", "two", "", "2 ", "1.5"] {
            let e = Threads::resolve(None, slurm(bad), Ok(n(8))).unwrap_err();
            assert_eq!(e.value, bad);
            let text = e.to_string();
            assert!(
                text.starts_with(&format!(
                    "SLURM_CPUS_PER_TASK={bad:?}: expected a positive integer"
                )),
                "{text}"
            );
        }
    }

    #[test]
    fn without_flag_or_slurm_the_detected_cpus_are_used() {
        let t = Threads::resolve(None, unset, Ok(n(6))).unwrap();
        assert_eq!((t.count, &t.source), (n(6), &Source::Available));
        assert_eq!(
            t.to_string(),
            "6 threads (the CPUs available to this process)"
        );
    }

    #[test]
    fn cpus_that_cannot_be_detected_give_one_thread_and_say_why() {
        let e = std::io::Error::other("no /proc");
        let t = Threads::resolve(None, unset, Err(e)).unwrap();
        assert_eq!(t.count, n(1));
        assert_eq!(
            t.to_string(),
            "1 thread (the CPUs available are unknown: no /proc)"
        );
    }
}
