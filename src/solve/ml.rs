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

use super::gauss_newton::{self, Failure, LeastSquares, Normal, NormalSolve, Settings, Tolerances};
use super::{Dof, Observation, Plausibility, SolveOptions, perturb, residual, rigid};
use crate::error::{Error, Result};
use crate::pose::{Pose, skew};

pub use super::IMPLAUSIBLE_P;

/// How `ml`'s pose fit is minimised: the shared tolerances, the normal
/// matrix (a pose's six parameters) solved as it is.
const SETTINGS: Settings = Settings {
    tolerances: Tolerances::DEFAULT,
    solve: NormalSolve::Cholesky,
};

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

impl RobotFit {
    /// The fit's residuals against the stated σ, for [`super::plausibility_notes`].
    pub fn plausibility(&self) -> Plausibility {
        Plausibility {
            robot: self.robot.clone(),
            chi2: self.chi2,
            residual_dof: self.residual_dof,
            contact_residuals: self.contact_residuals.clone(),
        }
    }
}

/// Per contact: (index in the file, Mahalanobis distance `sqrt(r_iᵀ C_i⁻¹ r_i)`).
pub type ContactDistances = Vec<(usize, f64)>;

/// Each contact's Mahalanobis distance `sqrt(r_iᵀ C_i⁻¹ r_i)` (with its
/// index in the file) and residual at `robot_from_stand`;
/// `not_positive_definite` is the error for a contact, by index, whose
/// covariance is not.
pub fn contact_residuals(
    robot_from_stand: &Pose,
    observations: &[Observation],
    not_positive_definite: impl Fn(usize) -> Error,
) -> Result<(ContactDistances, Vec<Vector3<f64>>)> {
    let mut distances = Vec::with_capacity(observations.len());
    let mut residuals_m = Vec::with_capacity(observations.len());
    for observation in observations {
        let r = residual(robot_from_stand, observation);
        let w =
            weight(robot_from_stand, observation).ok_or_else(|| not_positive_definite(observation.contact_index))?;
        distances.push((
            observation.contact_index,
            (r.transpose() * w * r)[(0, 0)].max(0.0).sqrt(),
        ));
        residuals_m.push(r);
    }
    Ok((distances, residuals_m))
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

/// One robot's `robot_from_stand` against its contacts, as Gauss-Newton minimises it.
struct PoseFit<'a> {
    robot: &'a str,
    dof: Dof,
    observations: &'a [Observation],
}

impl PoseFit<'_> {
    fn singular(&self) -> Error {
        Error::Degenerate {
            robot: self.robot.to_string(),
            message: "the normal equations are singular: the contacts do not fix the pose".to_string(),
        }
    }
}

impl LeastSquares for PoseFit<'_> {
    type State = Pose;

    fn normal_equations(&self, pose: &Pose) -> Result<Normal> {
        let mut normal = Normal::zeros(self.dof.count());
        for observation in self.observations {
            let w = weight(pose, observation).ok_or_else(|| Error::Degenerate {
                robot: self.robot.to_string(),
                message: format!(
                    "contact {}: its covariance is not positive definite",
                    observation.contact_index
                ),
            })?;
            normal.add(
                &residual_jacobian(pose, self.dof, observation),
                &w,
                &residual(pose, observation),
            );
        }
        Ok(normal)
    }

    fn moved(&self, pose: &Pose, step: &DVector<f64>) -> Result<Pose> {
        Ok(perturb(pose, self.dof, step.as_slice()))
    }

    fn failure(&self, failure: Failure) -> Error {
        match failure {
            Failure::Singular => self.singular(),
            Failure::NotConverged { chi2 } => Error::Degenerate {
                robot: self.robot.to_string(),
                message: format!(
                    "the maximum-likelihood fit did not converge in {} iterations (χ² = {chi2:.3e})",
                    gauss_newton::MAX_ITERATIONS
                ),
            },
        }
    }
}

/// Fits one robot by Gauss-Newton from the `rigid` solution.
pub fn fit_robot(robot: &str, observations: &[Observation], options: &SolveOptions) -> Result<RobotFit> {
    let (start, dof) = rigid::fit_robot(robot, observations, options)?;
    let problem = PoseFit {
        robot,
        dof,
        observations,
    };
    let minimum = gauss_newton::minimise(&problem, start, &SETTINGS)?;
    let (contact_residuals, residuals_m) = contact_residuals(&minimum.state, observations, |_| problem.singular())?;
    Ok(RobotFit {
        robot: robot.to_string(),
        robot_from_stand: minimum.state,
        dof,
        covariance: minimum.covariance,
        chi2: minimum.normal.chi2,
        residual_dof: (3 * observations.len()).saturating_sub(dof.count()),
        contact_residuals,
        residuals_m,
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
