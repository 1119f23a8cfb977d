//! The stand's moves: to each contact's pose (every arm home first), the
//! integral action of a stalled stand, the lock, and a compliant stand's
//! cups following a settled needle's load.

use nalgebra::Vector3;

use crate::error::{EpisodeFailure, Result};
use crate::stand::CupReading;
use crate::stand::compliance::CupLoad;

use super::{CUP_REST_FRACTION, CUP_REST_SHIFT_M, CUP_REST_TURN_RAD, Phase, Runner, contact_error, cup_index};

/// A stand move ends once every joint is within `simulation.stand_lock_tolerance`
/// of its goal and moves slower than this, m/s or rad/s, or ten times the
/// tolerance per second if less (or the stand sleeps).
const STAND_REST_SPEED: f64 = 1e-5;

/// A stand move stalled short of its tolerance, slower than this (m/s or
/// rad/s) for [`STAND_STALL_S`], moves its motors' targets by the remaining error over
/// [`STAND_INTEGRAL_TIME_S`]: the motors' springs (200 rad/s, critically
/// damped) approach a goal at about 200 × the remaining error, so a stand
/// on its way is faster than this until it is within its tolerance.
const STAND_INTEGRAL_SPEED: f64 = 1e-3;
/// The stand's integral action's time constant, s.
const STAND_INTEGRAL_TIME_S: f64 = 0.02;
/// A stand move stalls once slower than [`STAND_INTEGRAL_SPEED`] short of
/// its tolerance for this long, s; then the integral action starts.
const STAND_STALL_S: f64 = 0.05;

/// Where the stand is sent for a contact, in what its sensors read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct StandGoal {
    /// Table along the rail, m.
    slide_m: f64,
    /// Pivot angle, rad.
    rod_angle_rad: f64,
    /// Rod length, m; `None`: keep the rod as it is (a slide-cup contact
    /// before any rod contact fixed it).
    rod_length_m: Option<f64>,
}

/// The stand pose a contact needs; a slide-cup contact keeps the rod where it is.
pub(super) fn stand_goal(reading: &CupReading, current: Option<StandGoal>) -> StandGoal {
    match *reading {
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => StandGoal {
            slide_m,
            rod_angle_rad,
            rod_length_m: Some(rod_length_m),
        },
        CupReading::Slide { slide_m } => StandGoal {
            slide_m,
            ..current.unwrap_or(StandGoal {
                slide_m,
                rod_angle_rad: 0.0,
                rod_length_m: None,
            })
        },
    }
}

