//! The desktop tuning app: one window with the control panel on the left and the embedded
//! Rerun viewer in the rest, fed in-process from the running simulation. A thin front end: the
//! simulation runs in `session::Worker` off the UI thread, the what-if preview in
//! `preview::Previewer`; nothing here computes control or planning.
//!
//! [`options`] parse in every build; the app itself needs the feature `viewer`.

#[cfg(feature = "viewer")]
mod background;
pub mod options;
#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(feature = "viewer")]
pub mod preview;
#[cfg(feature = "viewer")]
pub mod session;
#[cfg(feature = "viewer")]
pub mod sweep;
#[cfg(feature = "viewer")]
pub mod tune;
#[cfg(feature = "viewer")]
pub mod view;
#[cfg(feature = "viewer")]
mod window;

#[cfg(feature = "viewer")]
pub use window::run;
