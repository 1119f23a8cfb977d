//! Driving and reading the stand: its motors, the lock (cups handed to
//! anchors), a compliant stand's cup moves, the bowed rail's guide, and
//! its coordinates and speed.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use crate::pose::Pose as NaPose;
use crate::stand::compliance::{CupLoad, CupMotion, StandPoints};

use super::{CUP_MOVE_S, CupMove, STAND_DAMPING, STAND_STIFFNESS, StandFlex, TwinWorld, to_na, to_pose};

impl StandFlex {
    /// The pose of cup `i`'s anchor at its current motion, world.
    fn anchor_pose(&self, i: usize) -> Option<NaPose> {
        let seat = self.points?.seats_m[i];
        let motion = self.now[i];
        let turn = na::UnitQuaternion::from_scaled_axis(motion.turn_rad);
        Some(
            na::Translation3::from(seat + motion.shift_m)
                * turn
                * na::Translation3::from(-seat)
                * self.locked_anchors[i],
        )
    }
}

impl TwinWorld {
    /// The stand's joint coordinates: (slide_m, rod_angle_rad, rod_length_m).
    pub fn stand_coordinates(&self) -> [f64; 3] {
        // Locked, the cups hang on fixed bodies placed at these coordinates.
        if let Some(locked) = self.stand.locked_at {
            return locked;
        }
        let [table, pivot, rod] = self.stand.joints;
        [
            self.joint_coordinate(table, false),
            self.joint_coordinate(pivot, true),
            self.joint_coordinate(rod, false),
        ]
    }

    /// Moves the unlocked stand's motor targets to `targets` (the stand's
    /// integral action, see `Runner::move_stand`), without touching its
    /// limits or cups; wakes the stand.
    pub fn retarget_stand(&mut self, targets: [f64; 3]) {
        self.unpark_stand();
        let axes = [JointAxis::LinX, JointAxis::AngX, JointAxis::LinX];
        for (i, axis) in axes.into_iter().enumerate() {
            if let Some((multibody, id)) = self.multibody_joints.get_mut(self.stand.joints[i])
                && let Some(link) = multibody.link_mut(id)
            {
                link.joint
                    .data
                    .set_motor_position(axis, targets[i], STAND_STIFFNESS, STAND_DAMPING);
            }
        }
        for body in self.stand.bodies {
            if let Some(body) = self.bodies.get_mut(body)
                && body.is_dynamic()
            {
                body.wake_up(true);
            }
        }
    }

    /// Drives the stand's motors to a pose; `lock` holds each joint at its
    /// current coordinate (limits closed), `lock = false` frees it to its range.
    ///
    /// Locking also hands each cup to a fixed body at its carrier's pose
    /// and puts the stand to sleep: a locked stand is rigid (its joint
    /// limits closed, its motors' targets where it stands), and with its
    /// cups fixed the needle's contacts no longer couple the arm's dynamics
    /// to the stand's, so the solver works on one multibody instead of two.
    /// While locked, [`TwinWorld::stand_coordinates`] are those it was
    /// locked at: where the cups are. Unlocking hands the cups back.
    pub fn command_stand(&mut self, targets: [f64; 3], lock: bool) {
        self.unpark_stand();
        self.stand.locked_at = None;
        let current = self.stand_coordinates();
        let targets = if lock { current } else { targets };
        let axes = [JointAxis::LinX, JointAxis::AngX, JointAxis::LinX];
        for i in 0..3 {
            let handle = self.stand.joints[i];
            let range = self.stand.ranges[i];
            if let Some((multibody, id)) = self.multibody_joints.get_mut(handle)
                && let Some(link) = multibody.link_mut(id)
            {
                link.joint
                    .data
                    .set_motor_position(axes[i], targets[i], STAND_STIFFNESS, STAND_DAMPING);
                let limits = if lock { [current[i], current[i]] } else { range };
                link.joint.data.set_limits(axes[i], limits);
            }
        }
        self.stand.locked_at = lock.then_some(current);
        for i in 0..2 {
            let carrier = self.stand.cup_carriers[i];
            let holder = if lock {
                let anchor = self.stand.cup_anchors[i];
                let pose = self.bodies.get(carrier).map(|b| *b.position());
                if let (Some(pose), Some(body)) = (pose, self.bodies.get_mut(anchor)) {
                    body.set_position(pose, false);
                }
                anchor
            } else {
                carrier
            };
            self.colliders
                .set_parent(self.stand.cups[i], Some(holder), &mut self.bodies);
        }
        self.lock_flex(lock);
        for body in self.stand.bodies {
            if let Some(body) = self.bodies.get_mut(body)
                && body.is_dynamic()
            {
                if lock {
                    body.sleep();
                } else {
                    body.wake_up(true);
                }
            }
        }
        if lock {
            self.park_stand();
        }
    }

