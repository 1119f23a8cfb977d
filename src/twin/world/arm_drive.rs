//! Driving and reading the arms: servo targets, gains, joint torques,
//! teleports, sleep, and the joints and needle tip as they are.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use crate::pose::Pose as NaPose;
use crate::robot::JointKind;

use super::{TwinWorld, joint_limits::joint_axis, set_coordinates, to_na};

impl TwinWorld {
    /// The joint coordinates of an arm (rad, m), in chain order.
    pub fn arm_joints(&self, arm: usize) -> Vec<f64> {
        let arm = &self.arms[arm];
        arm.joints
            .iter()
            .zip(&arm.kinds)
            .map(|(handle, kind)| self.joint_coordinate(*handle, *kind == JointKind::Revolute))
            .collect()
    }

    /// The joint velocities of an arm (rad/s, m/s), in chain order.
    pub fn arm_joint_velocities(&self, arm: usize) -> Vec<f64> {
        self.arms[arm]
            .joints
            .iter()
            .map(|handle| {
                if let Some((_, velocity)) = self.parked_joint(*handle) {
                    return velocity;
                }
                self.multibody_joints
                    .get(*handle)
                    .and_then(|(multibody, id)| multibody.link(id).map(|link| multibody.joint_velocity(link)))
                    .and_then(|velocity| velocity.iter().next().copied())
                    .unwrap_or(0.0)
            })
            .collect()
    }

    /// Sets an arm's servo targets (rad, m), with its gains now.
    pub fn set_arm_targets(&mut self, arm: usize, targets: &[f64]) {
        self.unpark_arm(arm);
        let (stiffness, damping) = self.arms[arm].gains;
        for ((handle, kind), target) in self.arms[arm].joints.iter().zip(&self.arms[arm].kinds).zip(targets) {
            if let Some((multibody, id)) = self.multibody_joints.get_mut(*handle)
                && let Some(link) = multibody.link_mut(id)
            {
                link.joint
                    .data
                    .set_motor_position(joint_axis(*kind), *target, stiffness, damping);
            }
        }
        // An idle arm may sleep (rapier skips it); a command wakes it.
        self.wake_arm(arm);
    }

    /// Whether rapier has put an arm to sleep (at rest; its contacts are
    /// not solved), parked or not.
    pub fn arm_is_sleeping(&self, arm: usize) -> bool {
        self.arm_is_parked(arm)
            || self
                .bodies
                .get(self.arms[arm].tip_body)
                .is_some_and(|body| body.is_sleeping())
    }

    /// Wakes an arm (and its island) up.
    pub fn wake_arm(&mut self, arm: usize) {
        self.unpark_arm(arm);
        let tip_body = self.arms[arm].tip_body;
        if let Some(body) = self.bodies.get_mut(tip_body) {
            body.wake_up(true);
        }
    }

    /// Applies joint torques (N·m, or N for prismatic joints) to an arm as
    /// equal and opposite body torques (forces at the joint origin) on each
    /// joint's child and parent link, the way a torque-controlled drive acts;
    /// `None` removes them. They stay until changed.
    pub fn set_arm_joint_torques(&mut self, arm: usize, torques: Option<&[f64]>) {
        if torques.is_some() {
            self.unpark_arm(arm);
        }
        let arm = &self.arms[arm];
        for (body, _) in &arm.bodies {
            if let Some(body) = self.bodies.get_mut(*body) {
                body.reset_forces(false);
                body.reset_torques(false);
            }
        }
        let Some(torques) = torques else { return };
        for ((kind, (parent, child, child_from_joint)), torque) in arm.kinds.iter().zip(&arm.joint_frames).zip(torques)
        {
            let Some(child_pose) = self.bodies.get(*child).map(|b| to_na(b.position())) else {
                continue;
            };
            let joint = child_pose * child_from_joint;
            let axis = joint.rotation * na::Vector3::x() * *torque;
            let axis = Vector::new(axis.x, axis.y, axis.z);
            let origin = joint.translation.vector;
            let origin = Vector::new(origin.x, origin.y, origin.z);
            for (handle, sign) in [(*child, 1.0), (*parent, -1.0)] {
                if let Some(body) = self.bodies.get_mut(handle) {
                    match kind {
                        JointKind::Revolute => body.add_torque(axis * sign, true),
                        JointKind::Prismatic => body.add_force_at_point(axis * sign, origin, true),
                    }
                }
            }
        }
    }

    /// Changes an arm's servo stiffness and damping (targets unchanged until the next command).
    pub fn set_arm_gains(&mut self, arm: usize, gains: (f64, f64)) {
        self.arms[arm].gains = gains;
    }

    /// Moves an arm to joint coordinates `q` at once (no dynamics) and sets
    /// its servo targets there, for static checks of a pose.
    pub fn teleport_arm(&mut self, arm: usize, q: &[f64]) {
        self.unpark_arm(arm);
        let current = self.arm_joints(arm);
        let delta: Vec<f64> = q.iter().zip(&current).map(|(a, b)| a - b).collect();
        if let Some(&first) = self.arms[arm].joints.first()
            && let Some(link_id) = self.multibody_joints.rigid_body_link(self.bodies_of_joint(first))
            && let Some(multibody) = self.multibody_joints.get_multibody_mut(link_id.multibody)
        {
            set_coordinates(multibody, &self.bodies, &delta);
            multibody.update_rigid_bodies(&mut self.bodies, true);
        }
        self.set_arm_targets(arm, q);
    }

    /// The world pose of an arm's needle tip centre.
    pub fn tip_pose(&self, arm: usize) -> NaPose {
        let arm = &self.arms[arm];
        to_na(self.bodies[arm.tip_body].position()) * arm.body_from_tip
    }

    /// The speed of an arm's needle tip centre, m/s.
    pub fn tip_speed(&self, arm: usize) -> f64 {
        let point = self.tip_pose(arm).translation.vector;
        let velocity: na::Vector3<f64> = self.bodies[self.arms[arm].tip_body]
            .velocity_at_point(point.into())
            .into();
        velocity.norm()
    }
}
