//! `ml --calibrate`: each robot's `robot_from_stand` fitted jointly with its
//! kinematic parameters (docs/formats.md, "Kinematic calibration").
//!
//! Parameters per moving joint, in URDF order from the base: its zero offset
//! (`<joint>.zero_rad`, added to the reading; `.zero_m` for a prismatic
//! joint) and, with `lengths`, a translation of its origin in the parent
//! link's frame (`<joint>.origin_x_m`, `_y_m`, `_z_m`). Residual per contact:
//! `r_i = robot_from_stand·q_i − FK(joints_i; parameters)`, weighted with the
//! covariance of [`super::ml`] (recomputed with the corrected model).
//!
//! Which parameters the contacts identify is found numerically, once, at the
//! nominal model and the `rigid` pose: the whitened Jacobian of every
//! residual (pose columns in the robot base frame: x, y, z, roll, pitch,
//! yaw), each column scaled to unit norm; parameters are taken in file order
//! and one is held at 0 when its column is below [`MIN_LEVER_ARM_M`] of the
//! base translation's (not observable) or when adding it leaves a singular
//! value below [`MIN_RELATIVE_SINGULAR_VALUE`] of the largest (not separable
//! from the parameters of that direction). Then Gauss-Newton on the pose and
//! the identified parameters; their covariance is the inverse normal matrix.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;

use super::gauss_newton::{self, Failure, LeastSquares, Normal, NormalSolve, Settings, Tolerances};
use super::ml::{RobotFit, contact_residuals, residual_jacobian, weight};
use super::{Dof, Observation, SolveOptions, perturb, residual, rigid};
use crate::error::{Error, Result};
use crate::pose::Pose;
use crate::readings::{Measurement, Readings};
use crate::robot::{Chain, JointKind, KinematicCorrection};

/// Which kinematic parameters `--calibrate` estimates besides the pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Calibration {
    /// Every moving joint's zero offset.
    Offsets,
    /// Zero offsets and every moving joint's origin translation.
    OffsetsAndLengths,
}

impl Calibration {
    /// The mode as given to `--calibrate` and written in `kinematics[].mode`.
    pub fn name(&self) -> &'static str {
        match self {
            Calibration::Offsets => "offsets",
            Calibration::OffsetsAndLengths => "offsets,lengths",
        }
    }

    /// Parses `--calibrate`: `offsets` or `offsets,lengths` (either order).
    pub fn parse(text: &str) -> std::result::Result<Calibration, crate::problem::Problem> {
        let mut parts: Vec<&str> = text.split(',').map(str::trim).collect();
        parts.sort_unstable();
        match parts.as_slice() {
            ["offsets"] => Ok(Calibration::Offsets),
            ["lengths", "offsets"] => Ok(Calibration::OffsetsAndLengths),
            _ => Err(crate::problem::problem!(
                "'{}': give 'offsets' (joint zero offsets) or 'offsets,lengths' (and joint origins)",
                crate::names::text_escape(text)
            )),
        }
    }

    fn with_lengths(&self) -> bool {
        *self == Calibration::OffsetsAndLengths
    }
}

/// What a kinematic parameter corrects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParameterKind {
    /// The joint's zero offset (added to its reading), rad or m.
    Zero,
    /// The joint origin's translation along axis 0, 1 or 2 (x, y, z) of the parent link, m.
    Origin(usize),
}

/// One kinematic parameter of a chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parameter {
    /// Index of the moving joint in the chain.
    pub joint: usize,
    /// What it corrects.
    pub kind: ParameterKind,
}

impl Parameter {
    /// `<joint>.zero_rad` (`.zero_m` for a prismatic joint) or `<joint>.origin_<x|y|z>_m`.
    pub fn name(&self, chain: &Chain) -> String {
        let joint = &chain.joints[self.joint];
        match self.kind {
            ParameterKind::Zero if joint.kind == JointKind::Prismatic => format!("{}.zero_m", joint.name),
            ParameterKind::Zero => format!("{}.zero_rad", joint.name),
            ParameterKind::Origin(axis) => format!("{}.origin_{}_m", joint.name, ["x", "y", "z"][axis]),
        }
    }

