//! `paper`: the seed's planar projection method (Zhong et al. 2022, sections
//! 2.4-2.5, Eqs. 5-11), for the paper's procedure: the reference robot
//! touches the rod cup at rod angle 0 (P1) and the slide cup (P2) at one
//! table position; the other robot touches the rod cup twice (R1, R2) at
//! another table position.
//!
//! 1. Stand points in the reference frame (Eqs. 5-10). The rail runs along
//!    P2→P1 (E lies on the P1P2 line), tilted by `ψ = atan2(P1z − P2z,
//!    |P1P2|_xy)` against the X-Y plane (Eq. 7); the stand is levelled, so
//!    the rod swings about the axis normal to the rail and to the horizontal
//!    perpendicular `h = ẑ × rail`. With the table moved by `E = s − s0`:
//!    `R = P2 + (E + L·cos θ)·rail + L·sin θ·h`, whose projection onto X-Y
//!    has the length and angle of Eqs. 8-10.
//! 2. X-Y plane (γz, Px1, Py1): the triangle construction of section 2.5
//!    (O1, O2, P, R, e). Its chain of law-of-cosines steps reduces, in exact
//!    arithmetic, to: γz is the direction of R1→R2 seen from the reference
//!    minus that seen from the robot, and O2 = R2 − Rz(γz)·R2' (the chain
//!    reaches O2 through the triangle O2-R2-e, so R2 is its anchor). We
//!    compute it in that form with signed angles (atan2); the paper's
//!    `|P_r2|/P_r2` sign factors hold only for its own configuration. The
//!    paper takes the polar angles of the points from the tips' RPY γ, which
//!    equal the polar angles for its robots; we use the polar angles.
//! 3. X-Z (βy, Px2, Pz1) and Y-Z (αx, Py2, Pz2): the same construction on
//!    the reference points de-rotated by Rz(γz)ᵀ, so that the angles are
//!    those of Eq. 11. A plane in which R1R2 projects to less than
//!    [`DEGENERATE_FRACTION`] of its length cannot show its angle: the angle
//!    is reported not observable and set to 0; the plane's offsets are still
//!    used.
//! 4. Eq. 11: `Trans((Px1+Px2)/2, (Py1+Py2)/2, (Pz1+Pz2)/2)·Rz(γz)·Ry(βy)·Rx(αx)`.

use nalgebra::{Vector2, Vector3};
use serde::Serialize;

use super::{Dof, Method, Solution, TransformEstimate, observations};
use crate::error::{Error, Result};
use crate::pose::{Pose, rot_z, rotation_from_rpy, wrap_angle_rad};
use crate::readings::Readings;
use crate::stand::CupReading;

/// A projected segment shorter than this fraction of its 3-D length is degenerate.
pub const DEGENERATE_FRACTION: f64 = 0.01;
/// Table positions closer than this count as one (the table did not move), m.
pub const SAME_TABLE_POSITION_M: f64 = 1e-4;
/// Largest |rod angle| at P1 taken as the paper's "rod angle 0", rad.
pub const P1_ANGLE_TOLERANCE_RAD: f64 = 1e-3;

/// The parameters of the projection planes (the paper's Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ProjectionParameters {
    /// Rotation about z from the X-Y plane, rad.
    pub gamma_z_rad: f64,
    /// x offset from the X-Y plane, m.
    pub px1_m: f64,
    /// y offset from the X-Y plane, m.
    pub py1_m: f64,
    /// Rotation about y from the X-Z plane, rad (`None`: not observable).
    pub beta_y_rad: Option<f64>,
    /// x offset from the X-Z plane, m.
    pub px2_m: f64,
    /// z offset from the X-Z plane, m.
    pub pz1_m: f64,
    /// Rotation about x from the Y-Z plane, rad (`None`: not observable).
    pub alpha_x_rad: Option<f64>,
    /// y offset from the Y-Z plane, m.
    pub py2_m: f64,
    /// z offset from the Y-Z plane, m.
    pub pz2_m: f64,
    /// Tilt of the rail P2→P1 against the reference X-Y plane, rad (Eq. 7).
    pub rail_tilt_psi_rad: f64,
}