    /// A compliant stand's parts where the lock holds them (or released, for
    /// a moving stand); locked, the cups sit where the rod's own weight puts them.
    fn lock_flex(&mut self, lock: bool) {
        let points = if lock { self.stand_points() } else { None };
        let anchors = self
            .stand
            .cup_anchors
            .map(|anchor| self.bodies.get(anchor).map(|b| to_na(b.position())));
        let Some(flex) = self.stand.flex.as_mut() else {
            return;
        };
        flex.points = points;
        flex.locked_anchors = anchors.map(|pose| pose.unwrap_or_else(NaPose::identity));
        let sagged = points.map_or([CupMotion::default(); 2], |points| {
            flex.compliance.cup_motions(&points, &[CupLoad::NONE; 2])
        });
        flex.from = sagged;
        flex.to = sagged;
        flex.now = sagged;
        flex.moving_s = 0.0;
        if lock {
            let poses = std::array::from_fn::<_, 2, _>(|i| flex.anchor_pose(i));
            for (anchor, pose) in self.stand.cup_anchors.into_iter().zip(poses) {
                if let (Some(body), Some(pose)) = (self.bodies.get_mut(anchor), pose) {
                    body.set_position(to_pose(&pose), false);
                }
            }
        }
    }

    /// Where the stand's compliant parts are at the stand's coordinates,
    /// world: the stand chain's points (`StandChain::points`) in the rail
    /// body's frame, which is the stand frame.
    fn stand_points(&self) -> Option<StandPoints> {
        // The rail body is the stand frame; the chain places the rest.
        let world_from_stand = to_na(self.bodies.get(self.stand.bodies[0])?.position());
        let gravity_world = na::Vector3::new(self.gravity.x, self.gravity.y, self.gravity.z);
        let gravity_in_stand = world_from_stand.rotation.inverse() * gravity_world;
        let in_stand = self.stand.chain.points(self.stand_coordinates(), gravity_in_stand);
        Some(in_stand.transformed(&world_from_stand))
    }

    /// Loads a locked compliant stand's cups (slide, rod: each a force on the
    /// cup, world, N, where it acts, m): the cups start moving to where the
    /// compliance puts them under these loads and the rod's weight, over
    /// [`CUP_MOVE_S`]. Returns how far they will move (zeros for a rigid or
    /// moving stand).
    pub fn load_cups(&mut self, loads: &[CupLoad; 2]) -> CupMove {
        let Some(flex) = self.stand.flex.as_mut() else {
            return CupMove::default();
        };
        let Some(points) = flex.points else {
            return CupMove::default();
        };
        let to = flex.compliance.cup_motions(&points, loads);
        let mut change = CupMove::default();
        for (target, now) in to.iter().zip(&flex.now) {
            change.shift_m = change.shift_m.max((target.shift_m - now.shift_m).norm());
            change.turn_rad = change.turn_rad.max((target.turn_rad - now.turn_rad).norm());
            change.deflection_m = change.deflection_m.max(target.shift_m.norm());
            change.deflection_rad = change.deflection_rad.max(target.turn_rad.norm());
        }
        flex.from = flex.now;
        flex.to = to;
        flex.moving_s = CUP_MOVE_S;
        change
    }