    /// Whether the parameter is an angle (a revolute joint's zero).
    pub fn is_angle(&self, chain: &Chain) -> bool {
        self.kind == ParameterKind::Zero && chain.joints[self.joint].kind == JointKind::Revolute
    }

    /// Its value in a correction.
    pub fn value_in(&self, correction: &KinematicCorrection) -> f64 {
        match self.kind {
            ParameterKind::Zero => correction.zero.get(self.joint).copied().unwrap_or(0.0),
            ParameterKind::Origin(axis) => correction.origin_m.get(self.joint).map_or(0.0, |o| o[axis]),
        }
    }

    /// Adds `delta` to the parameter in `correction`.
    pub fn add_to(&self, correction: &mut KinematicCorrection, delta: f64) {
        match self.kind {
            ParameterKind::Zero => correction.zero[self.joint] += delta,
            ParameterKind::Origin(axis) => correction.origin_m[self.joint][axis] += delta,
        }
    }

    /// `∂tip/∂parameter` (base frame) from the chain's derivatives.
    pub fn tip_derivative(&self, derivatives: &crate::robot::TipParameterJacobian) -> Vector3<f64> {
        match self.kind {
            ParameterKind::Zero => derivatives.joints.column(self.joint).into_owned(),
            ParameterKind::Origin(axis) => derivatives.base_from_parent[self.joint].column(axis).into_owned(),
        }
    }
}

/// Every parameter of a mode, joint by joint from the base, zero first.
pub fn parameters(chain: &Chain, mode: Calibration) -> Vec<Parameter> {
    let mut list = Vec::new();
    for joint in 0..chain.dof() {
        list.push(Parameter {
            joint,
            kind: ParameterKind::Zero,
        });
        if mode.with_lengths() {
            list.extend((0..3).map(|axis| Parameter {
                joint,
                kind: ParameterKind::Origin(axis),
            }));
        }
    }
    list
}

/// One parameter's estimate, as written in a solution.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterEstimate {
    /// `<joint>.zero_rad`, `<joint>.zero_m` or `<joint>.origin_<x|y|z>_m`.
    pub name: String,
    /// The correction to the nominal model, rad or m (0 when not identified).
    pub value: f64,
    /// 1σ, rad or m (identified parameters only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
    /// Whether the contacts identify it; if not, it is held at 0.
    pub identified: bool,
    /// Why it is not identified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The largest errors of the identified parameters against `truth.kinematics`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KinematicError {
    /// Largest |error| of an identified revolute zero offset, rad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zero_rad_max: Option<f64>,
    /// Largest |error| of an identified origin translation (or prismatic zero), m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin_m_max: Option<f64>,
}

/// A robot's kinematic calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicCalibration {
    /// The robot.
    pub robot: String,
    /// What was estimated.
    pub mode: Calibration,
    /// Every parameter of the mode, in [`parameters`] order.
    pub parameters: Vec<ParameterEstimate>,
    /// The estimated correction (unidentified parameters 0).
    pub correction: KinematicCorrection,
    /// Condition number of the scaled identification Jacobian (pose and identified parameters).
    pub condition_number: f64,
    /// Borm–Menq observability index O1 of the same matrix: `(σ1·…·σn)^(1/n)/√m`.
    pub observability_o1: f64,
    /// Errors against the truth, when the readings carry `truth.kinematics` for the robot.
    pub error: Option<KinematicError>,
}

/// A relative singular value below this marks a direction the contacts do not
/// separate: the noise along it is amplified more than a thousandfold over
/// the best-determined direction, so its parameter is held rather than
/// fitted (at 1e-6 the stand's one plane of seat points left the UR5e's
/// wrist origins in, estimated to tens of mm, and Gauss-Newton often did not
/// converge; `scenes/ur5e-scara-6m-kincal.toml`).
pub const MIN_RELATIVE_SINGULAR_VALUE: f64 = 1e-3;
/// A parameter whose residual column is below this fraction of a base
/// translation's (a lever arm below 10 nm for a zero offset) is not observable.
pub const MIN_LEVER_ARM_M: f64 = 1e-8;
/// How the calibration is minimised: the shared tolerances tightened to a
/// 0.1 pm / 0.1 prad step and a relative χ² improvement of 1e-14 (the
/// kinematic parameters are small and converge last), the normal matrix
/// Jacobi-scaled (metres and radians in one matrix).
const SETTINGS: Settings = Settings {
    tolerances: Tolerances::DEFAULT.tightened(1e-13, 1e-14),
    solve: NormalSolve::JacobiScaled,
};
/// Null-vector components above this fraction of the largest name the parameters a direction mixes.
const NULL_COMPONENT_FRACTION: f64 = 0.1;

