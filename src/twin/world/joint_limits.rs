//! The arms' joint limits in rapier's solver only while a joint can reach
//! one within the step. A limit row of a joint inside its range carries no
//! impulse, so leaving it out while the joint cannot reach the limit
//! changes nothing but the cost: a solver row, with a solve against the
//! multibody's mass matrix, per joint and substep. (The servos stay
//! rapier's force-based motors: docs/performance.md says why its implicit
//! joint springs were not kept.)

use rapier3d_f64::prelude::*;

use super::TwinWorld;
use crate::robot::JointKind;

/// A joint closer to a limit than this (rad or m) plus twice the distance it
/// covers in a step at its speed keeps its limit constraint.
const LIMIT_MARGIN: f64 = 0.01;

/// One moving joint's travel limits as the twin hands them to rapier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimit {
    /// Lower and upper travel, rad or m.
    pub range: [f64; 2],
    /// Whether the limit constraint is in the solver this step.
    pub active: bool,
}

/// A joint's axis in rapier's joint frame.
pub(super) fn joint_axis(kind: JointKind) -> JointAxis {
    match kind {
        JointKind::Revolute => JointAxis::AngX,
        JointKind::Prismatic => JointAxis::LinX,
    }
}

impl TwinWorld {
    /// Before a step: each awake arm joint's limit constraint in where the
    /// joint may reach a limit within `dt`, out elsewhere.
    pub(super) fn update_arm_limits(&mut self) {
        let dt = self.params.dt;
        for arm in 0..self.arms.len() {
            if self.arms[arm].limits.iter().all(Option::is_none) || self.arm_is_sleeping(arm) {
                continue;
            }
            let q = self.arm_joints(arm);
            let q_dot = self.arm_joint_velocities(arm);
            for joint in 0..q.len() {
                let Some(limit) = self.arms[arm].limits[joint] else {
                    continue;
                };
                let margin = LIMIT_MARGIN + 2.0 * q_dot[joint].abs() * dt;
                let active = q[joint] < limit.range[0] + margin || q[joint] > limit.range[1] - margin;
                if active != limit.active {
                    self.set_joint_limit(arm, joint, JointLimit { active, ..limit });
                }
            }
        }
    }

    /// Puts joint `joint` of `arm`'s limit constraint in or out of the solver.
    fn set_joint_limit(&mut self, arm: usize, joint: usize, limit: JointLimit) {
        self.arms[arm].limits[joint] = Some(limit);
        let axis = joint_axis(self.arms[arm].kinds[joint]);
        if let Some((multibody, id)) = self.multibody_joints.get_mut(self.arms[arm].joints[joint])
            && let Some(link) = multibody.link_mut(id)
        {
            if limit.active {
                link.joint.data.set_limits(axis, limit.range);
            } else {
                link.joint.data.limit_axes.remove(axis.into());
            }
        }
    }
}
