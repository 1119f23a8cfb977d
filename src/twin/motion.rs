//! The controller's arm motions: servo commands with gravity feedforward,
//! smooth joint-space moves, the nominal IK, and coming to rest.

use nalgebra::Vector3;

use crate::error::{EpisodeFailure, Result};
use crate::robot::needle_joints;

use super::{GRAVITY_M_PER_S2, Phase, Runner, contact_error};

impl Runner<'_> {
    /// Sets a robot's servo targets to `q` plus gravity compensation from its
    /// nominal model (the controller's feedforward: `q + τ_gravity / k`).
    pub(super) fn command(&mut self, robot: usize, q: &[f64]) -> Result<()> {
        let torques = self.gravity_torques(robot, q)?;
        let (stiffness, _) = self.world.arms[robot].gains;
        let command: Vec<f64> = q.iter().zip(&torques).map(|(q, tau)| q + tau / stiffness).collect();
        self.world.set_arm_targets(robot, &command);
        Ok(())
    }

    /// The nominal gravity torques of a robot at `q` (its controller's model).
    pub(super) fn gravity_torques(&self, robot: usize, q: &[f64]) -> Result<Vec<f64>> {
        let robot_scene = &self.scene.robots[robot];
        let model = &robot_scene.nominal;
        let mass_of = |name: &str| {
            model.links.get(name).map(|link| {
                (
                    link.inertial.link_from_inertial.translation.vector,
                    link.inertial.mass_kg,
                )
            })
        };
        let gravity = robot_scene.world_from_base.rotation.inverse() * Vector3::new(0.0, 0.0, -GRAVITY_M_PER_S2);
        model.chain.gravity_torques(q, &mass_of, &gravity)
    }

    /// The nominal tip stiffness along `axis_base` at `q`, N/m:
    /// `1 / (aᵀ·J·K⁻¹·Jᵀ·a)` with the servo stiffness K on every joint.
    pub(super) fn axis_stiffness(&self, robot: usize, q: &[f64], axis_base: &Vector3<f64>) -> Result<f64> {
        let robot_scene = &self.scene.robots[robot];
        let (_, jacobian) = robot_scene.nominal.chain.position_jacobian(q)?;
        let (stiffness, _) = robot_scene.servo.gains(true);
        let compliance = &jacobian * jacobian.transpose() / stiffness;
        Ok(1.0 / axis_base.dot(&(compliance * axis_base)).max(1e-12))
    }

    /// A smooth joint-space move of one robot's servo targets.
    pub(super) fn move_joints(&mut self, contact: usize, robot: usize, goal: &[f64], phase: Phase) -> Result<()> {
        let start = self.targets[robot].clone();
        let distance = start.iter().zip(goal).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if distance < 1e-12 {
            return Ok(());
        }
        let start_s = self.world.time_s;
        let duration_s = self.sim().move_time_s;
        loop {
            // The target where the trajectory is at the end of this step.
            let dt = self.plan_step(phase);
            let s = ((self.world.time_s + dt - start_s) / duration_s).min(1.0);
            let blend = s * s * (3.0 - 2.0 * s);
            let q: Vec<f64> = start.iter().zip(goal).map(|(a, b)| a + (b - a) * blend).collect();
            self.command(robot, &q)?;
            self.step(contact, phase)?;
            if s >= 1.0 {
                break;
            }
        }
        self.targets[robot] = goal.to_vec();
        Ok(())
    }

    /// Joint targets (nominal model) for the needle tip at `base_point`, as a contact error.
    pub(super) fn ik(
        &self,
        contact: usize,
        robot: usize,
        base_point: &Vector3<f64>,
        axis_base: &Vector3<f64>,
        start: &[f64],
    ) -> Result<Vec<f64>> {
        needle_joints(&self.scene.robots[robot].nominal.chain, base_point, axis_base, start).map_err(|e| {
            contact_error(
                contact,
                self.scene,
                EpisodeFailure::Unreachable,
                format!(
                    "robot '{}' cannot reach its taught cup position: {e}",
                    self.scene.robots[robot].name
                ),
            )
        })
    }

    /// Holds the servo targets until the arm is at rest (tip slower than
    /// `settle_speed_m_per_s`), as a controller does before it switches
    /// to force mode; bounded by the watchdog.
    pub(super) fn come_to_rest(&mut self, index: usize, robot: usize) -> Result<()> {
        let sim = self.sim();
        let deadline_s = self.world.time_s + sim.watchdog_s;
        while self.world.time_s < deadline_s {
            if self.world.tip_speed(robot) < sim.settle_speed_m_per_s {
                return Ok(());
            }
            self.step(index, Phase::Approach)?;
        }
        Err(contact_error(
            index,
            self.scene,
            EpisodeFailure::Watchdog,
            format!(
                "watchdog: the arm '{}' did not come to rest above the cup within {} s",
                self.scene.robots[robot].name, sim.watchdog_s
            ),
        ))
    }
}
