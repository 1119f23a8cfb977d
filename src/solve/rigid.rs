//! `rigid`: closed-form least squares between seat points (stand frame) and
//! tips (robot base frame) for each robot, then composed.
//!
//! 6 DOF: Horn/Umeyama via SVD of the cross-covariance, reflection-safe.
//! Levelled 4 DOF: yaw from the 2-D Procrustes angle of the horizontal
//! components, translation from the centroids.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use super::{
    Dof, FittedRobot, Method, Observation, Solution, SolveOptions, choose_dof, compose, levelled_note, observations,
    pose_plausibility,
};
use crate::error::{Error, Result};
use crate::pose::{Pose, rot_z};
use crate::readings::Readings;

/// Iteration cap of the 3×3 SVD (it converges in a handful).
const MAX_SVD_ITERATIONS: usize = 1000;

/// Least-squares `robot_from_stand` in 6 DOF: minimises `Σ|R·q + t − p|²`.
pub fn fit_full(observations: &[Observation]) -> Option<Pose> {
    let from: Vec<Vector3<f64>> = observations.iter().map(|o| o.seat_point_stand_m).collect();
    let to: Vec<Vector3<f64>> = observations.iter().map(|o| o.tip_base_m).collect();
    fit_points(&from, &to)
}

/// The rigid transform `T` minimising `Σ|T·from_i − to_i|²` (Horn/Umeyama,
/// closed form); `None` for no points, unequal counts or a failed SVD.
pub fn fit_points(from: &[Vector3<f64>], to: &[Vector3<f64>]) -> Option<Pose> {
    if from.is_empty() || from.len() != to.len() {
        return None;
    }
    let n = from.len() as f64;
    let from_mean = from.iter().sum::<Vector3<f64>>() / n;
    let to_mean = to.iter().sum::<Vector3<f64>>() / n;
    let cross: Matrix3<f64> = from
        .iter()
        .zip(to)
        .map(|(f, t)| (f - from_mean) * (t - to_mean).transpose())
        .sum();
    let svd = cross.try_svd(true, true, f64::EPSILON, MAX_SVD_ITERATIONS)?;
    let u = svd.u?;
    let v = svd.v_t?.transpose();
    let mut correction = Matrix3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        correction[(2, 2)] = -1.0;
    }
    let rotation_matrix = v * correction * u.transpose();
    // Closed form (no iteration): the SVD's product is orthonormal.
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation_matrix));
    if !rotation.coords.iter().all(|c| c.is_finite()) {
        return None;
    }
    let translation = to_mean - rotation * from_mean;
    Some(Pose::from_parts(translation.into(), rotation))
}

/// Least-squares `robot_from_stand` in 4 DOF (`R = Rz(ψ)`): minimises `Σ|Rz(ψ)·q + t − p|²`.
pub fn fit_levelled(observations: &[Observation]) -> Pose {
    let n = observations.len() as f64;
    let q_mean = observations.iter().map(|o| o.seat_point_stand_m).sum::<Vector3<f64>>() / n;
    let p_mean = observations.iter().map(|o| o.tip_base_m).sum::<Vector3<f64>>() / n;
    let (mut sin_sum, mut cos_sum) = (0.0, 0.0);
    for o in observations {
        let q = o.seat_point_stand_m - q_mean;
        let p = o.tip_base_m - p_mean;
        sin_sum += q.x * p.y - q.y * p.x;
        cos_sum += q.x * p.x + q.y * p.y;
    }
    let rotation = rot_z(sin_sum.atan2(cos_sum));
    let translation = p_mean - rotation * q_mean;
    Pose::from_parts(translation.into(), rotation)
}

/// Fits one robot's `robot_from_stand` with the DOF its contacts allow.
pub fn fit_robot(robot: &str, observations: &[Observation], options: &SolveOptions) -> Result<(Pose, Dof)> {
    let dof = choose_dof(robot, observations, options)?;
    let pose = match dof {
        Dof::Full6 => fit_full(observations).ok_or_else(|| Error::Degenerate {
            robot: robot.to_string(),
            message: "the SVD of the contact cross-covariance failed".to_string(),
        })?,
        Dof::Levelled4 => fit_levelled(observations),
    };
    Ok((pose, dof))
}

/// `rigid` on a readings file.
pub fn solve(readings: &Readings, options: &SolveOptions) -> Result<Solution> {
    let mut notes = Vec::new();
    let mut fitted = Vec::new();
    for robot in readings.robots.keys() {
        let observations = observations(readings, robot)?;
        let (robot_from_stand, dof) = fit_robot(robot, &observations, options)?;
        if dof == Dof::Levelled4 {
            notes.push(levelled_note(robot, observations.len(), options.assume_levelled));
        }
        fitted.push(FittedRobot {
            robot: robot.clone(),
            plausibility: pose_plausibility(robot, &robot_from_stand, dof, &observations),
            robot_from_stand,
            dof,
            covariance: None,
            observations,
        });
    }
    compose(readings, Method::Rigid, &fitted, notes, Vec::new())
}