impl ProjectionParameters {
    /// Eq. 11: the pose these parameters describe.
    pub fn pose(&self) -> Pose {
        let translation = Vector3::new(
            (self.px1_m + self.px2_m) / 2.0,
            (self.py1_m + self.py2_m) / 2.0,
            (self.pz1_m + self.pz2_m) / 2.0,
        );
        let rotation = rotation_from_rpy([
            self.alpha_x_rad.unwrap_or(0.0),
            self.beta_y_rad.unwrap_or(0.0),
            self.gamma_z_rad,
        ]);
        Pose::from_parts(translation.into(), rotation)
    }
}

fn not_applicable(message: impl Into<String>) -> Error {
    Error::NotApplicable {
        method: "paper".to_string(),
        message: message.into(),
    }
}

/// Planar registration of a segment seen in two frames: the rotation from
/// frame 2 to frame 1 (`None` if either projection is degenerate) and the
/// origin of frame 2 in frame 1, anchored at the second point.
fn planar(first: [Vector2<f64>; 2], second: [Vector2<f64>; 2], length_3d: f64) -> (Option<f64>, Vector2<f64>) {
    let d1 = first[1] - first[0];
    let d2 = second[1] - second[0];
    let minimum = DEGENERATE_FRACTION * length_3d;
    let angle =
        (d1.norm() >= minimum && d2.norm() >= minimum).then(|| wrap_angle_rad(d1.y.atan2(d1.x) - d2.y.atan2(d2.x)));
    let (sin, cos) = angle.unwrap_or(0.0).sin_cos();
    let rotated = Vector2::new(
        cos * second[1].x - sin * second[1].y,
        sin * second[1].x + cos * second[1].y,
    );
    (angle, first[1] - rotated)
}

/// The projection parameters of `robot` against the reference, in the
/// paper's order (the module doc's steps 1-4).
pub fn project(readings: &Readings, robot: &str) -> Result<ProjectionParameters> {
    if !readings.stand.is_idealised() {
        return Err(not_applicable(
            "the projection method assumes the idealised stand (all stand offsets 0); use rigid or ml",
        ));
    }
    let (p1, p2, s0) = reference_touches(readings)?;
    let (rods, tips) = robot_touches(readings, robot)?;
    // Stage 1 (Eqs. 5-10): the rod cup positions in the reference frame.
    let (rod_cups, rail_tilt_psi_rad) = rod_cups_in_reference(p1, p2, s0, &rods)?;
    let length_3d = (tips[1] - tips[0]).norm();

    // Stage 2: X-Y plane.
    let (gamma, o2_xy) = planar(
        [rod_cups[0].xy(), rod_cups[1].xy()],
        [tips[0].xy(), tips[1].xy()],
        length_3d,
    );
    let Some(gamma_z_rad) = gamma else {
        return Err(not_applicable(format!(
            "R1R2 of robot '{robot}' projects to a point on the X-Y plane: γz is not observable"
        )));
    };

    // Stage 3: X-Z and Y-Z planes, reference points de-rotated by Rz(γz)ᵀ.
    let derotate = rot_z(gamma_z_rad).inverse();
    let cups: Vec<Vector3<f64>> = rod_cups.iter().map(|c| derotate * c).collect();
    let zx = |v: &Vector3<f64>| Vector2::new(v.z, v.x);
    let yz = |v: &Vector3<f64>| Vector2::new(v.y, v.z);
    let (beta_y_rad, offset_zx) = planar([zx(&cups[0]), zx(&cups[1])], [zx(&tips[0]), zx(&tips[1])], length_3d);
    let (alpha_x_rad, offset_yz) = planar([yz(&cups[0]), yz(&cups[1])], [yz(&tips[0]), yz(&tips[1])], length_3d);
    // Offsets of the de-rotated frame back in reference axes.
    let offsets = rot_z(gamma_z_rad) * Vector3::new(offset_zx.y, offset_yz.x, 0.0);
    Ok(ProjectionParameters {
        gamma_z_rad,
        px1_m: o2_xy.x,
        py1_m: o2_xy.y,
        beta_y_rad,
        px2_m: offsets.x,
        pz1_m: offset_zx.x,
        alpha_x_rad,
        py2_m: offsets.y,
        pz2_m: offset_yz.y,
        rail_tilt_psi_rad,
    })
}

