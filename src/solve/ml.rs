//! `ml`: maximum likelihood over each robot's `robot_from_stand` in the raw
//! measurement space.
//!
//! Residual per contact: `r_i = robot_from_stand·q(s, θ, L) − tip`. Its
//! covariance `C_i = R·Σ_q·Rᵀ + J_fk·Σ_joints·J_fkᵀ + σ_seat²·I` carries the
//! stand sensors (through `∂q/∂(s, θ, L)`), the joint readings (through the
//! FK Jacobian) and the seating repeatability. Gauss-Newton minimises
//! `Σ r_iᵀ C_i⁻¹ r_i` (weights refreshed each iteration, as `R` changes);
//! the inverse of the normal matrix is the parameters' covariance, which is
//! propagated through `reference_from_robot = reference_from_stand ·
//! inverse(robot_from_stand)`.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::kinematics::{Calibration, has_joint_readings};
use super::{
    Dof, Method, Observation, PoseStd, Solution, SolveOptions, TransformEstimate, levelled_note, observations,
    parameter_jacobian, perturb, residual, rigid,
};
use crate::error::{Error, Result};
use crate::pose::{Pose, skew};
use crate::readings::Readings;

pub use super::IMPLAUSIBLE_P;

const MAX_ITERATIONS: usize = 50;
/// A Gauss-Newton step shorter than this (m and rad mixed) ends the iteration.
const STEP_TOLERANCE: f64 = 1e-12;
/// A relative χ² improvement below this ends the iteration.
const CHI2_TOLERANCE: f64 = 1e-10;

/// The ML fit of one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotFit {
    /// The robot.
    pub robot: String,
    /// Estimated `robot_from_stand`.
    pub robot_from_stand: Pose,
    /// 4 or 6 parameters (see [`perturb`] for their meaning).
    pub dof: Dof,
    /// Covariance of the parameters, n×n.
    pub covariance: DMatrix<f64>,
    /// `Σ r_iᵀ C_i⁻¹ r_i` at the optimum.
    pub chi2: f64,
    /// `3·contacts − parameters`.
    pub residual_dof: usize,
    /// Per contact: (index in the file, Mahalanobis distance `sqrt(r_iᵀ C_i⁻¹ r_i)`).
    pub contact_residuals: Vec<(usize, f64)>,
    /// Residual vectors, m, in contact order.
    pub residuals_m: Vec<Vector3<f64>>,
}

/// The residual's Jacobian with respect to the perturbation of [`perturb`], 3×n.
pub fn residual_jacobian(robot_from_stand: &Pose, dof: Dof, observation: &Observation) -> DMatrix<f64> {
    let rotation = robot_from_stand.rotation;
    let q = observation.seat_point_stand_m;
    let mut jacobian = DMatrix::zeros(3, dof.count());
    jacobian.view_mut((0, 0), (3, 3)).copy_from(&Matrix3::identity());
    match dof {
        Dof::Full6 => {
            let rotational = -(rotation.to_rotation_matrix().matrix() * skew(&q));
            jacobian.view_mut((0, 3), (3, 3)).copy_from(&rotational);
        }
        Dof::Levelled4 => {
            let rotational = Vector3::z().cross(&(rotation * q));
            jacobian.view_mut((0, 3), (3, 1)).copy_from(&rotational);
        }
    }
    jacobian
}

/// The inverse of a residual's covariance under `robot_from_stand` (`None`: not positive definite).
pub fn weight(robot_from_stand: &Pose, observation: &Observation) -> Option<Matrix3<f64>> {
    let rotation = robot_from_stand.rotation.to_rotation_matrix();
    let r = rotation.matrix();
    let covariance = r * observation.seat_point_covariance * r.transpose() + observation.tip_covariance;
    covariance.cholesky().map(|c| c.inverse())
}

/// The Gauss-Newton normal equations `Jᵀ·W·J`, `Jᵀ·W·r` and `rᵀ·W·r`
/// summed over contacts (shared with the calibrated fit).
pub(super) struct Normal {
    pub(super) hessian: DMatrix<f64>,
    pub(super) gradient: DVector<f64>,
    pub(super) chi2: f64,
}

impl Normal {
    /// Zero equations of `n` parameters.
    pub(super) fn zeros(n: usize) -> Normal {
        Normal {
            hessian: DMatrix::zeros(n, n),
            gradient: DVector::zeros(n),
            chi2: 0.0,
        }
    }

    /// Adds one contact: its 3×n residual Jacobian, weight and residual.
    pub(super) fn add(&mut self, jacobian: &DMatrix<f64>, weight: &Matrix3<f64>, residual: &Vector3<f64>) {
        let w = DMatrix::from_column_slice(3, 3, weight.as_slice());
        let r = DVector::from_column_slice(residual.as_slice());
        let jt_w = jacobian.transpose() * &w;
        self.hessian += &jt_w * jacobian;
        self.gradient += &jt_w * &r;
        self.chi2 += (r.transpose() * &w * &r)[(0, 0)];
    }
}

