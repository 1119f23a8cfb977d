//! Robot kinematic models: the serial chain from a URDF's root link to a tip
//! link, forward kinematics, the geometric Jacobian and damped-least-squares
//! inverse kinematics with joint limits.
//!
//! The chain is built from URDF in [`urdf`]; everything here is plain math on
//! the [`Chain`].

pub mod ur;
pub mod urdf;

use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, Translation3, Unit, UnitQuaternion, Vector3, Vector6};

use crate::error::{Error, Result};
use crate::pose::Pose;

/// The UR kinematics file a robot model's joint origins came from
/// ([`ur::with_kinematics_file`]; here, not in `ur`, so that `urdf`'s
/// `RobotModel` holds it without importing `ur`, which imports `urdf`).
#[derive(Debug, Clone, PartialEq)]
pub struct UrSource {
    /// The file.
    pub path: std::path::PathBuf,
    /// ur_description's frames on the URDF's own chain, before the file
    /// replaced its origins: the frames the model is written back in.
    pub frames: ur::UrFrames,
}

/// The kind of motion of a moving joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, rad (URDF `revolute` and `continuous`).
    Revolute,
    /// Translation along the axis, m (URDF `prismatic`).
    Prismatic,
}

/// A moving joint of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit, rad or m (`-inf` for continuous joints).
    pub lower: f64,
    /// Upper limit, rad or m (`+inf` for continuous joints).
    pub upper: f64,
}

impl ChainJoint {
    /// `joint_from_moved`: the joint's motion at `value` (rad or m): a
    /// rotation about its axis, or a translation along it.
    pub fn motion(&self, value: f64) -> Pose {
        match self.kind {
            JointKind::Revolute => Pose::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, value),
            ),
            JointKind::Prismatic => Pose::from_parts(
                Translation3::from(self.axis.into_inner() * value),
                UnitQuaternion::identity(),
            ),
        }
    }
}

/// One step of the chain: a fixed origin transform, then optionally a joint's motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// URDF joint name (fixed or moving).
    pub joint_name: String,
    /// `parent_link_from_joint`: the URDF `<origin>` of the joint.
    pub parent_from_joint: Pose,
    /// Index into [`Chain::joints`] if the joint moves.
    pub moving: Option<usize>,
    /// Name of the child link.
    pub child_link: String,
}

/// A serial kinematic chain from a base link to a tip link.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// The root link of the chain (the robot's base frame).
    pub base_link: String,
    /// The tip link (the needle tip centre for basecal robots).
    pub tip_link: String,
    /// The segments from base to tip.
    pub segments: Vec<Segment>,
    /// The moving joints in order from base to tip; joint vectors use this order.
    pub joints: Vec<ChainJoint>,
}

/// Corrections to a chain's nominal kinematics, per moving joint in chain
/// order (a missing entry is 0): what `--calibrate` estimates and what a
/// scene's as-built robot differs by.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KinematicCorrection {
    /// Added to each joint reading (the joint's zero offset), rad (m for a prismatic joint).
    pub zero: Vec<f64>,
    /// Added to the translation of each moving joint's origin, in its parent link's frame, m.
    pub origin_m: Vec<Vector3<f64>>,
}

impl KinematicCorrection {
    /// No correction for a chain of `dof` moving joints.
    pub fn zeros(dof: usize) -> Self {
        KinematicCorrection {
            zero: vec![0.0; dof],
            origin_m: vec![Vector3::zeros(); dof],
        }
    }

    fn zero_of(&self, joint: usize) -> f64 {
        self.zero.get(joint).copied().unwrap_or(0.0)
    }

    fn origin_of(&self, joint: usize) -> Vector3<f64> {
        self.origin_m.get(joint).copied().unwrap_or_else(Vector3::zeros)
    }
}

/// The tip of a corrected chain and its derivatives ([`Chain::tip_parameter_jacobian`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TipParameterJacobian {
    /// The tip in the base frame, m.
    pub tip_m: Vector3<f64>,
    /// `∂tip/∂q` (= `∂tip/∂zero`), 3×dof, base frame.
    pub joints: Matrix3xX<f64>,
    /// Per moving joint: `∂tip/∂origin` = the rotation `base_from_parent_link` of its parent link.
    pub base_from_parent: Vec<nalgebra::Matrix3<f64>>,
}

/// A link's centre of mass (link frame, m) and mass (kg), by link name.
pub type LinkMass<'a> = dyn Fn(&str) -> Option<(Vector3<f64>, f64)> + 'a;