/// One contact of the robot: its observation (tip at the nominal model for
/// joint contacts) and the joint readings, if any.
struct CalibrationContact {
    observation: Observation,
    joints: Option<Vec<f64>>,
}

/// The fitting problem of one robot.
struct Problem<'a> {
    robot: &'a str,
    chain: &'a Chain,
    contacts: Vec<CalibrationContact>,
    /// 1σ of each joint's reading per contact (joint contacts), in chain order.
    joint_sigmas: Vec<Vec<f64>>,
    seat_covariance: Matrix3<f64>,
}

/// One contact evaluated at a pose and correction.
struct Evaluated {
    observation: Observation,
    /// `∂r/∂parameter` for every parameter of the mode (zero for tip contacts).
    kinematic: Vec<Vector3<f64>>,
}

impl Problem<'_> {
    fn evaluate(&self, correction: &KinematicCorrection, all: &[Parameter]) -> Result<Vec<Evaluated>> {
        let mut evaluated = Vec::with_capacity(self.contacts.len());
        for (contact, sigmas) in self.contacts.iter().zip(&self.joint_sigmas) {
            let mut observation = contact.observation;
            let kinematic = match &contact.joints {
                None => vec![Vector3::zeros(); all.len()],
                Some(q) => {
                    let derivatives = self.chain.tip_parameter_jacobian(q, correction)?;
                    let mut covariance = self.seat_covariance;
                    for (column, sigma) in derivatives.joints.column_iter().zip(sigmas) {
                        covariance += column * column.transpose() * sigma.powi(2);
                    }
                    observation.tip_base_m = derivatives.tip_m;
                    observation.tip_covariance = covariance;
                    all.iter().map(|p| -p.tip_derivative(&derivatives)).collect()
                }
            };
            evaluated.push(Evaluated { observation, kinematic });
        }
        Ok(evaluated)
    }

    fn not_positive_definite(&self, contact_index: usize) -> Error {
        Error::Degenerate {
            robot: self.robot.to_string(),
            message: format!("contact {contact_index}: its covariance is not positive definite"),
        }
    }
}

/// A point of the calibration: the pose, the correction and the contacts evaluated at them.
struct CalibrationState {
    pose: Pose,
    correction: KinematicCorrection,
    evaluated: Vec<Evaluated>,
}

/// The pose and the identified parameters of one robot, as Gauss-Newton minimises them.
struct CalibrationFit<'a> {
    problem: &'a Problem<'a>,
    dof: Dof,
    /// Every parameter of the mode.
    all: &'a [Parameter],
    /// The fitted ones (indices into `all`): the columns after the pose's.
    identified: &'a [usize],
}

impl LeastSquares for CalibrationFit<'_> {
    type State = CalibrationState;

    fn normal_equations(&self, state: &CalibrationState) -> Result<Normal> {
        let (pose, dof) = (&state.pose, self.dof);
        let n = dof.count() + self.identified.len();
        let mut normal = Normal::zeros(n);
        for contact in &state.evaluated {
            let o = &contact.observation;
            let w = weight(pose, o).ok_or_else(|| self.problem.not_positive_definite(o.contact_index))?;
            let mut j = DMatrix::zeros(3, n);
            j.view_mut((0, 0), (3, dof.count()))
                .copy_from(&residual_jacobian(pose, dof, o));
            for (column, &k) in self.identified.iter().enumerate() {
                j.set_column(dof.count() + column, &contact.kinematic[k]);
            }
            normal.add(&j, &w, &residual(pose, o));
        }
        Ok(normal)
    }

    fn moved(&self, state: &CalibrationState, step: &DVector<f64>) -> Result<CalibrationState> {
        let n_pose = self.dof.count();
        let pose = perturb(&state.pose, self.dof, &step.as_slice()[..n_pose]);
        let mut correction = state.correction.clone();
        for (i, &k) in self.identified.iter().enumerate() {
            self.all[k].add_to(&mut correction, step[n_pose + i]);
        }
        let evaluated = self.problem.evaluate(&correction, self.all)?;
        Ok(CalibrationState {
            pose,
            correction,
            evaluated,
        })
    }

    fn failure(&self, failure: Failure) -> Error {
        let message = match failure {
            Failure::Singular => "the normal equations of the calibration are singular".to_string(),
            Failure::NotConverged { chi2 } => format!(
                "the calibration fit did not converge in {} iterations (χ² = {chi2:.3e})",
                gauss_newton::MAX_ITERATIONS
            ),
        };
        Error::Degenerate {
            robot: self.problem.robot.to_string(),
            message,
        }
    }
}

