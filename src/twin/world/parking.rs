//! Parking: an idle arm that sleeps, and the locked stand, taken out of
//! rapier's multibody set until they are commanded again.
//!
//! Rapier runs the forward kinematics of every multibody at the start of
//! every step, asleep or not (its `PhysicsPipeline::step`: "TODO: do this
//! only on user-change"): parking the idle arm and the locked stand takes
//! paper-exp1's episode from 518.3 to 484.6 M instructions. A parked
//! chain's joints are removed and its bodies stay where they are, asleep
//! (rapier skips sleeping bodies); unparking inserts the same joints again
//! in the same order, with the coordinates, generalized velocities, damping
//! and armature they had. A one-DOF joint's rotation is a function of its
//! coordinate, so an arm goes on as it would have on waking: with the arms
//! alone parked, the shipped scenes' readings were the same to the byte.
//! With the stand parked too, its moves lock at other points within
//! `stand_lock_tolerance` of their goals: the shipped scenes' stand
//! readings moved by up to 0.14 µm (or µrad), and each scene's readings lie
//! as close to the converged reference as before (docs/performance.md).
//!
//! An arm parks only with no contact pair on its needle (no cup within its
//! bounding box), so that nothing touches its free, sleeping bodies; the
//! locked stand's cups hang on their anchors, and only arm-link sensors
//! meet its parts. A parked body that something wakes all the same is put
//! back where its joints hold it (its chain unparks) before the next step.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use super::{TwinWorld, set_coordinates};

/// One joint of a parked chain, as it was when parked.
#[derive(Debug, Clone)]
struct ParkedJoint {
    handle: MultibodyJointHandle,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    joint: GenericJoint,
    /// The joint's coordinate, rad or m.
    coordinate: f64,
}

/// A multibody chain taken out of the multibody set (see the module docs).
#[derive(Debug, Clone)]
pub(super) struct ParkedChain {
    /// In chain order, from the root.
    joints: Vec<ParkedJoint>,
    velocities: na::DVector<f64>,
    damping: na::DVector<f64>,
    armature: na::DVector<f64>,
    self_contacts: bool,
}

impl ParkedChain {
    /// The coordinate (rad or m) and velocity of the parked joint `handle`, if it is one.
    pub(super) fn joint(&self, handle: MultibodyJointHandle) -> Option<(f64, f64)> {
        let index = self.joints.iter().position(|j| j.handle == handle)?;
        Some((
            self.joints[index].coordinate,
            self.velocities.get(index).copied().unwrap_or(0.0),
        ))
    }
}

impl TwinWorld {
    /// Takes the multibody of `joints` (a whole chain, in order from its
    /// fixed root; `revolute` per joint) out of the multibody set, its
    /// bodies asleep where they are. `None` (and nothing changed) if a joint
    /// is not in the set or the chain is not its whole multibody.
    fn park(&mut self, joints: &[MultibodyJointHandle], revolute: &[bool]) -> Option<ParkedChain> {
        let first = *joints.first()?;
        let (multibody, _) = self.multibody_joints.get(first)?;
        if multibody.num_links() != joints.len() + 1 || multibody.ndofs() != joints.len() {
            return None;
        }
        let velocities = multibody.generalized_velocity().clone_owned();
        let damping = multibody.damping().clone();
        let armature = multibody.armature().clone();
        let self_contacts = multibody.self_contacts_enabled();
        let mut parked = Vec::with_capacity(joints.len());
        for (&handle, &revolute) in joints.iter().zip(revolute) {
            let (multibody, id) = self.multibody_joints.get(handle)?;
            let link = multibody.link(id)?;
            let parent = multibody.link(link.parent_id()?)?.rigid_body_handle();
            parked.push(ParkedJoint {
                handle,
                parent,
                child: link.rigid_body_handle(),
                joint: link.joint.data,
                coordinate: self.joint_coordinate(handle, revolute),
            });
        }
        // From the tip back, so that no removal splits the chain.
        for joint in parked.iter().rev() {
            self.multibody_joints.remove(joint.handle, false);
        }
        for joint in &parked {
            if let Some(body) = self.bodies.get_mut(joint.child) {
                body.sleep();
            }
        }
        Some(ParkedChain {
            joints: parked,
            velocities,
            damping,
            armature,
            self_contacts,
        })
    }