fn normal_equations(robot: &str, pose: &Pose, dof: Dof, observations: &[Observation]) -> Result<Normal> {
    let mut normal = Normal::zeros(dof.count());
    for observation in observations {
        let w = weight(pose, observation).ok_or_else(|| Error::Degenerate {
            robot: robot.to_string(),
            message: format!(
                "contact {}: its covariance is not positive definite",
                observation.contact_index
            ),
        })?;
        normal.add(
            &residual_jacobian(pose, dof, observation),
            &w,
            &residual(pose, observation),
        );
    }
    Ok(normal)
}

/// Fits one robot by Gauss-Newton from the `rigid` solution.
pub fn fit_robot(robot: &str, observations: &[Observation], options: &SolveOptions) -> Result<RobotFit> {
    let (mut pose, dof) = rigid::fit_robot(robot, observations, options)?;
    let singular = || Error::Degenerate {
        robot: robot.to_string(),
        message: "the normal equations are singular: the contacts do not fix the pose".to_string(),
    };
    let mut normal = normal_equations(robot, &pose, dof, observations)?;
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let step = normal
            .hessian
            .clone()
            .cholesky()
            .ok_or_else(singular)?
            .solve(&(-&normal.gradient));
        // Backtrack if a full step raises χ² (it should not near the optimum).
        let mut scale = 1.0;
        let mut accepted = None;
        for _ in 0..20 {
            let candidate = perturb(&pose, dof, (step.clone() * scale).as_slice());
            let candidate_normal = normal_equations(robot, &candidate, dof, observations)?;
            if candidate_normal.chi2 <= normal.chi2 * (1.0 + 1e-12) + 1e-300 {
                accepted = Some((candidate, candidate_normal));
                break;
            }
            scale *= 0.5;
        }
        let Some((candidate, candidate_normal)) = accepted else {
            // No step lowers χ²: the optimum to machine precision.
            converged = true;
            break;
        };
        let improvement = normal.chi2 - candidate_normal.chi2;
        pose = candidate;
        normal = candidate_normal;
        // Converged: the step is below a picometre / picoradian, or χ² no longer falls.
        if step.norm() * scale < STEP_TOLERANCE || improvement <= CHI2_TOLERANCE * (1.0 + normal.chi2) {
            converged = true;
            break;
        }
    }
    if !converged || !normal.chi2.is_finite() {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!(
                "the maximum-likelihood fit did not converge in {MAX_ITERATIONS} iterations (χ² = {:.3e})",
                normal.chi2
            ),
        });
    }
    let covariance = normal.hessian.clone().cholesky().ok_or_else(singular)?.inverse();
    let mut contact_residuals = Vec::with_capacity(observations.len());
    let mut residuals_m = Vec::with_capacity(observations.len());
    for observation in observations {
        let r = residual(&pose, observation);
        let w = weight(&pose, observation).ok_or_else(singular)?;
        contact_residuals.push((
            observation.contact_index,
            (r.transpose() * w * r)[(0, 0)].max(0.0).sqrt(),
        ));
        residuals_m.push(r);
    }
    Ok(RobotFit {
        robot: robot.to_string(),
        robot_from_stand: pose,
        dof,
        covariance,
        chi2: normal.chi2,
        residual_dof: (3 * observations.len()).saturating_sub(dof.count()),
        contact_residuals,
        residuals_m,
    })
}

/// Propagates two fits' covariances to `[x, y, z, roll, pitch, yaw]` of
/// `reference_from_robot = reference_from_stand · inverse(robot_from_stand)`.
pub fn composed_std(reference: &RobotFit, robot: &RobotFit) -> PoseStd {
    let a = reference.robot_from_stand;
    let b = robot.robot_from_stand;
    let b_inverse = b.inverse();
    let ja = parameter_jacobian(&a, reference.dof, &|a_perturbed| a_perturbed * b_inverse);
    let jb = parameter_jacobian(&b, robot.dof, &|b_perturbed| a * b_perturbed.inverse());
    let covariance = &ja * &reference.covariance * ja.transpose() + &jb * &robot.covariance * jb.transpose();
    let sigma = |i: usize| covariance[(i, i)].max(0.0).sqrt();
    PoseStd {
        xyz_m: [sigma(0), sigma(1), sigma(2)],
        rpy_rad: [sigma(3), sigma(4), sigma(5)],
    }
}

/// `ml` on a readings file.
pub fn solve(readings: &Readings, options: &SolveOptions) -> Result<Solution> {
    solve_with(readings, options, None)
}

