//! The solvers (docs/model.md section 5): from validated [`Readings`] to a
//! [`Solution`] holding `reference_from_robot` for every other robot.
//!
//! Every method first turns each contact into an [`Observation`] (the seat
//! point in the stand frame and the tip in the robot's base frame, each with
//! its covariance); `rigid` and `ml` then fit each robot's `robot_from_stand`
//! and compose `reference_from_robot = reference_from_stand ·
//! inverse(robot_from_stand)`; `paper` runs the seed's projection method.

pub mod gauge;
pub mod gauss_newton;
pub mod kinematics;
pub mod ml;
pub mod paper;
pub mod rigid;
pub mod stats;

use std::collections::BTreeMap;

use nalgebra::{DMatrix, Matrix3, Vector3};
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
            let seat_point_stand_m = readings.stand.seat_point(&contact.reading);
            if !(tip_base_m
                .iter()
                .chain(seat_point_stand_m.iter())
                .all(|v| v.is_finite()))
            {
                return Err(Error::invalid(
                    &readings.path,
                    format!("contacts[{contact_index}]"),
                    "its tip or seat point is not finite",
                ));
            }
            Ok(Observation {
                contact_index,
                seat_point_stand_m,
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

impl PoseStd {
    /// The predicted RMS `e_tran` (m) and `e_rot` (rad): the norms
    /// `sqrt(σx² + σy² + σz²)` and `sqrt(σroll² + σpitch² + σyaw²)`.
    pub fn predicted_rms(&self) -> (f64, f64) {
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        (norm(self.xyz_m), norm(self.rpy_rad))
    }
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
    /// Errors against the truth between the bases the robots' models imply,
    /// when the readings carry as-built errors that are base moves
    /// (`truth.kinematics`; [`gauge`]).
    pub error_model_frames: Option<ModelFramesError>,
}

/// Errors against the truth with the as-built errors that no contact can tell
/// from a base move folded into it ([`gauge::model_frames_truth`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFramesError {
    /// The errors.
    #[serde(flatten)]
    pub error: PoseError,
    /// The folded as-built errors, `<robot>.<parameter>`.
    pub folded: Vec<String>,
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
    /// Per calibrated robot (`ml` with `--calibrate`), in name order; empty otherwise.
    pub kinematics: Vec<kinematics::KinematicCalibration>,
}

/// Solves the readings with one method.
pub fn solve(readings: &Readings, method: Method, options: &SolveOptions) -> Result<Solution> {
    solve_calibrated(readings, method, options, None)
}

/// [`solve`], with `calibration` also each robot's kinematic parameters
/// (`ml` only: another method with a calibration is an error).
pub fn solve_calibrated(
    readings: &Readings,
    method: Method,
    options: &SolveOptions,
    calibration: Option<kinematics::Calibration>,
) -> Result<Solution> {
    if calibration.is_some() && method != Method::Ml {
        return Err(Error::NotApplicable {
            method: method.name().to_string(),
            message: "--calibrate needs --method ml (the only method that fits kinematic parameters)".to_string(),
        });
    }
    let mut solution = match method {
        Method::Paper => paper::solve(readings)?,
        Method::Rigid => rigid::solve(readings, options)?,
        Method::Ml => solve_ml(readings, options, calibration)?,
    };
    for estimate in &solution.transforms {
        let pose = &estimate.reference_from_robot;
        let finite = pose
            .translation
            .vector
            .iter()
            .chain(pose.rotation.coords.iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(Error::Degenerate {
                robot: estimate.robot.clone(),
                message: format!(
                    "{}: the fit is not finite (a non-finite tip or seat point?)",
                    method.name()
                ),
            });
        }
    }
    let base_moves: BTreeMap<&str, gauge::BaseMove> = readings
        .kinematics_truth
        .iter()
        .filter_map(|(robot, as_built)| {
            let model = readings.robots.get(robot)?.as_ref()?;
            Some((robot.as_str(), gauge::base_move(&model.chain, as_built)?))
        })
        .collect();
    for estimate in &mut solution.transforms {
        let Some(truth) = readings.truth.get(&estimate.robot) else {
            continue;
        };
        estimate.error = Some(PoseError::between(&estimate.reference_from_robot, truth));
        let moves = [estimate.reference.as_str(), estimate.robot.as_str()].map(|r| base_moves.get(r).map(|m| (r, m)));
        if moves.iter().any(Option::is_some) {
            let [reference, robot] = moves.map(|m| m.map(|(_, m)| m));
            let model_truth = gauge::model_frames_truth(truth, reference, robot);
            estimate.error_model_frames = Some(ModelFramesError {
                error: PoseError::between(&estimate.reference_from_robot, &model_truth),
                folded: moves
                    .iter()
                    .flatten()
                    .flat_map(|(r, m)| m.parameters.iter().map(move |p| format!("{r}.{p}")))
                    .collect(),
            });
        }
    }
    Ok(solution)
}

/// `ml` on a readings file, with `calibration` also each robot's kinematic
/// parameters (robots whose contacts give joint readings; [`kinematics`]).
fn solve_ml(
    readings: &Readings,
    options: &SolveOptions,
    calibration: Option<kinematics::Calibration>,
) -> Result<Solution> {
    let mut notes = Vec::new();
    let mut fitted = Vec::new();
    let mut calibrated = Vec::new();
    if calibration.is_some()
        && !readings
            .robots
            .keys()
            .any(|robot| kinematics::has_joint_readings(readings, robot))
    {
        return Err(Error::invalid(
            &readings.path,
            "contacts",
            "--calibrate needs joint readings, but every contact gives tip_m",
        ));
    }
    for robot in readings.robots.keys() {
        let mut obs = observations(readings, robot)?;
        let fit = match calibration {
            Some(mode) if kinematics::has_joint_readings(readings, robot) => {
                let (fit, calibration, corrected) = kinematics::fit_robot(readings, robot, &obs, options, mode)?;
                calibrated.push(calibration);
                obs = corrected;
                fit
            }
            Some(_) => {
                notes.push(format!(
                    "{robot}'s contacts give tip_m, not joint readings: its kinematics are not calibrated"
                ));
                ml::fit_robot(robot, &obs, options)?
            }
            None => ml::fit_robot(robot, &obs, options)?,
        };
        if fit.dof == Dof::Levelled4 {
            notes.push(levelled_note(robot, obs.len(), options.assume_levelled));
        }
        fitted.push(FittedRobot {
            plausibility: fit.plausibility(),
            robot: fit.robot,
            robot_from_stand: fit.robot_from_stand,
            dof: fit.dof,
            covariance: Some(fit.covariance),
            observations: obs,
        });
    }
    compose(readings, Method::Ml, &fitted, notes, calibrated)
}

/// One robot's fitted `robot_from_stand`, as [`compose`] takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedRobot {
    /// The robot.
    pub robot: String,
    /// The fitted `robot_from_stand`.
    pub robot_from_stand: Pose,
    /// 4 or 6 parameters.
    pub dof: Dof,
    /// Covariance of the parameters of [`perturb`], n×n (methods that estimate it).
    pub covariance: Option<DMatrix<f64>>,
    /// The observations it was fitted to (at the corrected model after a calibration).
    pub observations: Vec<Observation>,
    /// Its residuals against the stated σ.
    pub plausibility: Plausibility,
}