    /// A locked compliant stand's step: the cups' anchors a step further
    /// along their move (a smooth-step in time), as the kinematic bodies' next poses.
    pub(super) fn flex_stand(&mut self) {
        let dt = self.params.dt;
        let Some(flex) = self.stand.flex.as_mut() else {
            return;
        };
        if flex.points.is_none() || flex.moving_s <= 0.0 {
            return;
        }
        flex.moving_s = (flex.moving_s - dt).max(0.0);
        let progress = 1.0 - flex.moving_s / CUP_MOVE_S;
        let blend = progress * progress * (3.0 - 2.0 * progress);
        for i in 0..2 {
            flex.now[i] = CupMotion {
                shift_m: flex.from[i].shift_m.lerp(&flex.to[i].shift_m, blend),
                turn_rad: flex.from[i].turn_rad.lerp(&flex.to[i].turn_rad, blend),
            };
        }
        let poses = std::array::from_fn::<_, 2, _>(|i| flex.anchor_pose(i));
        for (anchor, pose) in self.stand.cup_anchors.into_iter().zip(poses) {
            if let (Some(body), Some(pose)) = (self.bodies.get_mut(anchor), pose) {
                body.set_next_kinematic_position(to_pose(&pose));
            }
        }
    }

    /// How far a locked compliant stand has moved a cup (0: slide, 1: rod)
    /// from where the lock put it, as of the last step; no motion for a
    /// rigid stand or a moving one.
    pub fn cup_motion(&self, cup: usize) -> CupMotion {
        self.stand
            .flex
            .as_ref()
            .filter(|flex| flex.points.is_some())
            .and_then(|flex| flex.now.get(cup).copied())
            .unwrap_or_default()
    }

    /// A locked compliant rod's cantilever length (pivot axis to rod cup
    /// seat), m; `None` for a rigid rod or a moving stand.
    pub fn compliant_rod_length_m(&self) -> Option<f64> {
        let flex = self.stand.flex.as_ref()?;
        flex.compliance.rod?;
        let points = flex.points?;
        Some((points.seats_m[1] - points.pivot_m).norm())
    }

    /// The pose of the body that holds the rod cup now (the rod while the
    /// stand moves, its anchor while it is locked), world.
    pub fn rod_cup_holder_pose(&self) -> Option<NaPose> {
        let holder = self.colliders.get(self.stand.cups[1])?.parent()?;
        Some(to_na(self.bodies.get(holder)?.position()))
    }

    /// A static load on the rod cup of a locked compliant stand at its seat
    /// (world, N) and none on the slide cup: [`TwinWorld::load_cups`].
    pub fn load_rod_cup(&mut self, force_world_n: na::Vector3<f64>) -> CupMove {
        let Some(seat) = self
            .stand
            .flex
            .as_ref()
            .and_then(|flex| flex.points)
            .map(|p| p.seats_m[1])
        else {
            return CupMove::default();
        };
        self.load_cups(&[
            CupLoad::NONE,
            CupLoad {
                force_n: force_world_n,
                at_m: seat,
            },
        ])
    }

    /// On a bowed rail, moves the table to where the rail guides it at its
    /// current slide: the slide joint's frames are set so that the table
    /// sits at `[slide, lateral, vertical]` turned by the rail's tangent, in
    /// reduced coordinates (as rigid as the straight joint). Call it every
    /// step the table moves; the locked table keeps the frames of its lock.
    /// Does nothing on a straight rail.
    pub fn guide_table(&mut self) {
        if self.stand.chain.rail_bow.is_straight() {
            return;
        }
        let (table_offset, table_turn) = self.stand.chain.rail_guide(self.stand_coordinates()[0]);
        let (table_offset, table_turn) = (to_pose(&table_offset), to_pose(&table_turn));
        if let Some((multibody, id)) = self.multibody_joints.get_mut(self.stand.joints[0])
            && let Some(link) = multibody.link_mut(id)
        {
            link.joint.data.set_local_frame1(table_offset);
            link.joint.data.set_local_frame2(table_turn.inverse());
        }
    }

    /// Whether rapier has put every moving body of the stand to sleep.
    pub fn stand_is_sleeping(&self) -> bool {
        self.stand
            .bodies
            .iter()
            .filter_map(|body| self.bodies.get(*body))
            .filter(|b| b.is_dynamic())
            .all(|b| b.is_sleeping())
    }

    /// Speed of the stand's joints (largest of the three, m/s or rad/s).
    pub fn stand_speed(&self) -> f64 {
        self.stand
            .joints
            .iter()
            .filter_map(|handle| {
                let (multibody, id) = self.multibody_joints.get(*handle)?;
                let link = multibody.link(id)?;
                Some(multibody.joint_velocity(link).amax())
            })
            .fold(0.0, f64::max)
    }
}
