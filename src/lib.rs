//! covtune: tune the tracking PID of a coverage robot on a simulated coverage run.
//!
//! The core is a one-way pipeline, `map -> plan -> interp -> control -> robot`, wired by [`sim`],
//! observed by [`metrics`] and [`record`], configured by [`preset`]. It is deterministic: an
//! integer microsecond clock, seeded noise, no wall-clock time.

pub mod geom;
pub mod map;
pub mod metrics;
pub mod record;
pub mod trace;