impl Runner<'_> {
    /// The stand pose of contact `index` from the current one: where it
    /// differs, every arm goes home first and the stand moves there.
    pub(super) fn stand_for(&mut self, index: usize, current: Option<StandGoal>) -> Result<StandGoal> {
        let goal = stand_goal(&self.scene.contacts[index].reading, current);
        if current != Some(goal) {
            for robot in 0..self.scene.robots.len() {
                let home = self.scene.robots[robot].home_joints.clone();
                self.move_joints(index, robot, &home, Phase::Retract)?;
            }
            self.move_stand(index, goal)?;
        }
        Ok(goal)
    }

    fn move_stand(&mut self, contact: usize, goal: StandGoal) -> Result<()> {
        // The plan is in what the sensors read; the stand drives its physical
        // joints to where they read it (as-built laser and rod zero). The
        // readings are whatever the locked stand reads. Without a rod length,
        // the rod stays where it is.
        let now = self.world.stand_coordinates();
        let sensed_length = goal.rod_length_m.unwrap_or_else(|| self.scene.sensed_stand(now)[2]);
        let mut physical = self
            .scene
            .physical_stand([goal.slide_m, goal.rod_angle_rad, sensed_length]);
        if goal.rod_length_m.is_none() {
            // The rod stays where it is; a rod resting on its stop sits a few
            // fm past it (the joint limit is a constraint), which is no move.
            let [lower, upper] = self.scene.rod_length_range_m;
            physical[2] = now[2].clamp(lower, upper);
        }
        let goal = physical;
        let ranges = [
            ("slide_m", "rail travel", self.scene.rail_travel_m),
            ("rod_angle_rad", "rod angle range", self.scene.rod_angle_range_rad),
            ("rod_length_m", "rod length range", self.scene.rod_length_range_m),
        ];
        for ((name, what, range), value) in ranges.iter().zip(goal) {
            if value < range[0] || value > range[1] {
                return Err(contact_error(
                    contact,
                    self.scene,
                    EpisodeFailure::Unreachable,
                    format!(
                        "the stand cannot reach {name} = {value}: outside the {what} [{}, {}]",
                        range[0], range[1]
                    ),
                ));
            }
        }
        // `simulation.stand_lock_tolerance`: tight, so that where the stand
        // locks does not depend on its step.
        let lock_tolerance = self.scene.simulation.stand_lock_tolerance();
        let tolerance = [lock_tolerance; 3];
        let rest_speed = STAND_REST_SPEED.min(10.0 * lock_tolerance);
        self.world.command_stand(goal, false);
        let deadline_s = self.world.time_s + self.sim().watchdog_s;
        // The integral action's offset of the motors' targets from the goal,
        // and since when the stand has been slow short of its goal, s.
        let mut offset = [0.0; 3];
        let mut stalled_since_s: Option<f64> = None;
        let mut before = self.world.stand_coordinates();
        while self.world.time_s < deadline_s {
            self.world.guide_table();
            self.step(contact, Phase::StandMove)?;
            let now = self.world.stand_coordinates();
            let close = (0..3).all(|i| (now[i] - goal[i]).abs() < tolerance[i]);
            // How fast the stand moved over the step: a stand that rapier
            // put to sleep (or whose multibody is about to sleep) keeps its
            // last joint velocity on record, but it is still.
            let moved_speed = (0..3).map(|i| (now[i] - before[i]).abs()).fold(0.0, f64::max) / self.world.dt_s();
            before = now;
            if close && (moved_speed < rest_speed || self.world.stand_is_sleeping()) {
                self.world.command_stand(goal, true);
                return Ok(());
            }
            // A load the motors' springs hold short of the goal (a tilted
            // pivot's rod under its weight: 1.8e-5 rad at a 0.02 rad tilt)
            // is taken up by integral action once the stand has stalled
            // there; a stand that reaches its goal never has it.
            let slow = !close && self.world.stand_speed() < STAND_INTEGRAL_SPEED;
            stalled_since_s = if slow {
                stalled_since_s.or(Some(self.world.time_s))
            } else {
                None
            };
            if stalled_since_s.is_some_and(|since_s| self.world.time_s - since_s >= STAND_STALL_S) {
                let dt_s = self.world.dt_s();
                for i in 0..3 {
                    offset[i] += (goal[i] - now[i]) * dt_s / STAND_INTEGRAL_TIME_S;
                }
                self.world.retarget_stand([0, 1, 2].map(|i| goal[i] + offset[i]));
            }
        }
        let now = self.world.stand_coordinates();
        Err(contact_error(
            contact,
            self.scene,
            EpisodeFailure::Watchdog,
            format!(
                "watchdog: the stand did not reach slide {:.4} m, angle {:.4} rad, length {:.4} m within {} s (at {:.6}, \
                 {:.6}, {:.6}: off by {:.1e}, {:.1e}, {:.1e}, limit {:.0e}; its joints moving {:.1e} per s, limit {:.0e})",
                goal[0],
                goal[1],
                goal[2],
                self.sim().watchdog_s,
                now[0],
                now[1],
                now[2],
                (now[0] - goal[0]).abs(),
                (now[1] - goal[1]).abs(),
                (now[2] - goal[2]).abs(),
                tolerance[0],
                self.world.stand_speed(),
                rest_speed
            ),
        ))
    }

    /// A compliant stand at a settled needle: loads the touched cup with the
    /// window's mean force of the needle on it (at the ball's mean centre)
    /// and returns whether the cup moves by more than [`CUP_REST_SHIFT_M`] or
    /// [`CUP_REST_TURN_RAD`] under it (then the needle settles anew: a
    /// fixed-point iteration to the stand's and the arm's static
    /// equilibrium). False for a rigid stand.
    pub(super) fn stand_follows(
        &mut self,
        index: usize,
        tip_world_m: &Vector3<f64>,
        force_on_needle_n: &Vector3<f64>,
    ) -> bool {
        if self.scene.stand_compliance.is_rigid() {
            return false;
        }
        let cup = cup_index(&self.scene.contacts[index].reading);
        let mut loads = [CupLoad::NONE; 2];
        loads[cup] = CupLoad {
            force_n: -force_on_needle_n,
            at_m: *tip_world_m,
        };
        let moved = self.world.load_cups(&loads);
        moved.shift_m > CUP_REST_SHIFT_M.max(CUP_REST_FRACTION * moved.deflection_m)
            || moved.turn_rad > CUP_REST_TURN_RAD.max(CUP_REST_FRACTION * moved.deflection_rad)
    }

    /// The seat point of `cup` in the world where the as-built stand is now
    /// (a compliant stand's cup where its load moved it), m.
    pub(super) fn seat_world_m(&self, cup: &CupReading) -> Vector3<f64> {
        let reading = cup.at_coordinates(self.world.stand_coordinates());
        let seat = self
            .scene
            .physical_seat_point_in(&self.scene.world_from_stand, &reading);
        if self.scene.stand_compliance.is_rigid() {
            seat
        } else {
            seat + self.world.cup_motion(cup_index(cup)).shift_m
        }
    }
}
