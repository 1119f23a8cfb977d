//! One contact's phases: teach, approach, press and settle, read the
//! sensors, lift off.

use nalgebra::Vector3;
use rand::Rng;

use crate::error::{EpisodeFailure, Result};
use crate::robot::needle_joints;
use crate::scene::PressMode;
use crate::sensors;

use super::{ContactOutcome, Phase, Runner, Settled, Streams, Taught, contact_error};

impl Runner<'_> {
    /// One contact: teach, approach, press and settle, read the sensors, lift off.
    pub(super) fn touch(&mut self, index: usize, streams: &mut Streams) -> Result<ContactOutcome> {
        let robot = self.scene.contacts[index].robot;
        self.substeps_now = self.contact_substeps[robot];
        self.pgs_iterations_now = self.contact_pgs_iterations[robot];
        let taught = self.teach(index, robot, streams)?;
        let above = self.approach(index, robot, &taught)?;
        let descent_start = self.world.time_s;
        let settled = self.press(index, robot, &taught, above)?;
        let outcome = self.record(index, robot, streams, &taught, &settled, descent_start);
        let retract_peak_force_n = self.lift_off(index, robot, &taught)?;
        Ok(ContactOutcome {
            retract_peak_force_n,
            ..outcome
        })
    }

    /// Teaching: the operator jogs the physical (as-built) robot until the
    /// needle is at the true seat point plus the teaching error (a fixed
    /// distance in a random direction across the cup axis) and stores its
    /// joints; the controller plans from there in its nominal model, so the
    /// as-built error and the teaching offset are one physical offset, as on
    /// a real cell.
    fn teach(&mut self, index: usize, robot: usize, streams: &mut Streams) -> Result<Taught> {
        let scene = self.scene;
        let robot_scene = &scene.robots[robot];
        // The true seat point and cup axis, from the stand's physical state.
        let seat_world = self.seat_world_m(&scene.contacts[index].reading);
        let axis_world = scene.world_from_stand.rotation * Vector3::z();
        let across = axis_world
            .cross(&Vector3::x())
            .try_normalize(1e-9)
            .unwrap_or_else(|| axis_world.cross(&Vector3::y()).normalize());
        let across2 = axis_world.cross(&across);
        let direction: f64 = streams.teaching.random::<f64>() * std::f64::consts::TAU;
        let taught_world = seat_world + scene.teaching_error_m * (across * direction.cos() + across2 * direction.sin());
        let base_from_world = robot_scene.world_from_base.inverse();
        let taught_true_base = base_from_world.transform_point(&taught_world.into()).coords;
        let axis_base = base_from_world.rotation * axis_world;
        let needle_base = scene.needle_axis_base(robot, &scene.contacts[index]);
        let start = self.targets[robot].clone();
        let taught_joints =
            needle_joints(&robot_scene.as_built, &taught_true_base, &needle_base, &start).map_err(|e| {
                contact_error(
                    index,
                    scene,
                    EpisodeFailure::Unreachable,
                    format!("robot '{}' cannot reach its taught cup position: {e}", robot_scene.name),
                )
            })?;
        let taught_base = robot_scene.nominal.chain.forward(&taught_joints)?.translation.vector;
        Ok(Taught {
            world_m: taught_world,
            base_m: taught_base,
            axis_base,
            needle_base,
        })
    }

    /// Moves above the taught point (nominal IK); returns the joints there.
    fn approach(&mut self, index: usize, robot: usize, taught: &Taught) -> Result<Vec<f64>> {
        let scene = self.scene;
        let robot_scene = &scene.robots[robot];
        let start = self.targets[robot].clone();
        let above = self.ik(
            index,
            robot,
            &(taught.base_m + taught.axis_base * scene.simulation.approach_height_m),
            &taught.needle_base,
            &start,
        )?;
        if let Some((j, value)) = robot_scene.nominal.chain.first_out_of_limits(&above) {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::Unreachable,
                format!(
                    "joint {j} of robot '{}' would be at {value}, outside its limits",
                    robot_scene.name
                ),
            ));
        }
        self.move_joints(index, robot, &above, Phase::Approach)?;
        Ok(above)
    }

    /// Presses and settles: force mode (impedance in the cup frame) or the
    /// position servo; with `simulation.convergence_check`, until the
    /// reading stays under finer time steps ([`Runner::press_converged`]).
    fn press(&mut self, index: usize, robot: usize, taught: &Taught, above: Vec<f64>) -> Result<Settled> {
        let scene = self.scene;
        let robot_scene = &scene.robots[robot];
        let settled = if scene.simulation.convergence_check {
            self.press_converged(index, robot, taught, &above)?
        } else {
            self.press_once(index, robot, taught, above)?
        };
        if settled.force_n <= 0.0 {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::MissedCup,
                format!(
                    "the needle of '{}' settled without touching the cup (teaching error {} m against a rim radius of {} m?)",
                    robot_scene.name, scene.teaching_error_m, scene.cup.rim_radius_m
                ),
            ));
        }
        Ok(settled)
    }

    /// One press, at the runner's time steps.
    pub(super) fn press_once(
        &mut self,
        index: usize,
        robot: usize,
        taught: &Taught,
        above: Vec<f64>,
    ) -> Result<Settled> {
        match self.scene.robots[robot].press.mode {
            PressMode::Force => {
                let reference = self.ik(index, robot, &taught.base_m, &taught.needle_base, &above)?;
                self.come_to_rest(index, robot)?;
                self.press_in_force_mode(index, robot, &taught.base_m, &taught.axis_base, &reference)
            }
            PressMode::Position => self.press_in_position_mode(index, robot, taught, above),
        }
    }

    /// Position mode: descend along the axis (soft servo, if any) with the
    /// servo target driven `press_force_n / k_axis` past the taught point,
    /// then settle.
    fn press_in_position_mode(
        &mut self,
        index: usize,
        robot: usize,
        taught: &Taught,
        above: Vec<f64>,
    ) -> Result<Settled> {
        let (taught_base, axis_base) = (&taught.base_m, &taught.axis_base);
        let scene = self.scene;
        let sim = self.sim();
        let robot_scene = &scene.robots[robot];
        self.world.set_arm_gains(robot, robot_scene.servo.gains(true));
        let press_depth_m = sim.press_force_n / self.axis_stiffness(robot, &above, axis_base)?;
        let travel = sim.approach_height_m + press_depth_m;
        let descent_s = travel / sim.descent_speed_m_per_s;
        if !descent_s.is_finite() || descent_s > sim.watchdog_s {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::Watchdog,
                format!(
                    "watchdog: the descent of '{}' would take {descent_s:.3} s ({travel:.4} m at {} m/s), longer than watchdog_s = {} s",
                    robot_scene.name, sim.descent_speed_m_per_s, sim.watchdog_s
                ),
            ));
        }
        let start_s = self.world.time_s;
        let mut q = above;
        loop {
            let dt = self.plan_step(Phase::Descend);
            let s = ((self.world.time_s + dt - start_s) / descent_s).min(1.0);
            let height = sim.approach_height_m - travel * s;
            q = self.ik(
                index,
                robot,
                &(taught_base + axis_base * height),
                &taught.needle_base,
                &q,
            )?;
            self.command(robot, &q)?;
            self.step(index, Phase::Descend)?;
            if s >= 1.0 {
                break;
            }
        }
        self.targets[robot] = q.clone();
        let axis_world = robot_scene.world_from_base.rotation * axis_base;
        self.settle(
            index,
            robot,
            &axis_world,
            sim.press_force_n,
            &mut |runner: &mut Runner| runner.command(robot, &q),
        )
    }

    /// Reads every joint and stand coordinate through its sensor model (each
    /// source from its own stream) and the seat point where the cup is now
    /// (the locked stand holds its cups on fixed bodies where it locked).
    fn record(
        &mut self,
        index: usize,
        robot: usize,
        streams: &mut Streams,
        taught: &Taught,
        settled: &Settled,
        descent_start_s: f64,
    ) -> ContactOutcome {
        let scene = self.scene;
        self.observer.on_step(self.world, index, Phase::Record);
        let joints_true = settled.joints.clone();
        let joints_read = joints_true
            .iter()
            .zip(&scene.robots[robot].nominal.chain.joints)
            .map(|(q, joint)| sensors::read_joint(&scene.sensors.joint, joint, *q, &mut streams.joints[robot]))
            .collect();
        let stand_true = self.world.stand_coordinates();
        let sensed = scene.sensed_stand(stand_true);
        let stand_read = [
            sensors::read(&scene.sensors.laser, sensed[0], &mut streams.laser),
            sensors::read(&scene.sensors.angle, sensed[1], &mut streams.angle),
            sensors::read(&scene.sensors.displacement, sensed[2], &mut streams.displacement),
        ];
        ContactOutcome {
            index,
            robot,
            tip_world_m: settled.tip_world_m,
            landing_world_m: settled.landing_world_m,
            seat_world_m: self.seat_world_m(&scene.contacts[index].reading),
            taught_world_m: taught.world_m,
            contact_force_n: settled.force_n,
            lateral_force_n: settled.lateral_force_n,
            settle_time_s: self.world.time_s - descent_start_s,
            joints_true,
            joints_read,
            stand_true,
            stand_read,
            retract_peak_force_n: 0.0,
            solver_substeps: settled.substeps,
            solver_pgs_iterations: settled.pgs_iterations,
            contact_dt_s: settled.dt_s,
            convergence_change: settled.convergence_change,
        }
    }

    /// Lifts off to above the cup, stiff again: from where the arm is (not
    /// from a press target below the cup, which would jerk it down), with
    /// the load taken over smoothly. Returns the largest contact force on the
    /// needle meanwhile, N.
    fn lift_off(&mut self, index: usize, robot: usize, taught: &Taught) -> Result<f64> {
        let sim = self.sim();
        let joints_now = self.world.arm_joints(robot);
        self.world.set_arm_joint_torques(robot, None);
        self.world
            .set_arm_gains(robot, self.scene.robots[robot].servo.gains(false));
        self.targets[robot] = joints_now.clone();
        let q_above = self.ik(
            index,
            robot,
            &(taught.base_m + taught.axis_base * sim.approach_height_m),
            &taught.needle_base,
            &joints_now,
        )?;
        let lift_s = sim.approach_height_m / sim.descent_speed_m_per_s / 2.0;
        let start_s = self.world.time_s;
        let from = joints_now;
        let mut peak_force_n: f64 = 0.0;
        loop {
            let dt = self.plan_step(Phase::Retract);
            let s = ((self.world.time_s + dt - start_s) / lift_s).min(1.0);
            let q: Vec<f64> = from.iter().zip(&q_above).map(|(a, b)| a + (b - a) * s).collect();
            self.command(robot, &q)?;
            self.step(index, Phase::Retract)?;
            peak_force_n = peak_force_n.max(self.world.needle_force_n(robot));
            if s >= 1.0 {
                break;
            }
        }
        self.targets[robot] = q_above;
        Ok(peak_force_n)
    }
}
