//! The solvers (DESIGN.md section 4): from validated [`Readings`] to a
//! [`Solution`] holding `reference_from_robot` for every other robot.
//!
//! Every method first turns each contact into an [`Observation`] (the seat
//! point in the stand frame and the tip in the robot's base frame, each with
//! its covariance); `rigid` and `ml` then fit each robot's `robot_from_stand`
//! and compose `reference_from_robot = reference_from_stand ·
//! inverse(robot_from_stand)`; `paper` runs the seed's projection method.

pub mod ml;
pub mod paper;
pub mod rigid;
pub mod stats;

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::pose::{Pose, PoseError, rot_z, rpy_from_rotation, wrap_angle_rad};
use crate::readings::{Measurement, Readings};

/// A solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The paper's planar projection method (levelled stand, 2+2 contacts).
    Paper,
    /// Closed-form least squares (Horn/Umeyama SVD; levelled closed form for 2 contacts).
    Rigid,
    /// Maximum likelihood with propagated covariances, σ and χ².
    Ml,
}

impl Method {
    /// The method's name as on the command line and in solution files.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Rigid => "rigid",
            Method::Ml => "ml",
        }
    }

    /// All methods, in the order reports list them.
    pub const ALL: [Method; 3] = [Method::Paper, Method::Rigid, Method::Ml];
}

/// How many degrees of freedom of a pose a fit determines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// Levelled: x, y, z, yaw; roll and pitch are zero by assumption.
    Levelled4,
    /// All six.
    Full6,
}

impl Dof {
    /// 4 or 6.
    pub fn count(&self) -> usize {
        match self {
            Dof::Levelled4 => 4,
            Dof::Full6 => 6,
        }
    }
}

/// Options shared by the solvers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveOptions {
    /// Assume a levelled stand (4 DOF) even where 3+ contacts would give 6.
    pub assume_levelled: bool,
}

/// One contact prepared for fitting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Index of the contact in the readings file.
    pub contact_index: usize,
    /// The cup's seat point in the stand frame, m.
    pub seat_point_stand_m: Vector3<f64>,
    /// Covariance of the seat point from the stand sensors (stand frame), m².
    pub seat_point_covariance: Matrix3<f64>,
    /// The needle tip in the robot's base frame, m.
    pub tip_base_m: Vector3<f64>,
    /// Covariance of the tip from the joint readings or the controller, plus
    /// the seating term (base frame), m².
    pub tip_covariance: Matrix3<f64>,
}

/// The observations of one robot's contacts, in file order.
pub fn observations(readings: &Readings, robot: &str) -> Result<Vec<Observation>> {
    let model = readings.robots.get(robot).and_then(Option::as_ref);
    let sigma = &readings.sigma;
    let seat = Matrix3::identity() * sigma.seat_m.powi(2);
    readings
        .contacts_of(robot)
        .map(|(contact_index, contact)| {
            let (tip_base_m, tip_covariance) = match (&contact.measurement, model) {
                (Measurement::Tip(tip), _) => (Vector3::from(*tip), Matrix3::identity() * sigma.tip_m.powi(2)),
                (Measurement::Joints(q), Some(model)) => {
                    let chain = &model.chain;
                    let (tip, jacobian) = chain.position_jacobian(q)?;
                    let mut covariance = Matrix3::zeros();
                    for (column, (joint, value)) in chain.joints.iter().zip(q).enumerate() {
                        let j = jacobian.column(column);
                        covariance += j * j.transpose() * sigma.joint_at(joint.kind, *value).powi(2);
                    }
                    (tip, covariance)
                }
                (Measurement::Joints(_), None) => {
                    return Err(Error::invalid(
                        &readings.path,
                        format!("contacts[{contact_index}].joints"),
                        format!("robot '{robot}' has no urdf"),
                    ));
                }
            };
            Ok(Observation {
                contact_index,
                seat_point_stand_m: readings.stand.seat_point(&contact.reading),
                seat_point_covariance: readings.stand.seat_point_covariance(&contact.reading, &sigma.stand),
                tip_base_m,
                tip_covariance: tip_covariance + seat,
            })
        })
        .collect()
}

/// Per-axis 1σ of a pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoseStd {
    /// 1σ of x, y, z, m.
    pub xyz_m: [f64; 3],
    /// 1σ of roll, pitch, yaw, rad (0 where fixed by the levelled assumption).
    pub rpy_rad: [f64; 3],
}

/// The answer for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct TransformEstimate {
    /// The reference robot.
    pub reference: String,
    /// The robot whose base is located.
    pub robot: String,
    /// 4 (levelled) or 6.
    pub dof: Dof,
    /// The estimate of `reference_from_robot`.
    pub reference_from_robot: Pose,
    /// 1σ per axis (methods that estimate uncertainty).
    pub std: Option<PoseStd>,
    /// Errors against the truth, when the readings carry it.
    pub error: Option<PoseError>,
}

/// The contact that fits worst, reported when χ² is implausible.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuspectContact {
    /// Index in the readings file.
    pub contact_index: usize,
    /// The robot that made it.
    pub robot: String,
    /// Its residual in units of its propagated σ (Mahalanobis distance).
    pub residual_sigma: f64,
}

/// A solver's answer for a readings file.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The method that produced it.
    pub method: Method,
    /// One per robot other than the reference, in name order.
    pub transforms: Vec<TransformEstimate>,
    /// RMS over contacts of the residual length `|robot_from_stand·q − tip|`, m.
    pub residual_rms_m: Option<f64>,
    /// χ² per degree of freedom of the residuals (`ml`).
    pub chi2_per_dof: Option<f64>,
    /// Contacts whose residual is implausible, worst first (`ml`).
    pub suspects: Vec<SuspectContact>,
    /// What the method assumed or could not observe, in words.
    pub notes: Vec<String>,
}

