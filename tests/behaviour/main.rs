//! basecal's behaviour tests: one module per behaviour, linked into one test
//! binary (each binary links the whole dependency tree, Rerun included, so
//! sixteen binaries cost minutes of linking). Run one behaviour with
//! `cargo test --test behaviour <module>::`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

mod arm_servos;
mod bad_readings;
mod bag_sigma_from_data;
mod ball_in_cone;
mod budget;
mod calibrated_studies;
mod cli;
mod compliant_stand;
mod design;
mod episode_bound;
mod euler_angles;
mod file_safety;
mod fk_cli;
mod formats_contract;
mod fuzz_inputs;
mod hostile_input;
mod kinematic_calibration;
mod kinematics;
mod ml_uncertainty;
mod module_graph;
mod names_and_escaping;
mod paper_golden;
mod paper_readings_files;
mod parking;
mod pendant_units;
mod plan;
mod readings_corners;
mod readme_quick_start;
#[cfg(feature = "rerun")]
mod recording;
#[cfg(feature = "rerun")]
mod recording_labels;
#[cfg(feature = "rerun")]
mod recording_layout;
mod ros_bags;
mod scene_files;
mod settle_convergence;
mod shard_identity;
mod slurm_script;
mod solver_recovery;
#[cfg(feature = "sqlite")]
mod sqlite_bags;
mod static_friction;
mod study_inputs;
mod sweep;
mod sweep_resume;
mod twin_episodes;
mod unphysical_inertia;
mod ur_kinematics_file;
mod urdf_errors;
mod wrist_force;
