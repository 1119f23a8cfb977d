//! The convergence check (`simulation.convergence_check`): a reading
//! pressed again from the same state at finer time steps.

use crate::error::{Error, Result};

use super::{CONVERGED_JOINT_CHANGE, CONVERGED_TIP_CHANGE_M, Runner, SETTLE_MAX_WATCHDOGS, Settled, Taught};

impl Runner<'_> {
    /// The convergence check ([`CONVERGED_JOINT_CHANGE`]): the press at the
    /// scene's steps (what the observer sees), then again from the same
    /// state (world, servo targets, substeps) at half the steps, unobserved,
    /// until the reading moves less than the check's tolerance or the steps
    /// have halved [`crate::scene::MAX_REFINEMENTS`] times. The rest of
    /// the episode goes on from the finest press, on the observed press's
    /// clock (both end at rest). Each press is bounded by its own watchdogs.
    pub(super) fn press_converged(
        &mut self,
        index: usize,
        robot: usize,
        taught: &Taught,
        above: &[f64],
    ) -> Result<Settled> {
        // Where each press again starts from: the world, the servo targets,
        // and the solver effort (substeps, Gauss-Seidel iterations).
        let (start_world, start_targets, start_substeps, start_substeps_now, start_pgs, start_pgs_now) = (
            self.world.clone(),
            self.targets.clone(),
            self.contact_substeps.clone(),
            self.substeps_now,
            self.contact_pgs_iterations.clone(),
            self.pgs_iterations_now,
        );
        let mut settled = self.press_once(index, robot, taught, above.to_vec())?;
        let observed_clock = (self.world.time_s, self.world.steps);
        // The press again may settle as long as a settle may.
        self.press_deadline_s =
            Some(self.world.time_s + SETTLE_MAX_WATCHDOGS as f64 * self.scene.simulation.watchdog_s);
        let mut outcome = Ok(());
        for refinement in 1..=crate::scene::MAX_REFINEMENTS {
            *self.world = start_world.clone();
            self.targets.clone_from(&start_targets);
            self.contact_substeps.clone_from(&start_substeps);
            self.substeps_now = start_substeps_now;
            self.contact_pgs_iterations.clone_from(&start_pgs);
            self.pgs_iterations_now = start_pgs_now;
            self.refinement = refinement;
            self.observing = false;
            let finer = match self.press_once(index, robot, taught, above.to_vec()) {
                Ok(finer) => finer,
                Err(Error::Episode {
                    path,
                    contact,
                    failure,
                    message,
                }) => {
                    let step_ms = self.sim().dt_s * 1e3;
                    outcome = Err(Error::Episode {
                        path,
                        contact,
                        failure,
                        message: format!("{message} (the convergence check's press at a {step_ms} ms contact step)"),
                    });
                    break;
                }
                Err(error) => {
                    outcome = Err(error);
                    break;
                }
            };
            let joint_change = super::largest_joint_difference(&finer.joints, &settled.joints);
            let tip_change = (finer.tip_world_m - settled.tip_world_m).norm();
            settled = Settled {
                convergence_change: Some((joint_change, tip_change)),
                ..finer
            };
            if joint_change <= CONVERGED_JOINT_CHANGE && tip_change <= CONVERGED_TIP_CHANGE_M {
                break;
            }
        }
        self.refinement = 0;
        self.observing = true;
        self.press_deadline_s = None;
        outcome?;
        (self.world.time_s, self.world.steps) = observed_clock;
        // The finest press's substeps are where the robot's next contact starts.
        self.substeps_now = self.contact_substeps[robot];
        self.pgs_iterations_now = self.contact_pgs_iterations[robot];
        Ok(settled)
    }
}