/// Options of [`Chain::inverse_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Solve position only (3 equations) instead of the full pose (6). Default false.
    pub position_only: bool,
    /// With the full pose: leave the rotation about the tip's z axis free
    /// (position and tool axis, 5 equations), as for a needle. Default false.
    pub free_spin_about_tip_z: bool,
    /// Position tolerance, m. Default 1e-10.
    pub tolerance_m: f64,
    /// Rotation tolerance, rad. Default 1e-10.
    pub tolerance_rad: f64,
    /// Maximum number of iterations. Default 200.
    pub max_iterations: usize,
    /// Damping λ of `Δq = Jᵀ(JJᵀ + λ²I)⁻¹e`, in the units of the error. Default 1e-3.
    pub damping: f64,
    /// Largest joint step per iteration, rad or m. Default 0.2.
    pub max_step: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            position_only: false,
            free_spin_about_tip_z: false,
            tolerance_m: 1e-10,
            tolerance_rad: 1e-10,
            max_iterations: 200,
            damping: 1e-3,
            max_step: 0.2,
        }
    }
}

impl Chain {
    /// Number of moving joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    fn check_len(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::JointCount {
                tip_link: self.tip_link.clone(),
                expected: self.dof(),
                got: q.len(),
            });
        }
        Ok(())
    }

    /// Forward kinematics: `base_from_tip` at joint values `q`.
    pub fn forward(&self, q: &[f64]) -> Result<Pose> {
        self.check_len(q)?;
        let mut base_from_link = Pose::identity();
        for segment in &self.segments {
            base_from_link *= segment.parent_from_joint;
            if let Some(index) = segment.moving {
                base_from_link *= self.joints[index].motion(q[index]);
            }
        }
        Ok(base_from_link)
    }

    /// Forward kinematics and the geometric Jacobian of the tip, both in the base frame.
    ///
    /// Rows 0..3 are the tip's linear velocity, rows 3..6 its angular velocity,
    /// per unit joint velocity.
    pub fn forward_with_jacobian(&self, q: &[f64]) -> Result<(Pose, Matrix6xX<f64>)> {
        self.check_len(q)?;
        let mut base_from_link = Pose::identity();
        // Joint axis (base frame) and origin of each moving joint.
        let mut axes = Vec::with_capacity(self.dof());
        for segment in &self.segments {
            base_from_link *= segment.parent_from_joint;
            if let Some(index) = segment.moving {
                let joint = &self.joints[index];
                let axis_base = base_from_link.rotation * joint.axis.into_inner();
                axes.push((joint.kind, axis_base, base_from_link.translation.vector));
                base_from_link *= joint.motion(q[index]);
            }
        }
        let tip = base_from_link.translation.vector;
        let mut jacobian = Matrix6xX::zeros(self.dof());
        for (column, (kind, axis, origin)) in axes.iter().enumerate() {
            let (linear, angular) = match kind {
                JointKind::Revolute => (axis.cross(&(tip - origin)), *axis),
                JointKind::Prismatic => (*axis, Vector3::zeros()),
            };
            jacobian.fixed_view_mut::<3, 1>(0, column).copy_from(&linear);
            jacobian.fixed_view_mut::<3, 1>(3, column).copy_from(&angular);
        }
        Ok((base_from_link, jacobian))
    }

    /// The chain with a correction applied: each moving joint's origin
    /// translated by `origin_m` (parent link frame), then turned (or, for a
    /// prismatic joint, shifted) by its zero offset about its axis, so that
    /// `corrected.forward(q)` is the tip at readings `q + zero`.
    pub fn corrected(&self, correction: &KinematicCorrection) -> Chain {
        let mut corrected = self.clone();
        for segment in &mut corrected.segments {
            let Some(index) = segment.moving else { continue };
            segment.parent_from_joint.translation.vector += correction.origin_of(index);
            segment.parent_from_joint *= self.joints[index].motion(correction.zero_of(index));
        }
        corrected
    }

    /// The tip of the chain under `correction` at joint readings `q`, with its
    /// derivatives by the joints (equal to those by the zero offsets) and by
    /// each moving joint's origin translation.
    pub fn tip_parameter_jacobian(&self, q: &[f64], correction: &KinematicCorrection) -> Result<TipParameterJacobian> {
        self.check_len(q)?;
        let mut base_from_link = Pose::identity();
        let mut axes = Vec::with_capacity(self.dof());
        let mut base_from_parent = Vec::with_capacity(self.dof());
        for segment in &self.segments {
            match segment.moving {
                Some(index) => {
                    base_from_parent.push(base_from_link.rotation.to_rotation_matrix().into_inner());
                    let mut origin = segment.parent_from_joint;
                    origin.translation.vector += correction.origin_of(index);
                    base_from_link *= origin;
                    let joint = &self.joints[index];
                    let axis_base = base_from_link.rotation * joint.axis.into_inner();
                    axes.push((joint.kind, axis_base, base_from_link.translation.vector));
                    base_from_link *= joint.motion(q[index] + correction.zero_of(index));
                }
                None => base_from_link *= segment.parent_from_joint,
            }
        }
        let tip_m = base_from_link.translation.vector;
        let mut joints = Matrix3xX::zeros(self.dof());
        for (column, (kind, axis, origin)) in axes.iter().enumerate() {
            let linear = match kind {
                JointKind::Revolute => axis.cross(&(tip_m - origin)),
                JointKind::Prismatic => *axis,
            };
            joints.set_column(column, &linear);
        }
        Ok(TipParameterJacobian {
            tip_m,
            joints,
            base_from_parent,
        })
    }

    /// The tip position (base frame) and its 3×n position Jacobian.
    pub fn position_jacobian(&self, q: &[f64]) -> Result<(Vector3<f64>, Matrix3xX<f64>)> {
        let (pose, jacobian) = self.forward_with_jacobian(q)?;
        Ok((pose.translation.vector, jacobian.fixed_rows::<3>(0).into_owned()))
    }

    /// The joint torques (N·m) or forces (N) that hold the chain still
    /// against gravity at `q`: `∂V/∂q` with `V = −Σ mᵢ g·pᵢ`. `mass_of` gives a
    /// link's centre of mass (link frame, m) and mass (kg); `gravity` is in the
    /// base frame (m/s²).
    pub fn gravity_torques(&self, q: &[f64], mass_of: &LinkMass, gravity: &Vector3<f64>) -> Result<Vec<f64>> {
        self.check_len(q)?;
        let mut base_from_link = Pose::identity();
        let mut axes: Vec<(JointKind, Vector3<f64>, Vector3<f64>)> = Vec::with_capacity(self.dof());
        let mut torques = vec![0.0; self.dof()];
        let mut add_link = |base_from_link: &Pose, name: &str, axes: &[(JointKind, Vector3<f64>, Vector3<f64>)]| {
            let Some((com_link, mass)) = mass_of(name) else { return };
            let com = base_from_link.transform_point(&com_link.into()).coords;
            let weight = gravity * mass;
            for (torque, (kind, axis, origin)) in torques.iter_mut().zip(axes) {
                let velocity = match kind {
                    JointKind::Revolute => axis.cross(&(com - origin)),
                    JointKind::Prismatic => *axis,
                };
                *torque -= weight.dot(&velocity);
            }
        };
        add_link(&base_from_link, &self.base_link, &axes);
        for segment in &self.segments {
            base_from_link *= segment.parent_from_joint;
            if let Some(index) = segment.moving {
                let joint = &self.joints[index];
                axes.push((
                    joint.kind,
                    base_from_link.rotation * joint.axis.into_inner(),
                    base_from_link.translation.vector,
                ));
                base_from_link *= joint.motion(q[index]);
            }
            add_link(&base_from_link, &segment.child_link, &axes);
        }
        Ok(torques)
    }

    /// Joint values clamped into their limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (value, joint) in q.iter_mut().zip(&self.joints) {
            *value = value.clamp(joint.lower, joint.upper);
        }
    }

    /// The first joint whose value lies outside its limits, with that value.
    pub fn first_out_of_limits(&self, q: &[f64]) -> Option<(usize, f64)> {
        q.iter()
            .zip(&self.joints)
            .position(|(value, joint)| *value < joint.lower || *value > joint.upper)
            .map(|index| (index, q[index]))
    }

    /// Damped-least-squares inverse kinematics from the start `q_start`, with
    /// joints kept within their limits. Returns joint values whose tip reaches
    /// `base_from_target` within the tolerances of `options`.
    pub fn inverse_kinematics(
        &self,
        base_from_target: &Pose,
        q_start: &[f64],
        options: &IkOptions,
    ) -> Result<Vec<f64>> {
        self.check_len(q_start)?;
        let mut q = q_start.to_vec();
        self.clamp_to_limits(&mut q);
        let rows = if options.position_only { 3 } else { 6 };
        let mut position_error_m = f64::INFINITY;
        let mut rotation_error_rad = f64::INFINITY;
        for _ in 0..options.max_iterations {
            let (pose, jacobian) = self.forward_with_jacobian(&q)?;
            let dp = base_from_target.translation.vector - pose.translation.vector;
            let mut jacobian = jacobian;
            let dr = if options.free_spin_about_tip_z {
                // Align the tip z axes; spin about them is free.
                let z_now = pose.rotation * Vector3::z();
                let z_goal = base_from_target.rotation * Vector3::z();
                let projection = nalgebra::Matrix3::identity() - z_now * z_now.transpose();
                let angular = projection * jacobian.fixed_rows::<3>(3);
                jacobian.fixed_rows_mut::<3>(3).copy_from(&angular);
                let axis = z_now.cross(&z_goal);
                let angle = axis.norm().atan2(z_now.dot(&z_goal));
                axis.try_normalize(1e-15).map_or(Vector3::zeros(), |a| a * angle)
            } else {
                (base_from_target.rotation * pose.rotation.inverse()).scaled_axis()
            };
            position_error_m = dp.norm();
            rotation_error_rad = if options.position_only { 0.0 } else { dr.norm() };
            if position_error_m <= options.tolerance_m && rotation_error_rad <= options.tolerance_rad {
                return Ok(q);
            }
            let error = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            let e = DVector::from_iterator(rows, error.iter().take(rows).copied());
            let j = DMatrix::from_fn(rows, self.dof(), |r, c| jacobian[(r, c)]);
            let jjt = &j * j.transpose() + DMatrix::identity(rows, rows) * options.damping.powi(2);
            let Some(solved) = jjt.lu().solve(&e) else {
                break;
            };
            let mut dq = j.transpose() * solved;
            let largest = dq.amax();
            if largest > options.max_step {
                dq *= options.max_step / largest;
            }
            for (value, step) in q.iter_mut().zip(dq.iter()) {
                *value += step;
            }
            self.clamp_to_limits(&mut q);
        }
        Err(Error::IkNotConverged {
            tip_link: self.tip_link.clone(),
            iterations: options.max_iterations,
            position_error_m,
            rotation_error_rad,
        })
    }
}

