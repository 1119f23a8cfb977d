//! The runner's physics step: the episode's and the convergence check's
//! watchdogs, the time step chosen for the next step, the observer and the
//! arm–stand overlap check.

use std::time::Instant;

use crate::error::{EpisodeFailure, Result};
use crate::scene::{FINE_STEP_CLEARANCE_M, SETTLE_MAX_WATCHDOGS, SimulationFile};

use super::{Phase, Runner, StandMoveOverlap, contact_error, profile};

/// How often (in steps) arm-stand overlaps are checked: every step, as a
/// graze shorter than a few steps would otherwise go unseen.
const OVERLAP_CHECK_EVERY: u64 = 1;

impl Runner<'_> {
    pub(super) fn step(&mut self, contact: usize, phase: Phase) -> Result<()> {
        if self.world.time_s > self.episode_limit_s {
            return Err(contact_error(
                contact,
                self.scene,
                EpisodeFailure::Watchdog,
                format!(
                    "watchdog: the episode ran past {:.1} s of simulated time (watchdog_s for each of its phases) during {}",
                    self.episode_limit_s,
                    phase.name()
                ),
            ));
        }
        if let Some(deadline_s) = self.press_deadline_s.filter(|&d| self.world.time_s > d) {
            return Err(contact_error(
                contact,
                self.scene,
                EpisodeFailure::Watchdog,
                format!(
                    "watchdog: the convergence check's press ran past {deadline_s:.3} s of simulated time (the \
                     first press's time plus {SETTLE_MAX_WATCHDOGS} × watchdog_s) during {}",
                    phase.name()
                ),
            ));
        }
        if !self.step_planned {
            self.plan_step(phase);
        }
        self.step_planned = false;
        let step_started = Instant::now();
        self.world.step();
        let physics = step_started.elapsed();
        let stages = self.world.stage_times();
        let observer_started = Instant::now();
        if self.observing {
            self.observer.on_step(self.world, contact, phase);
        }
        let observer = observer_started.elapsed();
        let overlap_started = Instant::now();
        let overlap = if self.world.steps.is_multiple_of(OVERLAP_CHECK_EVERY) {
            self.world.arm_stand_overlap()
        } else {
            None
        };
        self.profile.book_step(&profile::StepTimes {
            phase,
            dt_s: self.world.dt_s(),
            started: step_started,
            physics,
            stages,
            overlap: overlap_started.elapsed(),
            observer,
            awake_bodies: self.world.awake_bodies(),
        });
        if let Some((arm, link, part)) = overlap {
            let message = format!(
                "robot '{}' link '{link}' collides with the stand ({part}) during {} at t = {:.3} s",
                self.scene.robots[arm].name,
                phase.name(),
                self.world.time_s
            );
            match &mut self.overlaps {
                Some(log) if log.last().is_some_and(|o| o.contact == contact) => {}
                Some(log) => log.push(StandMoveOverlap { contact, message }),
                None => return Err(contact_error(contact, self.scene, EpisodeFailure::Collision, message)),
            }
        }
        Ok(())
    }

    /// The scene's simulation settings with the time steps (`dt_s`,
    /// `free_motion_dt_s`) halved [`Runner::refinement`] times.
    pub(super) fn sim(&self) -> SimulationFile {
        let sim = self.scene.simulation;
        if self.refinement == 0 {
            return sim;
        }
        let scale = 0.5_f64.powi(self.refinement as i32);
        SimulationFile {
            dt_s: sim.dt_s * scale,
            free_motion_dt_s: Some(sim.free_motion_dt_s() * scale),
            ..sim
        }
    }

    /// Steps of `seconds` at the contact time step `dt_s`.
    pub(super) fn steps_for(&self, seconds: f64) -> usize {
        (seconds / self.sim().dt_s).ceil().max(1.0) as usize
    }

    /// Chooses the next step's length and returns it, s: `dt_s` (in
    /// `solver_iterations` substeps) while a needle settles and while one is
    /// near a cup (closer than [`FINE_STEP_CLEARANCE_M`] plus twice what the
    /// fastest needle covers in a free-motion step), `free_motion_dt_s`
    /// otherwise: in `free_motion_substeps` substeps for the arms (their
    /// servos are implicit, stable at any step), in substeps no longer than
    /// `dt_s` while the stand moves. The controllers run once per step, so a
    /// force-mode descent far above the cup runs its law at
    /// `1/free_motion_dt_s`; contacts always see `dt_s`. The settle's steps
    /// run the robot's contact Gauss-Seidel iterations, the others one.
    pub(super) fn plan_step(&mut self, phase: Phase) -> f64 {
        let sim = self.sim();
        let free_dt = sim.free_motion_dt_s();
        let fine = (sim.dt_s, self.substeps_now);
        let (dt, substeps) = if free_dt <= sim.dt_s || matches!(phase, Phase::Settle) {
            fine
        } else {
            let fastest = (0..self.world.arms.len())
                .map(|arm| self.world.tip_speed(arm))
                .fold(0.0, f64::max);
            let margin = FINE_STEP_CLEARANCE_M + 2.0 * fastest * free_dt;
            if self.world.needle_near_cup(margin) {
                fine
            } else if matches!(phase, Phase::StandMove) {
                (free_dt, sim.stand_move_substeps())
            } else {
                (free_dt, sim.free_motion_substeps)
            }
        };
        self.world.set_step(dt, substeps);
        // The settle's own Gauss-Seidel iterations (raised where a needle
        // chatters); one elsewhere.
        self.world.set_pgs_iterations(if matches!(phase, Phase::Settle) {
            self.pgs_iterations_now
        } else {
            1
        });
        self.step_planned = true;
        dt
    }
}