/// The paper's procedure, the reference robot's part: its tips at P1 (the
/// rod cup at rod angle 0) and P2 (the slide cup), touched at one table
/// position `s0`; returns (P1, P2, `s0`).
fn reference_touches(readings: &Readings) -> Result<(Vector3<f64>, Vector3<f64>, f64)> {
    let reference_obs = observations(readings, &readings.reference)?;
    let reference_contacts: Vec<_> = readings.contacts_of(&readings.reference).map(|(_, c)| c).collect();
    let (mut p1, mut p2, mut s0) = (None, None, 0.0);
    for (contact, obs) in reference_contacts.iter().zip(&reference_obs) {
        match contact.reading {
            CupReading::Rod {
                rod_angle_rad, slide_m, ..
            } if rod_angle_rad.abs() <= P1_ANGLE_TOLERANCE_RAD => {
                p1 = Some(obs.tip_base_m);
                s0 = slide_m;
            }
            CupReading::Slide { .. } => p2 = Some(obs.tip_base_m),
            CupReading::Rod { .. } => {}
        }
    }
    let (Some(p1), Some(p2), 2) = (p1, p2, reference_contacts.len()) else {
        return Err(not_applicable(format!(
            "the reference robot '{}' must touch exactly the rod cup at rod angle 0 (P1) and the slide cup (P2)",
            readings.reference
        )));
    };
    if let Some(slide) = reference_contacts
        .iter()
        .map(|c| c.reading.slide_m())
        .find(|s| (s - s0).abs() > SAME_TABLE_POSITION_M)
    {
        return Err(not_applicable(format!(
            "P1 and P2 must be touched at one table position (slide_m {s0} and {slide})"
        )));
    }
    Ok((p1, p2, s0))
}

/// A rod cup reading: (slide m, rod angle rad, rod length m).
type RodReading = (f64, f64, f64);

/// The paper's procedure, the other robot's part: its two rod cup touches
/// R1, R2 (slide, rod angle, rod length) and its tips there.
fn robot_touches(readings: &Readings, robot: &str) -> Result<(Vec<RodReading>, Vec<Vector3<f64>>)> {
    let robot_obs = observations(readings, robot)?;
    let robot_contacts: Vec<_> = readings.contacts_of(robot).map(|(_, c)| c).collect();
    let rods: Vec<RodReading> = robot_contacts
        .iter()
        .filter_map(|c| match c.reading {
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => Some((slide_m, rod_angle_rad, rod_length_m)),
            CupReading::Slide { .. } => None,
        })
        .collect();
    if rods.len() != 2 || robot_contacts.len() != 2 {
        return Err(not_applicable(format!(
            "robot '{robot}' must touch the rod cup exactly twice (R1, R2)"
        )));
    }
    let tips: Vec<Vector3<f64>> = robot_obs.iter().map(|o| o.tip_base_m).collect();
    Ok((rods, tips))
}

/// Stage 1 (Eqs. 5-10): R1, R2 in the reference frame from P1, P2 and the
/// rod readings (`R = P2 + (E + L·cos θ)·rail + L·sin θ·h`, `E = s − s0`),
/// and the rail's tilt ψ (Eq. 7).
fn rod_cups_in_reference(
    p1: Vector3<f64>,
    p2: Vector3<f64>,
    s0: f64,
    rods: &[RodReading],
) -> Result<(Vec<Vector3<f64>>, f64)> {
    let rail_vector = p1 - p2;
    let rail_length = rail_vector.norm();
    let Some(rail) = nalgebra::Unit::try_new(rail_vector, 1e-9) else {
        return Err(not_applicable("P1 and P2 coincide: the rail direction is unknown"));
    };
    let rail_tilt_psi_rad = rail_vector.z.atan2(rail_vector.xy().norm());
    let Some(across) = nalgebra::Unit::try_new(Vector3::z().cross(&rail), 1e-9) else {
        return Err(not_applicable(
            "P1P2 is vertical: the stand cannot be levelled against it",
        ));
    };
    if rail_length < 1e-3 {
        return Err(not_applicable("P1 and P2 are less than 1 mm apart"));
    }
    let rod_cups: Vec<Vector3<f64>> = rods
        .iter()
        .map(|(slide_m, angle, length)| {
            let moved = slide_m - s0;
            p2 + (moved + length * angle.cos()) * rail.into_inner() + length * angle.sin() * across.into_inner()
        })
        .collect();
    Ok((rod_cups, rail_tilt_psi_rad))
}