/// A method's fits, one per robot in name order, composed into its
/// [`Solution`]: `reference_from_robot = reference_from_stand ·
/// inverse(robot_from_stand)` with the DOF both fits have (6 only if both
/// are 6) and, where both fits have a covariance, its 1σ; the plausibility
/// notes after `notes`, the residual RMS and χ²/dof over every robot.
pub fn compose(
    readings: &Readings,
    method: Method,
    fitted: &[FittedRobot],
    mut notes: Vec<String>,
    kinematics: Vec<kinematics::KinematicCalibration>,
) -> Result<Solution> {
    let Some(reference) = fitted.iter().find(|f| f.robot == readings.reference) else {
        return Err(Error::invalid(&readings.path, "reference", "no contacts"));
    };
    let transforms = fitted
        .iter()
        .filter(|f| f.robot != readings.reference)
        .map(|fit| TransformEstimate {
            reference: readings.reference.clone(),
            robot: fit.robot.clone(),
            dof: if fit.dof == Dof::Full6 && reference.dof == Dof::Full6 {
                Dof::Full6
            } else {
                Dof::Levelled4
            },
            reference_from_robot: reference.robot_from_stand * fit.robot_from_stand.inverse(),
            std: composed_std(reference, fit),
            error: None,
            error_model_frames: None,
        })
        .collect();
    let checks: Vec<Plausibility> = fitted.iter().map(|f| f.plausibility.clone()).collect();
    let (plausibility, suspects) = plausibility_notes(&checks);
    notes.extend(plausibility);
    let chi2: f64 = checks.iter().map(|c| c.chi2).sum();
    let residual_dof: usize = checks.iter().map(|c| c.residual_dof).sum();
    let residuals: Vec<(&Pose, &[Observation])> = fitted
        .iter()
        .map(|f| (&f.robot_from_stand, f.observations.as_slice()))
        .collect();
    Ok(Solution {
        method,
        transforms,
        residual_rms_m: Some(residual_rms(&residuals)),
        chi2_per_dof: (residual_dof > 0).then(|| chi2 / residual_dof as f64),
        suspects,
        notes,
        kinematics,
    })
}