/// The base-frame pose parameters' names, in the order of [`base_frame_columns`].
const POSE_NAMES: [&str; 6] = [
    "the base x",
    "the base y",
    "the base z",
    "the base roll",
    "the base pitch",
    "the base yaw",
];

/// Residual columns of a small change of the robot's base (translation,
/// then rotation about the base axes), at the tip the nominal model gives:
/// what a change of `robot_from_stand` can absorb once it fits, with names a
/// user knows (they span what [`residual_jacobian`] spans at the optimum).
fn base_frame_columns(dof: Dof, observation: &Observation) -> Vec<(usize, Vector3<f64>)> {
    let tip = observation.tip_base_m;
    let mut columns: Vec<(usize, Vector3<f64>)> = (0..3).map(|axis| (axis, Vector3::ith(axis, 1.0))).collect();
    let rotations: &[usize] = match dof {
        Dof::Full6 => &[0, 1, 2],
        Dof::Levelled4 => &[2],
    };
    for &axis in rotations {
        columns.push((3 + axis, Vector3::<f64>::ith(axis, 1.0).cross(&tip)));
    }
    columns
}

/// The whitened identification Jacobian at `pose` and the nominal model,
/// columns unit-scaled: pose columns first, then every parameter of the mode.
struct Identification {
    /// Columns, each of unit norm (a zero column stays zero).
    scaled: DMatrix<f64>,
    /// Names of the pose columns.
    pose_names: Vec<&'static str>,
    /// Norm of each column before scaling.
    norms: Vec<f64>,
}

fn identification(pose: &Pose, dof: Dof, evaluated: &[Evaluated], problem: &Problem) -> Result<Identification> {
    let rows = 3 * evaluated.len();
    let n_pose = dof.count();
    let n_kinematic = evaluated.first().map_or(0, |e| e.kinematic.len());
    let mut matrix = DMatrix::zeros(rows, n_pose + n_kinematic);
    let mut pose_names = Vec::new();
    for (i, contact) in evaluated.iter().enumerate() {
        let o = &contact.observation;
        let w = weight(pose, o).ok_or_else(|| problem.not_positive_definite(o.contact_index))?;
        // Whitening: rᵀWr = |Lᵀr|² with W = L·Lᵀ.
        let whitening = w
            .cholesky()
            .ok_or_else(|| problem.not_positive_definite(o.contact_index))?
            .l()
            .transpose();
        let pose_columns = base_frame_columns(dof, o);
        if i == 0 {
            pose_names = pose_columns.iter().map(|(name, _)| POSE_NAMES[*name]).collect();
        }
        let columns = pose_columns
            .iter()
            .map(|(_, c)| *c)
            .chain(contact.kinematic.iter().copied());
        for (column, value) in columns.enumerate() {
            let whitened = whitening * value;
            matrix.view_mut((3 * i, column), (3, 1)).copy_from(&whitened);
        }
    }
    let norms: Vec<f64> = matrix.column_iter().map(|c| c.norm()).collect();
    for (mut column, norm) in matrix.column_iter_mut().zip(&norms) {
        if *norm > 0.0 {
            column /= *norm;
        }
    }
    Ok(Identification {
        scaled: matrix,
        pose_names,
        norms,
    })
}

/// Singular values (descending) and the right singular vector of the smallest.
fn singular_values(matrix: &DMatrix<f64>) -> Option<(Vec<f64>, DVector<f64>)> {
    let svd = matrix.clone().try_svd(false, true, f64::EPSILON, 10_000)?;
    let v_t = svd.v_t?;
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|a, b| svd.singular_values[*b].total_cmp(&svd.singular_values[*a]));
    let values: Vec<f64> = order.iter().map(|&i| svd.singular_values[i]).collect();
    let smallest = *order.last()?;
    Some((values, v_t.row(smallest).transpose()))
}