    /// Puts a parked chain back: its joints inserted in order (the same
    /// handles), its multibody as it was, awake.
    fn unpark(&mut self, parked: &ParkedChain) {
        for joint in &parked.joints {
            // The same bodies in the same order: the insertion cannot close a loop.
            let _ = self
                .multibody_joints
                .insert(joint.parent, joint.child, joint.joint, true);
        }
        let Some(first) = parked.joints.first() else {
            return;
        };
        let coordinates: Vec<f64> = parked.joints.iter().map(|j| j.coordinate).collect();
        if let Some(link_id) = self.multibody_joints.rigid_body_link(first.child)
            && let Some(multibody) = self.multibody_joints.get_multibody_mut(link_id.multibody)
        {
            multibody.set_self_contacts_enabled(parked.self_contacts);
            // Its forward kinematics first settles the fixed root (a new
            // multibody counts six root DOFs until then).
            set_coordinates(multibody, &self.bodies, &coordinates);
            if multibody.ndofs() == parked.velocities.len() {
                multibody.damping_mut().copy_from(&parked.damping);
                multibody.armature_mut().copy_from(&parked.armature);
                multibody.generalized_velocity_mut().copy_from(&parked.velocities);
            }
            multibody.update_rigid_bodies(&mut self.bodies, true);
        }
        for joint in &parked.joints {
            if let Some(body) = self.bodies.get_mut(joint.child) {
                body.wake_up(true);
            }
        }
    }

    /// After a step: parks every arm rapier has put to sleep (each of its
    /// moving bodies) whose needle has no contact pair (a cup within its
    /// bounding box) and the locked stand asleep, and unparks a parked arm
    /// or stand one of whose bodies something woke.
    pub(super) fn park_sleeping(&mut self) {
        self.unpark_woken_stand();
        for arm in 0..self.arms.len() {
            let asleep = self.all_asleep(self.arms[arm].joint_frames.iter().map(|(_, child, _)| *child));
            if self.arms[arm].parked.is_some() {
                if !asleep {
                    self.unpark_arm(arm);
                }
                continue;
            }
            let near_cup = self
                .narrow_phase
                .contact_pairs_with(self.arms[arm].tip_collider)
                .next()
                .is_some();
            if !asleep || near_cup {
                continue;
            }
            let joints = self.arms[arm].joints.clone();
            let revolute: Vec<bool> = self.arms[arm]
                .kinds
                .iter()
                .map(|kind| *kind == crate::robot::JointKind::Revolute)
                .collect();
            self.arms[arm].parked = self.park(&joints, &revolute);
        }
    }

    /// Unparks an arm if it is parked (before anything commands it).
    pub(super) fn unpark_arm(&mut self, arm: usize) {
        if let Some(parked) = self.arms[arm].parked.take() {
            self.unpark(&parked);
        }
    }

    /// Whether an arm is parked (asleep, out of rapier's multibody set).
    pub fn arm_is_parked(&self, arm: usize) -> bool {
        self.arms[arm].parked.is_some()
    }

    /// Parks the locked stand (asleep; its cups hang on their anchors).
    pub(super) fn park_stand(&mut self) {
        if self.stand.parked.is_none() {
            let joints = self.stand.joints;
            self.stand.parked = self.park(&joints, &[false, true, false]);
        }
    }

    /// Unparks the stand if it is parked (before anything commands it).
    pub(super) fn unpark_stand(&mut self) {
        if let Some(parked) = self.stand.parked.take() {
            self.unpark(&parked);
        }
    }

    /// Unparks the stand if something woke one of its bodies, and parks
    /// the locked stand again once rapier has put it back to sleep.
    fn unpark_woken_stand(&mut self) {
        let asleep = self.all_asleep(self.stand.bodies[1..].iter().copied());
        if self.stand.parked.is_some() && !asleep {
            self.unpark_stand();
        } else if self.stand.parked.is_none() && self.stand.locked_at.is_some() && asleep {
            self.park_stand();
        }
    }

    /// Whether every one of `bodies` is in the world and asleep.
    fn all_asleep(&self, mut bodies: impl Iterator<Item = RigidBodyHandle>) -> bool {
        bodies.all(|body| self.bodies.get(body).is_some_and(|b| b.is_sleeping()))
    }

    /// Whether the stand is parked (locked and asleep, out of rapier's multibody set).
    pub fn stand_is_parked(&self) -> bool {
        self.stand.parked.is_some()
    }
}