/// Propagates two fits' covariances to `[x, y, z, roll, pitch, yaw]` of
/// `reference_from_robot = reference_from_stand · inverse(robot_from_stand)`
/// (`None` unless both fits have one).
fn composed_std(reference: &FittedRobot, robot: &FittedRobot) -> Option<PoseStd> {
    let (Some(reference_covariance), Some(robot_covariance)) = (&reference.covariance, &robot.covariance) else {
        return None;
    };
    let a = reference.robot_from_stand;
    let b = robot.robot_from_stand;
    let b_inverse = b.inverse();
    let ja = parameter_jacobian(&a, reference.dof, &|a_perturbed| a_perturbed * b_inverse);
    let jb = parameter_jacobian(&b, robot.dof, &|b_perturbed| a * b_perturbed.inverse());
    let covariance = &ja * reference_covariance * ja.transpose() + &jb * robot_covariance * jb.transpose();
    let sigma = |i: usize| covariance[(i, i)].max(0.0).sqrt();
    Some(PoseStd {
        xyz_m: [sigma(0), sigma(1), sigma(2)],
        rpy_rad: [sigma(3), sigma(4), sigma(5)],
    })
}

/// Which fit a robot's contacts allow, judged against their noise: 6 DOF
/// when 3+ contacts fix every rotation to [`MAX_ROTATION_SIGMA_RAD`] (and
/// levelling is not forced); the levelled 4 DOF for 2 contacts or when
/// forced, when the contacts fix the yaw to that bound. Contacts that fix
/// neither are an error that says which contact to add.
pub fn choose_dof(robot: &str, observations: &[Observation], options: &SolveOptions) -> Result<Dof> {
    let points: Vec<Vector3<f64>> = observations.iter().map(|o| o.seat_point_stand_m).collect();
    if points.len() < 2 {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!("{} contact(s); at least 2 are needed", points.len()),
        });
    }
    let contacts = observations
        .iter()
        .map(|o| o.contact_index.to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let sigma_m = noise_scale_m(observations);
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let scatter: Matrix3<f64> = points.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum();
    let mut spreads = nalgebra::SymmetricEigen::try_new(scatter, f64::EPSILON, MAX_EIGEN_ITERATIONS)
        .map(|eigen| eigen.eigenvalues.map(|v| v.max(0.0)))
        .ok_or_else(|| Error::Degenerate {
            robot: robot.to_string(),
            message: "the spread of the seat points could not be computed".to_string(),
        })?;
    spreads.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    if spreads[0].sqrt() < MIN_SPREAD_M {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!("contacts {contacts} touch the same stand point: the pose is not observable"),
        });
    }
    if !options.assume_levelled && points.len() >= 3 {
        // Rotation about the worst axis (the line the points nearly lie on):
        // information Σ|d⊥|²/σ² with d⊥ the offsets across that axis.
        let rotation_sigma_rad = sigma_m / (spreads[1] + spreads[2]).sqrt();
        if rotation_sigma_rad <= MAX_ROTATION_SIGMA_RAD {
            return Ok(Dof::Full6);
        }
        let known = if rotation_sigma_rad.is_finite() {
            format!("would be known to {rotation_sigma_rad:.1e} rad only")
        } else {
            "would not be known at all".to_string()
        };
        let shape = if spreads[1] < (COLLINEAR_FRACTION * COLLINEAR_FRACTION) * spreads[0] {
            "lie (nearly) on one line"
        } else {
            "are too close together for their noise"
        };
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!(
                "contacts {contacts} {shape}: against their noise ({:.1e} m) the rotation about the line through \
                 them {known}; add a contact off that line (the other cup, or another rod angle or length), or pass \
                 --assume-levelled to fix roll and pitch at 0",
                sigma_m
            ),
        });
    }
    let horizontal: f64 = points.iter().map(|p| (p - centroid).xy().norm_squared()).sum();
    let yaw_sigma_rad = sigma_m / horizontal.sqrt().max(f64::MIN_POSITIVE);
    if horizontal.sqrt() < MIN_SPREAD_M || yaw_sigma_rad > MAX_ROTATION_SIGMA_RAD {
        return Err(Error::Degenerate {
            robot: robot.to_string(),
            message: format!(
                "contacts {contacts} are too close together across the vertical ({:.1e} m against a noise of {sigma_m:.1e} m): \
                 the yaw would {}; touch stand points further apart",
                horizontal.sqrt(),
                if yaw_sigma_rad.is_finite() {
                    format!("be known to {yaw_sigma_rad:.1e} rad only")
                } else {
                    "not be known at all".to_string()
                }
            ),
        });
    }
    Ok(Dof::Levelled4)
}

