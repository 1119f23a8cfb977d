//! Rigid poses: the RPY convention of the files, the JSON pose records, and
//! the error metrics (the paper's RPY metric and the geodesic angle).
//!
//! Convention (docs/model.md section 2): `rpy_rad = [roll, pitch, yaw]`, fixed
//! axes X then Y then Z, so `R = Rz(yaw)·Ry(pitch)·Rx(roll)` (URDF, REP-103).

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid transform in SI units. Named `a_from_b` where used.
pub type Pose = Isometry3<f64>;

/// Builds a rotation from `[roll, pitch, yaw]` (rad), `R = Rz·Ry·Rx`.
pub fn rotation_from_rpy(rpy_rad: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2])
}

/// The `[roll, pitch, yaw]` (rad) of a rotation, `R = Rz·Ry·Rx`: pitch in
/// [-π/2, π/2], roll and yaw in (-π, π], and `rotation_from_rpy` of the result
/// gives `R` back to rounding, at gimbal lock (pitch ±π/2) too.
///
/// `pitch = atan2(−r20, hypot(r00, r10))`, `yaw = atan2(r10, r00)`, and roll
/// from the remainder `M = Ry(pitch)ᵀ·Rz(yaw)ᵀ·R` as `atan2(M21, M11)`, which
/// absorbs any error of yaw near the lock. At exact lock (`r00 = r10 = 0`) the
/// split is arbitrary: all of it goes in yaw (`atan2(−r01, r11)`), roll is 0.
pub fn rpy_from_rotation(rotation: &UnitQuaternion<f64>) -> [f64; 3] {
    let r = matrix_of(rotation);
    let cos_pitch = r[(0, 0)].hypot(r[(1, 0)]);
    let pitch = (-r[(2, 0)]).atan2(cos_pitch);
    if cos_pitch == 0.0 {
        return [0.0, pitch, (-r[(0, 1)]).atan2(r[(1, 1)])].map(canonical_angle);
    }
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let remainder = Rotation3::from_axis_angle(&Vector3::y_axis(), -pitch)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw)
        * Rotation3::from_matrix_unchecked(r);
    let m = remainder.matrix();
    let roll = m[(2, 1)].atan2(m[(1, 1)]);
    [roll, pitch, yaw].map(canonical_angle)
}

/// An angle from `atan2` in (-π, π]: −π becomes π, −0 becomes 0.
fn canonical_angle(angle_rad: f64) -> f64 {
    if angle_rad == -std::f64::consts::PI {
        std::f64::consts::PI
    } else {
        angle_rad + 0.0
    }
}

/// Builds a pose from a translation (m) and `[roll, pitch, yaw]` (rad).
pub fn pose_from_xyz_rpy(xyz_m: [f64; 3], rpy_rad: [f64; 3]) -> Pose {
    Isometry3::from_parts(
        Translation3::new(xyz_m[0], xyz_m[1], xyz_m[2]),
        rotation_from_rpy(rpy_rad),
    )
}

/// Wraps an angle to (-π, π].
pub fn wrap_angle_rad(angle_rad: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut wrapped = angle_rad.rem_euclid(two_pi);
    if wrapped > std::f64::consts::PI {
        wrapped -= two_pi;
    }
    wrapped
}

/// A pose as written in the input files: translation and RPY.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRecord {
    /// Translation, m.
    pub xyz_m: [f64; 3],
    /// `[roll, pitch, yaw]`, rad, `R = Rz(yaw)·Ry(pitch)·Rx(roll)`.
    pub rpy_rad: [f64; 3],
}

impl PoseRecord {
    /// The pose this record describes.
    pub fn to_pose(&self) -> Pose {
        pose_from_xyz_rpy(self.xyz_m, self.rpy_rad)
    }

    /// The record of a pose.
    pub fn from_pose(pose: &Pose) -> Self {
        let t = pose.translation.vector;
        PoseRecord {
            xyz_m: [t.x, t.y, t.z],
            rpy_rad: rpy_from_rotation(&pose.rotation),
        }
    }
}

/// A pose as written in outputs: translation, RPY, quaternion and 4x4 matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseOutput {
    /// Translation, m.
    pub xyz_m: [f64; 3],
    /// `[roll, pitch, yaw]`, rad.
    pub rpy_rad: [f64; 3],
    /// Unit quaternion `[x, y, z, w]`, w >= 0.
    pub quat_xyzw: [f64; 4],
    /// Homogeneous 4x4 matrix, row major.
    pub matrix: [[f64; 4]; 4],
}