/// The columns of `matrix` at `indices`.
fn columns(matrix: &DMatrix<f64>, indices: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(matrix.nrows(), indices.len(), |r, c| matrix[(r, indices[c])])
}

/// The identified parameters (indices into the mode's list) and, for the
/// others, why not.
fn identify(
    identification: &Identification,
    n_pose: usize,
    names: &[String],
    robot: &str,
) -> Result<(Vec<usize>, Vec<Option<String>>)> {
    let svd_failed = || Error::Degenerate {
        robot: robot.to_string(),
        message: "the identification Jacobian's singular values could not be computed".to_string(),
    };
    let translation_norm = identification.norms[..3].iter().copied().fold(0.0, f64::max);
    let mut chosen: Vec<usize> = (0..n_pose).collect();
    let mut identified = Vec::new();
    let mut reasons = vec![None; names.len()];
    for (k, reason) in reasons.iter_mut().enumerate() {
        let column = n_pose + k;
        if identification.norms[column] <= MIN_LEVER_ARM_M * translation_norm {
            *reason = Some("not observable from these contacts".to_string());
            continue;
        }
        let mut candidate = chosen.clone();
        candidate.push(column);
        let (values, null) = singular_values(&columns(&identification.scaled, &candidate)).ok_or_else(svd_failed)?;
        let largest = values.first().copied().unwrap_or(0.0);
        let smallest = values.last().copied().unwrap_or(0.0);
        if smallest > MIN_RELATIVE_SINGULAR_VALUE * largest {
            chosen.push(column);
            identified.push(k);
            continue;
        }
        let biggest = null.amax();
        let partners: Vec<String> = candidate
            .iter()
            .zip(null.iter())
            .filter(|(c, v)| **c != column && v.abs() >= NULL_COMPONENT_FRACTION * biggest)
            .map(|(c, _)| {
                if *c < n_pose {
                    identification.pose_names[*c].to_string()
                } else {
                    names[*c - n_pose].clone()
                }
            })
            .collect();
        *reason = Some(if partners.is_empty() {
            "not observable from these contacts".to_string()
        } else {
            format!("not separable from {}", join_and(&partners))
        });
    }
    Ok((identified, reasons))
}

/// `a`, `a and b`, `a, b and c`.
fn join_and(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The condition number and O1 of the scaled Jacobian's columns `indices`.
fn conditioning(identification: &Identification, indices: &[usize], robot: &str) -> Result<(f64, f64)> {
    let matrix = columns(&identification.scaled, indices);
    let (values, _) = singular_values(&matrix).ok_or_else(|| Error::Degenerate {
        robot: robot.to_string(),
        message: "the identification Jacobian's singular values could not be computed".to_string(),
    })?;
    let largest = values.first().copied().unwrap_or(0.0);
    let smallest = values.last().copied().unwrap_or(0.0);
    let n = values.len().max(1) as f64;
    let log_mean = values.iter().map(|v| v.max(f64::MIN_POSITIVE).ln()).sum::<f64>() / n;
    let o1 = log_mean.exp() / (matrix.nrows().max(1) as f64).sqrt();
    Ok((largest / smallest.max(f64::MIN_POSITIVE), o1))
}

/// Whether a robot's contacts include joint readings (only those can be calibrated).
pub fn has_joint_readings(readings: &Readings, robot: &str) -> bool {
    readings
        .contacts_of(robot)
        .any(|(_, c)| matches!(c.measurement, Measurement::Joints(_)))
}

/// The fitting problem of one robot's contacts (its nominal observations, in file order).
fn problem<'a>(readings: &'a Readings, robot: &'a str, nominal: &[Observation]) -> Result<Problem<'a>> {
    let Some(model) = readings.robots.get(robot).and_then(Option::as_ref) else {
        return Err(Error::invalid(
            &readings.path,
            format!("robots.{robot}"),
            "--calibrate needs the robot's urdf and joint readings",
        ));
    };
    let chain = &model.chain;
    let sigma = &readings.sigma;
    let mut contacts = Vec::with_capacity(nominal.len());
    let mut joint_sigmas = Vec::with_capacity(nominal.len());
    for (observation, (_, contact)) in nominal.iter().zip(readings.contacts_of(robot)) {
        let joints = match &contact.measurement {
            Measurement::Joints(q) => Some(q.clone()),
            Measurement::Tip(_) => None,
        };
        joint_sigmas.push(joints.as_ref().map_or_else(Vec::new, |q| {
            chain
                .joints
                .iter()
                .zip(q)
                .map(|(joint, value)| sigma.joint_at(joint.kind, *value))
                .collect()
        }));
        contacts.push(CalibrationContact {
            observation: *observation,
            joints,
        });
    }
    Ok(Problem {
        robot,
        chain,
        contacts,
        joint_sigmas,
        seat_covariance: Matrix3::identity() * sigma.seat_m.powi(2),
    })
}

/// The identification Jacobian of one robot's contacts, as `--calibrate`
/// judges identifiability with it (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct IdentificationJacobian {
    /// Three whitened rows per contact (unit noise, in observation order),
    /// each column scaled to unit norm over all the contacts: the base pose
    /// columns first, then every parameter of the mode.
    pub scaled: DMatrix<f64>,
    /// Pose columns (4 levelled, 6 otherwise).
    pub n_pose: usize,
    /// Names of the mode's parameters (columns `n_pose..`).
    pub names: Vec<String>,
    /// The parameters these contacts identify (indices into `names`).
    pub identified: Vec<usize>,
    /// The others, with why each is held at 0.
    pub held: Vec<(String, String)>,
}