/// `ml` on a readings file, with `calibration` also each robot's kinematic
/// parameters (robots whose contacts give joint readings; [`super::kinematics`]).
pub fn solve_with(readings: &Readings, options: &SolveOptions, calibration: Option<Calibration>) -> Result<Solution> {
    let mut notes = Vec::new();
    let mut fits = Vec::new();
    let mut fit_observations = Vec::new();
    let mut kinematics = Vec::new();
    if calibration.is_some() && !readings.robots.keys().any(|robot| has_joint_readings(readings, robot)) {
        return Err(Error::invalid(
            &readings.path,
            "contacts",
            "--calibrate needs joint readings, but every contact gives tip_m",
        ));
    }
    for robot in readings.robots.keys() {
        let mut obs = observations(readings, robot)?;
        let fit = match calibration {
            Some(mode) if has_joint_readings(readings, robot) => {
                let (fit, calibrated, corrected) = super::kinematics::fit_robot(readings, robot, &obs, options, mode)?;
                kinematics.push(calibrated);
                obs = corrected;
                fit
            }
            Some(_) => {
                notes.push(format!(
                    "{robot}'s contacts give tip_m, not joint readings: its kinematics are not calibrated"
                ));
                fit_robot(robot, &obs, options)?
            }
            None => fit_robot(robot, &obs, options)?,
        };
        if fit.dof == Dof::Levelled4 {
            notes.push(levelled_note(robot, obs.len(), options.assume_levelled));
        }
        fits.push(fit);
        fit_observations.push(obs);
    }
    let Some(reference_fit) = fits.iter().find(|f| f.robot == readings.reference) else {
        return Err(Error::invalid(&readings.path, "reference", "no contacts"));
    };
    let transforms = fits
        .iter()
        .filter(|f| f.robot != readings.reference)
        .map(|fit| TransformEstimate {
            reference: readings.reference.clone(),
            robot: fit.robot.clone(),
            dof: if fit.dof == Dof::Full6 && reference_fit.dof == Dof::Full6 {
                Dof::Full6
            } else {
                Dof::Levelled4
            },
            reference_from_robot: reference_fit.robot_from_stand * fit.robot_from_stand.inverse(),
            std: Some(composed_std(reference_fit, fit)),
            error: None,
            error_model_frames: None,
        })
        .collect();

    let checks: Vec<super::Plausibility> = fits
        .iter()
        .map(|fit| super::Plausibility {
            robot: fit.robot.clone(),
            chi2: fit.chi2,
            residual_dof: fit.residual_dof,
            contact_residuals: fit.contact_residuals.clone(),
        })
        .collect();
    let (plausibility, suspects) = super::plausibility_notes(&checks);
    notes.extend(plausibility);

    let chi2: f64 = fits.iter().map(|f| f.chi2).sum();
    let residual_dof: usize = fits.iter().map(|f| f.residual_dof).sum();
    let residuals: Vec<(&Pose, &[Observation])> = fits
        .iter()
        .zip(&fit_observations)
        .map(|(fit, obs)| (&fit.robot_from_stand, obs.as_slice()))
        .collect();
    Ok(Solution {
        method: Method::Ml,
        transforms,
        residual_rms_m: Some(super::residual_rms(&residuals)),
        chi2_per_dof: (residual_dof > 0).then(|| chi2 / residual_dof as f64),
        suspects,
        notes,
        kinematics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::pose_from_xyz_rpy;

    fn observation(q: [f64; 3]) -> Observation {
        Observation {
            contact_index: 0,
            seat_point_stand_m: Vector3::from(q),
            seat_point_covariance: Matrix3::identity() * 1e-10,
            tip_base_m: Vector3::zeros(),
            tip_covariance: Matrix3::identity() * 1e-10,
        }
    }

    #[test]
    fn residual_jacobian_matches_finite_differences() {
        let pose = pose_from_xyz_rpy([0.3, -1.2, 0.8], [0.02, -0.03, 2.1]);
        let o = observation([1.5, -0.7, 0.2]);
        for dof in [Dof::Full6, Dof::Levelled4] {
            let analytic = residual_jacobian(&pose, dof, &o);
            let h = 1e-7;
            for column in 0..dof.count() {
                let mut delta = vec![0.0; dof.count()];
                delta[column] = h;
                let plus = residual(&perturb(&pose, dof, &delta), &o);
                delta[column] = -h;
                let minus = residual(&perturb(&pose, dof, &delta), &o);
                let numeric = (plus - minus) / (2.0 * h);
                let difference = (analytic.column(column) - numeric).norm();
                assert!(difference < 1e-7, "{dof:?} column {column}: {difference}");
            }
        }
    }
}
