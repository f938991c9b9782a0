//! covtune's simulation core: tune the tracking PID of a coverage robot on a simulated
//! coverage run.
//!
//! A one-way pipeline, `map -> plan -> interp -> control -> robot`, wired by [`sim`] (the only
//! owner of the clock), set up from a [`preset`] by [`setup`], observed by [`metrics`] (and, in
//! the crate `covtune-rerun`, by the Rerun recorder). It is deterministic: an integer
//! microsecond clock, seeded noise, no wall-clock time. This crate knows no UI, no viewer and
//! no recording format: the app and the CLI (crate `covtune`) are front ends over it.
//!
//! Frames and units: see [`geom`]. Every physical field documents its unit.

#![warn(missing_docs)]

pub mod atomic;
pub mod check;
pub mod compare;
pub mod control;
pub mod costmap;
pub mod fit;
pub mod geom;
pub mod interp;
pub mod map;
pub mod metrics;
pub mod pathfile;
pub mod plan;
pub mod preset;
mod raster;
pub mod robot;
pub mod rosparams;
pub mod rostime;
pub mod setup;
pub mod sim;
pub mod sweep;
pub mod threads;
pub mod trace;
pub mod track;
pub mod tune;