/// Solves the readings with one method.
pub fn solve(readings: &Readings, method: Method, options: &SolveOptions) -> Result<Solution> {
    let mut solution = match method {
        Method::Paper => paper::solve(readings)?,
        Method::Rigid => rigid::solve(readings, options)?,
        Method::Ml => ml::solve(readings, options)?,
    };
    for estimate in &mut solution.transforms {
        estimate.error = readings
            .truth
            .get(&estimate.robot)
            .map(|truth| PoseError::between(&estimate.reference_from_robot, truth));
    }
    Ok(solution)
}

/// Which fit a robot's contacts allow: 6 DOF when 3+ seat points are not
/// collinear (and levelling is not forced), else the levelled 4 DOF, which
/// needs the seat points to spread horizontally.
pub fn choose_dof(robot: &str, observations: &[Observation], options: &SolveOptions) -> Result<Dof> {
    let points: Vec<Vector3<f64>> = observations.iter().map(|o| o.seat_point_stand_m).collect();
    if points.len() < 2 {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!("{} contact(s); at least 2 are needed", points.len()),
        });
    }
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let scatter: Matrix3<f64> = points.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum();
    let mut spreads = scatter.symmetric_eigenvalues().map(|v| v.max(0.0).sqrt());
    spreads.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    let horizontal = points.iter().map(|p| (p - centroid).xy().norm()).fold(0.0, f64::max);
    let contacts = observations
        .iter()
        .map(|o| o.contact_index.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    if spreads[0] < MIN_SPREAD_M {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!("contacts {contacts} touch the same stand point: the pose is not observable"),
        });
    }
    if !options.assume_levelled && points.len() >= 3 && spreads[1] > COLLINEAR_RATIO * spreads[0] {
        return Ok(Dof::Full6);
    }
    if horizontal < MIN_SPREAD_M {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!("contacts {contacts} are collinear along the pivot axis: the yaw is not observable"),
        });
    }
    Ok(Dof::Levelled4)
}

/// Seat points closer than this are the same point, m.
pub const MIN_SPREAD_M: f64 = 1e-6;
/// Seat points whose second principal spread is below this fraction of the first are collinear.
pub const COLLINEAR_RATIO: f64 = 1e-3;

/// The note a levelled fit adds.
pub fn levelled_note(robot: &str, contacts: usize, forced: bool) -> String {
    if forced {
        format!("levelled stand assumed for {robot} (--assume-levelled): roll and pitch fixed at 0")
    } else if contacts >= 3 {
        format!(
            "levelled stand assumed for {robot}: its {contacts} contacts are collinear, so roll and pitch are fixed at 0"
        )
    } else {
        format!("levelled stand assumed for {robot}: 2 contacts, so roll and pitch are fixed at 0")
    }
}

/// A pose perturbed in the coordinates a fit uses: 6 DOF `(δt, δω)` with
/// `R·Exp(δω)`, `t + δt`; 4 DOF `(δt, δψ)` with `Rz(δψ)·R`, `t + δt`.
pub fn perturb(pose: &Pose, dof: Dof, delta: &[f64]) -> Pose {
    let translation = pose.translation.vector + Vector3::new(delta[0], delta[1], delta[2]);
    let rotation = match dof {
        Dof::Full6 => {
            pose.rotation * nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(delta[3], delta[4], delta[5]))
        }
        Dof::Levelled4 => rot_z(delta[3]) * pose.rotation,
    };
    Pose::from_parts(translation.into(), rotation)
}

/// The parameter vector `[x, y, z, roll, pitch, yaw]` of a pose.
pub fn pose_parameters(pose: &Pose) -> [f64; 6] {
    let t = pose.translation.vector;
    let rpy = rpy_from_rotation(&pose.rotation);
    [t.x, t.y, t.z, rpy[0], rpy[1], rpy[2]]
}

/// Central-difference Jacobian of `[x, y, z, roll, pitch, yaw]` of `f(perturb(pose, dof, δ))`.
pub fn parameter_jacobian(pose: &Pose, dof: Dof, f: &dyn Fn(&Pose) -> Pose) -> nalgebra::DMatrix<f64> {
    const STEP: f64 = 1e-6;
    let n = dof.count();
    let mut jacobian = nalgebra::DMatrix::zeros(6, n);
    for column in 0..n {
        let mut delta = vec![0.0; n];
        delta[column] = STEP;
        let plus = pose_parameters(&f(&perturb(pose, dof, &delta)));
        delta[column] = -STEP;
        let minus = pose_parameters(&f(&perturb(pose, dof, &delta)));
        for row in 0..6 {
            let difference = if row >= 3 {
                wrap_angle_rad(plus[row] - minus[row])
            } else {
                plus[row] - minus[row]
            };
            jacobian[(row, column)] = difference / (2.0 * STEP);
        }
    }
    jacobian
}

/// Residual of one observation under `robot_from_stand`: predicted minus measured tip, m.
pub fn residual(robot_from_stand: &Pose, observation: &Observation) -> Vector3<f64> {
    robot_from_stand
        .transform_point(&observation.seat_point_stand_m.into())
        .coords
        - observation.tip_base_m
}

/// RMS over observations of the residual length, m.
pub fn residual_rms(fits: &[(&Pose, &[Observation])]) -> f64 {
    let mut sum = 0.0;
    let mut count = 0usize;
    for (pose, observations) in fits {
        for observation in observations.iter() {
            sum += residual(pose, observation).norm_squared();
            count += 1;
        }
    }
    if count == 0 { 0.0 } else { (sum / count as f64).sqrt() }
}