impl PoseOutput {
    /// The output record of a pose.
    pub fn from_pose(pose: &Pose) -> Self {
        let record = PoseRecord::from_pose(pose);
        let mut q = pose.rotation.into_inner();
        if q.w < 0.0 {
            q = -q;
        }
        let h = pose.to_homogeneous();
        let mut matrix = [[0.0; 4]; 4];
        for (r, row) in matrix.iter_mut().enumerate() {
            for (c, value) in row.iter_mut().enumerate() {
                *value = h[(r, c)];
            }
        }
        PoseOutput {
            xyz_m: record.xyz_m,
            rpy_rad: record.rpy_rad,
            quat_xyzw: [q.i, q.j, q.k, q.w],
            matrix,
        }
    }
}

/// Errors of an estimated pose against the truth (docs/model.md section 4.5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseError {
    /// `|Δp|`, m.
    pub tran_m: f64,
    /// The paper's metric `sqrt(Δγ² + Δβ² + Δα²)` on wrapped RPY differences, rad.
    pub rot_rad: f64,
    /// The angle of `R_est^T·R_true`, rad.
    pub rot_geodesic_rad: f64,
}

impl PoseError {
    /// Errors of `estimate` against `truth`.
    pub fn between(estimate: &Pose, truth: &Pose) -> Self {
        let tran_m = (estimate.translation.vector - truth.translation.vector).norm();
        let rpy_est = rpy_from_rotation(&estimate.rotation);
        let rpy_true = rpy_from_rotation(&truth.rotation);
        let rot_rad = (0..3)
            .map(|i| wrap_angle_rad(rpy_est[i] - rpy_true[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        let rot_geodesic_rad = estimate.rotation.angle_to(&truth.rotation);
        PoseError {
            tran_m,
            rot_rad,
            rot_geodesic_rad,
        }
    }
}

/// Skew-symmetric matrix `[v]×` with `[v]× w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rotation about z by `yaw_rad`.
pub fn rot_z(yaw_rad: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_rad)
}

/// The rotation matrix of a unit quaternion.
pub fn matrix_of(rotation: &UnitQuaternion<f64>) -> Matrix3<f64> {
    *Rotation3::from(*rotation).matrix()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn rpy_matches_rz_ry_rx() {
        let (roll, pitch, yaw) = (0.3, -0.2, 1.1);
        let expected = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
        let got = Rotation3::from(rotation_from_rpy([roll, pitch, yaw]));
        assert!((got.matrix() - expected.matrix()).norm() < 1e-15);
        let back = rpy_from_rotation(&rotation_from_rpy([roll, pitch, yaw]));
        assert!((back[0] - roll).abs() < 1e-14);
        assert!((back[1] - pitch).abs() < 1e-14);
        assert!((back[2] - yaw).abs() < 1e-14);
    }

    #[test]
    fn output_matrix_of_yaw_90() {
        let out = PoseOutput::from_pose(&pose_from_xyz_rpy([4.0, -1.0, 1.0], [0.0, 0.0, FRAC_PI_2]));
        assert!((out.matrix[0][1] + 1.0).abs() < 1e-15);
        assert!((out.matrix[1][0] - 1.0).abs() < 1e-15);
        assert_eq!(out.matrix[0][3], 4.0);
        assert!((out.quat_xyzw[2] - FRAC_PI_2.sin() / 2f64.sqrt()).abs() < 1e-12);
        assert!(out.quat_xyzw[3] > 0.0);
    }

    #[test]
    fn errors_wrap_yaw_across_pi() {
        let a = pose_from_xyz_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::PI - 1e-4]);
        let b = pose_from_xyz_rpy([0.0, 0.0, 3e-3], [0.0, 0.0, -std::f64::consts::PI + 1e-4]);
        let e = PoseError::between(&a, &b);
        assert!((e.rot_rad - 2e-4).abs() < 1e-9);
        assert!((e.rot_geodesic_rad - 2e-4).abs() < 1e-9);
        assert!((e.tran_m - 3e-3).abs() < 1e-15);
    }

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle_rad(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle_rad(-0.5) + 0.5).abs() < 1e-15);
    }
}