/// RMS over contacts of the per-axis 1σ of the residual (seat point and tip), m.
pub fn noise_scale_m(observations: &[Observation]) -> f64 {
    let sum: f64 = observations
        .iter()
        .map(|o| (o.seat_point_covariance.trace() + o.tip_covariance.trace()) / 3.0)
        .sum();
    (sum / observations.len().max(1) as f64).sqrt()
}

/// Seat points closer than this are the same point whatever the noise, m.
pub const MIN_SPREAD_M: f64 = 1e-9;
/// A fit whose rotation the contacts fix less well than this (1σ) is refused, rad.
pub const MAX_ROTATION_SIGMA_RAD: f64 = 0.02;
/// Seat points whose second principal spread is below this fraction of the
/// first are called collinear in messages.
const COLLINEAR_FRACTION: f64 = 0.05;
/// Iteration cap of the symmetric eigen-decomposition (converges in a few for 3×3).
const MAX_EIGEN_ITERATIONS: usize = 1000;

/// One robot's residuals against the stated σ, for the plausibility check.
#[derive(Debug, Clone, PartialEq)]
pub struct Plausibility {
    /// The robot.
    pub robot: String,
    /// Sum of squared Mahalanobis residuals.
    pub chi2: f64,
    /// Degrees of freedom of the residuals.
    pub residual_dof: usize,
    /// Per contact: (index in the file, Mahalanobis distance); empty where the
    /// check is not per contact.
    pub contact_residuals: Vec<(usize, f64)>,
}

/// A χ² whose survival probability is below this is implausible.
pub const IMPLAUSIBLE_P: f64 = 1e-3;

/// Notes and suspects for the robots whose residuals are implausible
/// (χ² survival probability below [`IMPLAUSIBLE_P`]), worst suspect first.
pub fn plausibility_notes(checks: &[Plausibility]) -> (Vec<String>, Vec<SuspectContact>) {
    let mut notes = Vec::new();
    let mut suspects = Vec::new();
    for check in checks {
        if check.residual_dof == 0 {
            continue;
        }
        let p = stats::chi2_survival(check.chi2, check.residual_dof);
        if p >= IMPLAUSIBLE_P {
            continue;
        }
        let mut note = format!(
            "implausible residuals for {}: χ²/dof = {:.3} over {} dof (p = {:.1e}) against the stated σ",
            check.robot,
            check.chi2 / check.residual_dof as f64,
            check.residual_dof,
            p,
        );
        if let Some(&(contact_index, residual_sigma)) =
            check.contact_residuals.iter().max_by(|a, b| a.1.total_cmp(&b.1))
        {
            note.push_str(&format!(
                "; largest residual: contacts[{contact_index}], {residual_sigma:.1}σ"
            ));
            suspects.push(SuspectContact {
                contact_index,
                robot: check.robot.clone(),
                residual_sigma,
            });
        }
        note.push_str(" (a mistyped or misread value, a needle not seated, or a robot model error?)");
        if check.contact_residuals.len() == 2 {
            note.push_str(&format!(
                "; with 2 contacts the fit cannot tell which is wrong: check contacts[{}] and contacts[{}]",
                check.contact_residuals[0].0, check.contact_residuals[1].0
            ));
        }
        notes.push(note);
    }
    suspects.sort_by(|a, b| b.residual_sigma.total_cmp(&a.residual_sigma));
    (notes, suspects)
}

/// The plausibility of `robot_from_stand` against one robot's observations:
/// χ² of the residuals under their covariances.
pub fn pose_plausibility(robot: &str, robot_from_stand: &Pose, dof: Dof, observations: &[Observation]) -> Plausibility {
    let mut chi2 = 0.0;
    let mut contact_residuals = Vec::with_capacity(observations.len());
    for observation in observations {
        let r = residual(robot_from_stand, observation);
        let distance_squared = ml::weight(robot_from_stand, observation)
            .map(|w| (r.transpose() * w * r)[(0, 0)].max(0.0))
            .unwrap_or(f64::INFINITY);
        chi2 += distance_squared;
        contact_residuals.push((observation.contact_index, distance_squared.sqrt()));
    }
    Plausibility {
        robot: robot.to_string(),
        chi2,
        residual_dof: (3 * observations.len()).saturating_sub(dof.count()),
        contact_residuals,
    }
}

/// The note a levelled fit adds.
pub fn levelled_note(robot: &str, contacts: usize, forced: bool) -> String {
    if forced {
        format!("levelled stand assumed for {robot} (--assume-levelled): roll and pitch fixed at 0")
    } else {
        format!("levelled stand assumed for {robot}: {contacts} contacts, so roll and pitch are fixed at 0")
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
