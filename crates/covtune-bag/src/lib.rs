//! Read robot logs: ROS 1 bags, ROS 2 SQLite bags and MCAP files.

#![warn(missing_docs)]

pub mod builtin;
pub mod decode;
pub mod schema;
pub mod value;
