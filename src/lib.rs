//! basecal: locate one robot's base in another's through a calibration stand.
//!
//! Data flow: readings (from a real stand or the twin) → [`readings::Readings`]
//! (validated, robots loaded from URDF) → [`solve::solve`] (`paper`, `rigid`,
//! `ml`) → [`solve::Solution`] → [`report`] (text, JSON, URDF, ROS 2).
//! The CLI's commands are [`commands`]. See ARCHITECTURE.md.

pub mod bag;
pub mod commands;
pub mod error;
pub mod files;
#[doc(hidden)]
pub mod fixtures;
pub mod names;
pub mod output;
pub mod pose;
pub mod problem;
pub mod readings;
#[cfg(feature = "rerun")]
pub mod record;
/// Rerun recordings: not in this build (cargo feature `rerun` off); requests are refused.
#[cfg(not(feature = "rerun"))]
#[path = "record_off.rs"]
pub mod record;
pub mod report;
pub mod robot;
pub mod scene;
pub mod sensors;
pub mod solve;
pub mod stand;
pub mod study;
pub mod twin;

pub use error::{Error, Result};