/// The scaled, whitened identification Jacobian of a robot's contacts at
/// the nominal model and the `rigid` pose, and which parameters of `mode`
/// (none without a mode) they identify: the matrix `fit_robot` judges
/// identifiability with, for planning contacts.
pub fn identification_jacobian(
    readings: &Readings,
    robot: &str,
    nominal: &[Observation],
    options: &SolveOptions,
    mode: Option<Calibration>,
) -> Result<IdentificationJacobian> {
    let problem = problem(readings, robot, nominal)?;
    let chain = problem.chain;
    let all = mode.map_or_else(Vec::new, |mode| parameters(chain, mode));
    let names: Vec<String> = all.iter().map(|p| p.name(chain)).collect();
    let (pose, dof) = rigid::fit_robot(robot, nominal, options)?;
    let evaluated = problem.evaluate(&KinematicCorrection::zeros(chain.dof()), &all)?;
    let identification = identification(&pose, dof, &evaluated, &problem)?;
    let (identified, reasons) = identify(&identification, dof.count(), &names, robot)?;
    let held = names
        .iter()
        .zip(reasons)
        .filter_map(|(name, reason)| reason.map(|r| (name.clone(), r)))
        .collect();
    Ok(IdentificationJacobian {
        scaled: identification.scaled,
        n_pose: dof.count(),
        names,
        identified,
        held,
    })
}

/// Every parameter's estimate: its value, its σ from `covariance` (whose
/// first `n_pose` rows are the pose's) if identified, else why it is held.
fn estimates(
    all: &[Parameter],
    names: &[String],
    identified: &[usize],
    reasons: &[Option<String>],
    correction: &KinematicCorrection,
    covariance: &DMatrix<f64>,
    n_pose: usize,
) -> Vec<ParameterEstimate> {
    let mut parameters = Vec::with_capacity(all.len());
    for (k, (parameter, name)) in all.iter().zip(names).enumerate() {
        let position = identified.iter().position(|i| *i == k);
        parameters.push(ParameterEstimate {
            name: name.clone(),
            value: parameter.value_in(correction),
            std: position.map(|i| covariance[(n_pose + i, n_pose + i)].max(0.0).sqrt()),
            identified: position.is_some(),
            reason: reasons[k].clone(),
        });
    }
    parameters
}

/// The largest errors of the identified parameters against the true correction.
fn kinematic_error(
    chain: &Chain,
    all: &[Parameter],
    identified: &[usize],
    correction: &KinematicCorrection,
    truth: &KinematicCorrection,
) -> KinematicError {
    let mut error = KinematicError {
        zero_rad_max: None,
        origin_m_max: None,
    };
    for &k in identified {
        let parameter = &all[k];
        let e = (parameter.value_in(correction) - parameter.value_in(truth)).abs();
        let slot = if parameter.is_angle(chain) {
            &mut error.zero_rad_max
        } else {
            &mut error.origin_m_max
        };
        *slot = Some(slot.map_or(e, |m: f64| m.max(e)));
    }
    error
}