/// `paper` on a readings file.
pub fn solve(readings: &Readings) -> Result<Solution> {
    let mut notes = vec![format!(
        "levelled stand assumed (the projection method's premise); reference robot {}",
        readings.reference
    )];
    let mut transforms = Vec::new();
    for robot in readings.other_robots() {
        let parameters = project(readings, robot)?;
        let show = |angle: Option<f64>| angle.map_or("not observable".to_string(), |a| format!("{a:.6}"));
        notes.push(format!(
            "{robot}: X-Y γz {:.6} Px1 {:.6} Py1 {:.6}; X-Z βy {} Px2 {:.6} Pz1 {:.6}; Y-Z αx {} Py2 {:.6} Pz2 {:.6}; rail tilt ψ {:.2e} rad",
            parameters.gamma_z_rad,
            parameters.px1_m,
            parameters.py1_m,
            show(parameters.beta_y_rad),
            parameters.px2_m,
            parameters.pz1_m,
            show(parameters.alpha_x_rad),
            parameters.py2_m,
            parameters.pz2_m,
            parameters.rail_tilt_psi_rad
        ));
        for (name, plane, angle) in [
            ("βy", "X-Z", parameters.beta_y_rad),
            ("αx", "Y-Z", parameters.alpha_x_rad),
        ] {
            if angle.is_none() {
                notes.push(format!(
                    "{robot}: {name} not observable: R1R2 projects to (nearly) a point on the {plane} plane; set to 0"
                ));
            }
        }
        transforms.push(TransformEstimate {
            reference: readings.reference.clone(),
            robot: robot.to_string(),
            dof: Dof::Levelled4,
            reference_from_robot: parameters.pose(),
            std: None,
            error: None,
            error_model_frames: None,
        });
    }
    let mut checks = Vec::new();
    for robot in readings.robots.keys() {
        checks.push(distance_plausibility(robot, &observations(readings, robot)?));
    }
    let (plausibility, suspects) = super::plausibility_notes(&checks);
    notes.extend(plausibility);
    let chi2: f64 = checks.iter().map(|c| c.chi2).sum();
    let residual_dof: usize = checks.iter().map(|c| c.residual_dof).sum();
    Ok(Solution {
        method: Method::Paper,
        transforms,
        residual_rms_m: None,
        chi2_per_dof: (residual_dof > 0).then(|| chi2 / residual_dof as f64),
        suspects,
        notes,
        kinematics: Vec::new(),
    })
}

/// The one check the projection method leaves: the distance between a
/// robot's two tips against the distance between the two seat points it
/// touched (a rigid motion keeps it), in units of its propagated σ.
pub fn distance_plausibility(robot: &str, observations: &[super::Observation]) -> super::Plausibility {
    let mut chi2 = 0.0;
    let mut contact_residuals = Vec::new();
    let mut residual_dof = 0;
    for pair in observations.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let tips = b.tip_base_m - a.tip_base_m;
        let seats = b.seat_point_stand_m - a.seat_point_stand_m;
        let (Some(u), Some(v)) = (tips.try_normalize(1e-12), seats.try_normalize(1e-12)) else {
            continue;
        };
        let variance = (u.transpose() * (a.tip_covariance + b.tip_covariance) * u)[(0, 0)]
            + (v.transpose() * (a.seat_point_covariance + b.seat_point_covariance) * v)[(0, 0)];
        let misfit = tips.norm() - seats.norm();
        let squared = misfit * misfit / variance.max(f64::MIN_POSITIVE);
        chi2 += squared;
        residual_dof += 1;
        contact_residuals.push((a.contact_index, squared.sqrt()));
        contact_residuals.push((b.contact_index, squared.sqrt()));
    }
    contact_residuals.dedup_by_key(|c| c.0);
    super::Plausibility {
        robot: robot.to_string(),
        chi2,
        residual_dof,
        contact_residuals,
    }
}