/// Joint values that put the needle tip at `tip_base_m` (base frame, m)
/// with the needle along `-needle_axis_base` (into the cup; spin about it
/// free) for arms of 6 or more axes, or anywhere (position only) for fewer:
/// the controllers' IK, to 1e-9 m and 1e-9 rad, from `start`.
pub fn needle_joints(
    chain: &Chain,
    tip_base_m: &Vector3<f64>,
    needle_axis_base: &Vector3<f64>,
    start: &[f64],
) -> Result<Vec<f64>> {
    let full_pose = chain.dof() >= 6;
    let rotation = UnitQuaternion::rotation_between(&Vector3::z(), &(-needle_axis_base))
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let target = Pose::from_parts((*tip_base_m).into(), rotation);
    let options = IkOptions {
        position_only: !full_pose,
        free_spin_about_tip_z: true,
        tolerance_m: 1e-9,
        tolerance_rad: 1e-9,
        ..IkOptions::default()
    };
    chain.inverse_kinematics(&target, start, &options)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A planar two-link arm: link lengths 1 and 0.5 about z, then a prismatic z.
    fn planar_arm() -> Chain {
        let revolute = |name: &str| ChainJoint {
            name: name.into(),
            kind: JointKind::Revolute,
            axis: Vector3::z_axis(),
            lower: -3.0,
            upper: 3.0,
        };
        Chain {
            base_link: "base".into(),
            tip_link: "tip".into(),
            joints: vec![
                revolute("j1"),
                revolute("j2"),
                ChainJoint {
                    name: "j3".into(),
                    kind: JointKind::Prismatic,
                    axis: -Vector3::z_axis(),
                    lower: 0.0,
                    upper: 0.2,
                },
            ],
            segments: vec![
                Segment {
                    joint_name: "j1".into(),
                    parent_from_joint: Pose::identity(),
                    moving: Some(0),
                    child_link: "l1".into(),
                },
                Segment {
                    joint_name: "j2".into(),
                    parent_from_joint: Pose::translation(1.0, 0.0, 0.0),
                    moving: Some(1),
                    child_link: "l2".into(),
                },
                Segment {
                    joint_name: "j3".into(),
                    parent_from_joint: Pose::translation(0.5, 0.0, 0.0),
                    moving: Some(2),
                    child_link: "l3".into(),
                },
                Segment {
                    joint_name: "tool".into(),
                    parent_from_joint: Pose::translation(0.0, 0.0, -0.1),
                    moving: None,
                    child_link: "tip".into(),
                },
            ],
        }
    }

    #[test]
    fn forward_planar_arm() {
        let chain = planar_arm();
        let pose = chain.forward(&[std::f64::consts::FRAC_PI_2, 0.0, 0.05]).unwrap();
        let p = pose.translation.vector;
        assert!((p - Vector3::new(0.0, 1.5, -0.15)).norm() < 1e-12);
    }

    #[test]
    fn gravity_torques_are_the_gradient_of_potential_energy() {
        let chain = planar_arm();
        // Tilt gravity so that the revolute joints feel it too.
        let gravity = Vector3::new(3.0, -1.0, -9.0);
        let mass_of = |name: &str| match name {
            "l1" => Some((Vector3::new(0.5, 0.0, 0.0), 2.0)),
            "l2" => Some((Vector3::new(0.2, 0.1, 0.0), 1.0)),
            "tip" => Some((Vector3::new(0.0, 0.0, 0.05), 0.5)),
            _ => None,
        };
        let potential = |q: &[f64]| {
            let mut pose = Pose::identity();
            let mut energy = 0.0;
            for segment in &chain.segments {
                pose *= segment.parent_from_joint;
                if let Some(i) = segment.moving {
                    pose *= chain.joints[i].motion(q[i]);
                }
                if let Some((com, mass)) = mass_of(&segment.child_link) {
                    energy -= mass * gravity.dot(&pose.transform_point(&com.into()).coords);
                }
            }
            energy
        };
        let q = [0.3, -0.7, 0.05];
        let torques = chain.gravity_torques(&q, &mass_of, &gravity).unwrap();
        for j in 0..3 {
            let h = 1e-6;
            let mut plus = q;
            let mut minus = q;
            plus[j] += h;
            minus[j] -= h;
            let numeric = (potential(&plus) - potential(&minus)) / (2.0 * h);
            assert!(
                (torques[j] - numeric).abs() < 1e-6,
                "joint {j}: {} vs {numeric}",
                torques[j]
            );
        }
    }

    #[test]
    fn tip_parameter_jacobian_matches_finite_differences() {
        let chain = planar_arm();
        let q = [0.4, -0.9, 0.07];
        let correction = KinematicCorrection {
            zero: vec![1e-3, -2e-3, 5e-4],
            origin_m: vec![
                Vector3::new(1e-3, -1e-3, 2e-3),
                Vector3::new(-2e-3, 1e-3, 0.0),
                Vector3::new(0.0, 3e-3, -1e-3),
            ],
        };
        let analytic = chain.tip_parameter_jacobian(&q, &correction).unwrap();
        let corrected_tip = chain.corrected(&correction).forward(&q).unwrap().translation.vector;
        assert!((corrected_tip - analytic.tip_m).norm() < 1e-14);
        let tip = |c: &KinematicCorrection| chain.tip_parameter_jacobian(&q, c).unwrap().tip_m;
        let h = 1e-7;
        for joint in 0..3 {
            let mut plus = correction.clone();
            let mut minus = correction.clone();
            plus.zero[joint] += h;
            minus.zero[joint] -= h;
            let numeric = (tip(&plus) - tip(&minus)) / (2.0 * h);
            assert!(
                (numeric - analytic.joints.column(joint)).norm() < 1e-8,
                "zero of joint {joint}"
            );
            for axis in 0..3 {
                let mut plus = correction.clone();
                let mut minus = correction.clone();
                plus.origin_m[joint][axis] += h;
                minus.origin_m[joint][axis] -= h;
                let numeric = (tip(&plus) - tip(&minus)) / (2.0 * h);
                let column = analytic.base_from_parent[joint].column(axis).into_owned();
                assert!((numeric - column).norm() < 1e-8, "origin {axis} of joint {joint}");
            }
        }
    }

    #[test]
    fn wrong_joint_count_is_an_error() {
        let err = planar_arm().forward(&[0.0]).unwrap_err().to_string();
        assert_eq!(err, "chain to 'tip' has 3 joints, got 1 values");
    }

    #[test]
    fn ik_respects_limits_and_reports_failure() {
        let chain = planar_arm();
        // Out of reach (2 m): IK must fail, not return garbage.
        let target = Pose::translation(2.0, 0.0, -0.1);
        let options = IkOptions {
            position_only: true,
            ..IkOptions::default()
        };
        let err = chain
            .inverse_kinematics(&target, &[0.1, 0.1, 0.0], &options)
            .unwrap_err();
        assert!(err.to_string().contains("did not converge"), "{err}");
        // Reachable: converges within tolerance and within limits.
        let target = Pose::translation(0.9, 0.7, -0.2);
        let q = chain.inverse_kinematics(&target, &[0.1, 0.5, 0.0], &options).unwrap();
        assert!(chain.first_out_of_limits(&q).is_none());
        let reached = chain.forward(&q).unwrap().translation.vector;
        assert!((reached - target.translation.vector).norm() < 1e-10);
    }
}
