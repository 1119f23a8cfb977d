//! The arms' joint servos: rapier's force-based motor per joint (`τ = k·(q*
//! − q) − d·q̇`, clamped to `max_force`), and each joint's limit constraint
//! only while the joint can reach a limit within the step: a limit row of a
//! joint inside its range carries no impulse, so leaving it out while the
//! joint cannot reach the limit changes nothing but the cost (a solver row,
//! with a solve against the multibody's mass matrix, per joint and
//! substep).
//!
//! Tried and not kept: the servo as rapier's implicit multibody joint
//! spring and damping (no solver row; the motor only near `max_force`). It
//! read the shipped scenes within 0.3 µrad, but a ball held off the axis by
//! friction (paper-exp1's arm6, 45°, μ 0.3, 20 000 N/m, 20 N, 2 mm) crept
//! on for 37 s on 192 facets and 109 s on the cone where the motor's rests
//! in 3.2 s, 0.3 to 0.6 mm from it.

use rapier3d_f64::prelude::*;

use super::TwinWorld;
use crate::robot::JointKind;

/// A joint closer to a limit than this (rad or m) plus twice the distance it
/// covers in a step at its speed keeps its limit constraint.
const LIMIT_MARGIN: f64 = 0.01;

/// One joint's servo as the twin drives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointServo {
    /// The target, rad or m.
    pub target: f64,
    /// The joint's travel limits, rad or m (`None`: unlimited).
    pub limits: Option<[f64; 2]>,
    /// Whether the limit constraint is in the solver this step.
    pub limit_active: bool,
}

/// The joint's axis in rapier's joint frame.
fn joint_axis(kind: JointKind) -> JointAxis {
    match kind {
        JointKind::Revolute => JointAxis::AngX,
        JointKind::Prismatic => JointAxis::LinX,
    }
}

impl TwinWorld {
    /// Sets joint `joint` of `arm`'s motor to its servo target with the
    /// arm's gains and force limit, and its limit constraint in or out.
    pub(super) fn configure_joint_servo(&mut self, arm: usize, joint: usize) {
        let arm = &self.arms[arm];
        let (stiffness, damping) = arm.gains;
        let servo = arm.servos[joint];
        let axis = joint_axis(arm.kinds[joint]);
        let max_force = arm.max_force;
        let Some((multibody, id)) = self.multibody_joints.get_mut(arm.joints[joint]) else {
            return;
        };
        if let Some(link) = multibody.link_mut(id) {
            let data = &mut link.joint.data;
            data.set_motor_position(axis, servo.target, stiffness, damping)
                .set_motor_max_force(axis, max_force);
            match servo.limits {
                Some(limits) if servo.limit_active => {
                    data.set_limits(axis, limits);
                }
                _ => data.limit_axes.remove(axis.into()),
            }
        }
    }

    /// Before a step: each awake arm joint's limit constraint in where the
    /// joint may reach a limit within `dt`, out elsewhere.
    pub(super) fn update_arm_limits(&mut self) {
        let dt = self.params.dt;
        for arm in 0..self.arms.len() {
            if self.arm_is_sleeping(arm) {
                continue;
            }
            let q = self.arm_joints(arm);
            let q_dot = self.arm_joint_velocities(arm);
            for joint in 0..q.len() {
                let servo = self.arms[arm].servos[joint];
                let limit_active = servo.limits.is_some_and(|[lower, upper]| {
                    let margin = LIMIT_MARGIN + 2.0 * q_dot[joint].abs() * dt;
                    q[joint] < lower + margin || q[joint] > upper - margin
                });
                if limit_active != servo.limit_active {
                    self.arms[arm].servos[joint].limit_active = limit_active;
                    self.configure_joint_servo(arm, joint);
                }
            }
        }
    }
}
