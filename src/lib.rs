//! covtune's front ends over the simulation core (crate `covtune-core`): the command line
//! (`src/main.rs`) and the desktop tuning app ([`app`], feature `viewer`), which embeds the
//! Rerun viewer fed by the recorder of crate `covtune-rerun`.

pub mod app;
pub mod replay;
