//! basecal: locate one robot's base in another's through a calibration stand.
//!
//! Data flow: readings (from a real stand or the twin) → [`readings::Readings`]
//! (validated, robots loaded from URDF) → [`solve::solve`] (`paper`, `rigid`,
//! `ml`) → [`solve::Solution`] → [`report`] (text, JSON, URDF, ROS 2).
//! See ARCHITECTURE.md.

pub mod bag;
pub mod episode;
pub mod error;
pub mod files;
pub mod names;
pub mod paper;
pub mod pose;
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
pub mod sweep_command;
pub mod synthetic;
pub mod twin;

pub use error::{Error, Result};