/// Fits one robot's `robot_from_stand` and kinematic parameters; returns
/// the fit (its covariance over the pose parameters), the calibration and
/// the observations at the corrected model.
pub fn fit_robot(
    readings: &Readings,
    robot: &str,
    nominal: &[Observation],
    options: &SolveOptions,
    mode: Calibration,
) -> Result<(RobotFit, KinematicCalibration, Vec<Observation>)> {
    let problem = problem(readings, robot, nominal)?;
    let chain = problem.chain;
    let all = parameters(chain, mode);
    let names: Vec<String> = all.iter().map(|p| p.name(chain)).collect();

    let (pose, dof) = rigid::fit_robot(robot, nominal, options)?;
    let rows = 3 * nominal.len();
    let unknowns = dof.count() + all.len();
    if rows < unknowns {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!(
                "--calibrate {}: {} contacts give {rows} residuals, fewer than the {unknowns} parameters to estimate \
                 ({} of the pose, {} kinematic); touch at least {} points",
                mode.name(),
                nominal.len(),
                dof.count(),
                all.len(),
                unknowns.div_ceil(3)
            ),
        });
    }
    let evaluated = problem.evaluate(&KinematicCorrection::zeros(chain.dof()), &all)?;
    let identification = identification(&pose, dof, &evaluated, &problem)?;
    let (identified, reasons) = identify(&identification, dof.count(), &names, robot)?;
    let mut kept: Vec<usize> = (0..dof.count()).collect();
    kept.extend(identified.iter().map(|k| dof.count() + k));
    let (condition_number, observability_o1) = conditioning(&identification, &kept, robot)?;

    let fit = CalibrationFit {
        problem: &problem,
        dof,
        all: &all,
        identified: &identified,
    };
    let start = CalibrationState {
        pose,
        correction: KinematicCorrection::zeros(chain.dof()),
        evaluated,
    };
    let minimum = gauss_newton::minimise(&fit, start, &SETTINGS)?;
    let CalibrationState {
        pose,
        correction,
        evaluated,
    } = minimum.state;
    let covariance = minimum.covariance;
    let n_pose = dof.count();
    let pose_covariance = covariance.view((0, 0), (n_pose, n_pose)).into_owned();

    let parameters = estimates(&all, &names, &identified, &reasons, &correction, &covariance, n_pose);
    let error = readings
        .kinematics_truth
        .get(robot)
        .map(|truth| kinematic_error(chain, &all, &identified, &correction, truth));

    let observations: Vec<Observation> = evaluated.into_iter().map(|e| e.observation).collect();
    let (contact_residuals, residuals_m) =
        contact_residuals(&pose, &observations, |contact| problem.not_positive_definite(contact))?;
    let fit = RobotFit {
        robot: robot.to_string(),
        robot_from_stand: pose,
        dof,
        covariance: pose_covariance,
        chi2: minimum.normal.chi2,
        residual_dof: rows.saturating_sub(n_pose + identified.len()),
        contact_residuals,
        residuals_m,
    };
    let calibration = KinematicCalibration {
        robot: robot.to_string(),
        mode,
        parameters,
        correction,
        condition_number,
        observability_o1,
        error,
    };
    Ok((fit, calibration, observations))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibrate_modes_parse() {
        assert_eq!(Calibration::parse("offsets"), Ok(Calibration::Offsets));
        assert_eq!(
            Calibration::parse("offsets,lengths"),
            Ok(Calibration::OffsetsAndLengths)
        );
        assert_eq!(
            Calibration::parse("lengths, offsets"),
            Ok(Calibration::OffsetsAndLengths)
        );
        let message = Calibration::parse("lengths").unwrap_err();
        assert!(message.message.contains("give 'offsets'"), "{message}");
    }

    #[test]
    fn join_and_reads_as_a_list() {
        let items: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        assert_eq!(join_and(&items[..1]), "a");
        assert_eq!(join_and(&items[..2]), "a and b");
        assert_eq!(join_and(&items), "a, b and c");
    }
}
