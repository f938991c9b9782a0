//! covtune: tune the tracking PID of a coverage robot on a simulated coverage run.
//!
//! The core is a one-way pipeline, `map -> plan -> interp -> control -> robot`, wired by [`sim`],
//! observed by [`metrics`] and [`record`], configured by [`preset`]. It is deterministic: an
//! integer microsecond clock, seeded noise, no wall-clock time.

#[cfg(feature = "viewer")]
pub mod app;
pub mod control;
pub mod geom;
pub mod interp;
pub mod map;
pub mod metrics;
pub mod pathfile;
pub mod plan;
pub mod preset;
pub mod record;
pub mod robot;
pub mod sim;
pub mod trace;
