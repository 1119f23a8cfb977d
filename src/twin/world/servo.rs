//! The arms' joint servos: rapier's implicit joint spring and damping
//! while a servo's force stays well within its limit, its clamped motor
//! when the force nears the limit, and each joint's limit constraint only
//! while the joint can reach a limit within the step.
//!
//! A servo `τ = k·(q* − q) − d·q̇` on the multibody's own implicit spring
//! (`k·dt²` and `d·dt` on the mass matrix's diagonal, as MuJoCo integrates
//! a position actuator) adds no constraint row to the solver, where
//! rapier's motor adds one per joint and substep (its effective mass, a
//! solve with the multibody's mass matrix, and its iterations). The motor
//! stays for a servo near its `max_force`, which the spring cannot clamp.
//! A limit row of a joint inside its range carries no impulse, so leaving
//! it out while the joint cannot reach the limit within the step changes
//! nothing but the cost.

use rapier3d_f64::prelude::*;

use super::TwinWorld;
use crate::robot::JointKind;

/// A servo whose force `|k·(q* − q) − d·q̇|` exceeds this share of its
/// `max_force` drives through rapier's clamped motor.
const SATURATION_ENGAGE: f64 = 0.5;
/// ... and back on the implicit spring below this share.
const SATURATION_RELEASE: f64 = 0.25;
/// A joint closer to a limit than this (rad or m) plus twice the distance it
/// covers in a step at its speed keeps its limit constraint.
const LIMIT_MARGIN: f64 = 0.01;

/// One joint's servo as the twin drives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointServo {
    /// The target, rad or m.
    pub target: f64,
    /// Driving through rapier's clamped motor (its force near `max_force`).
    pub saturated: bool,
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
    /// Puts joint `joint` of `arm` on the implicit spring or the motor as
    /// its servo state says, with the arm's gains, and its limit
    /// constraint in or out.
    pub(super) fn configure_joint_servo(&mut self, arm: usize, joint: usize) {
        let arm = &self.arms[arm];
        let (stiffness, damping) = arm.gains;
        let servo = arm.servos[joint];
        let axis = joint_axis(arm.kinds[joint]);
        let max_force = arm.max_force;
        let Some((multibody, id)) = self.multibody_joints.get_mut(arm.joints[joint]) else {
            return;
        };
        let Some(dof) = multibody.link(id).map(|link| link.assembly_id()) else {
            return;
        };
        let (spring, joint_damping) = if servo.saturated {
            (0.0, 0.0)
        } else {
            (stiffness, damping)
        };
        if let Some(link) = multibody.link_mut(id) {
            link.joint.set_spring(axis as usize, spring, servo.target);
            let data = &mut link.joint.data;
            if servo.saturated {
                data.set_motor_model(axis, MotorModel::ForceBased)
                    .set_motor_position(axis, servo.target, stiffness, damping)
                    .set_motor_max_force(axis, max_force);
            } else {
                data.motor_axes.remove(axis.into());
            }
            match servo.limits {
                Some(limits) if servo.limit_active => {
                    data.set_limits(axis, limits);
                }
                _ => data.limit_axes.remove(axis.into()),
            }
        }
        if let Some(slot) = multibody.damping_mut().get_mut(dof) {
            *slot = joint_damping;
        }
    }

    /// Before a step: every awake arm's servos onto the motor where their
    /// force nears `max_force` (off it well below), and each joint's limit
    /// constraint in where the joint may reach a limit within `dt`.
    pub(super) fn update_arm_servos(&mut self) {
        let dt = self.params.dt;
        for arm in 0..self.arms.len() {
            if self.arm_is_sleeping(arm) {
                continue;
            }
            let q = self.arm_joints(arm);
            let q_dot = self.arm_joint_velocities(arm);
            let (stiffness, damping) = self.arms[arm].gains;
            let max_force = self.arms[arm].max_force;
            for joint in 0..q.len() {
                let servo = self.arms[arm].servos[joint];
                let force = (stiffness * (servo.target - q[joint]) - damping * q_dot[joint]).abs();
                let saturated = if servo.saturated {
                    force > SATURATION_RELEASE * max_force
                } else {
                    force > SATURATION_ENGAGE * max_force
                };
                let limit_active = servo.limits.is_some_and(|[lower, upper]| {
                    let margin = LIMIT_MARGIN + 2.0 * q_dot[joint].abs() * dt;
                    q[joint] < lower + margin || q[joint] > upper - margin
                });
                if saturated != servo.saturated || limit_active != servo.limit_active {
                    let servo = &mut self.arms[arm].servos[joint];
                    servo.saturated = saturated;
                    servo.limit_active = limit_active;
                    self.configure_joint_servo(arm, joint);
                }
            }
        }
    }
}
