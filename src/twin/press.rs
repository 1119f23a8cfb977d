//! The force-mode press: the controller's impedance law in the cup frame
//! ([`ImpedanceLaw`]), the descent until the cup pushes back, the settle,
//! and the reading procedure's second settle.

use std::cell::Cell;

use nalgebra::{DVector, Matrix6xX, UnitQuaternion, Vector3, Vector6};

use super::{CONTACT_FRACTION, FORCE_MODE_JOINT_DAMPING_FRACTION, Phase, Runner, Settled, contact_error};
use crate::error::{EpisodeFailure, Result};
use crate::robot::Chain;
use crate::scene::PressFile;

/// The force-mode controller of one robot's press: its gains, its
/// references and the force it presses with.
struct ImpedanceLaw<'s> {
    /// The robot.
    robot: usize,
    /// The nominal chain the law computes the tip and Jacobian from.
    chain: &'s Chain,
    /// The press's gains.
    press: PressFile,
    /// The cup axis, robot base.
    axis: Vector3<f64>,
    /// The tip's orientation the rotational spring holds.
    reference_rotation: UnitQuaternion<f64>,
    /// The lateral damping, N·s/m.
    lateral_damping: f64,
    /// The axial damping, N·s/m.
    axial_damping: f64,
    /// The joint damping the drives keep (fed forward while descending).
    kept_joint_damping: f64,
    /// The axial force the law presses with (the reading procedure lowers it), N.
    setpoint_n: Cell<f64>,
    /// Where the lateral spring pulls the tip (the reading procedure moves
    /// it to where the needle seated), robot base, m.
    lateral_reference_m: Cell<Vector3<f64>>,
}

impl ImpedanceLaw<'_> {
    /// Sets the joint torques of one step. `descending`: the controller feeds
    /// forward the torque its drives' own damping takes at the tip's axial
    /// velocity (as a controller feeds forward its known friction), so the
    /// drag does not push the needle across the axis before it lands; off
    /// once the cup pushes back. (Cancelling the damping of every joint
    /// velocity is unstable.) Returns the tip (nominal model) the law acted on.
    fn apply(&self, runner: &mut Runner, descending: bool) -> Result<Vector3<f64>> {
        let robot = self.robot;
        let axis = self.axis;
        let press = self.press;
        let q = runner.world.arm_joints(robot);
        let q_dot = runner.world.arm_joint_velocities(robot);
        let (pose, jacobian) = self.chain.forward_with_jacobian(&q)?;
        let tip = pose.translation.vector;
        let velocity = &jacobian * nalgebra::DVector::from_column_slice(&q_dot);
        let linear_velocity = Vector3::new(velocity[0], velocity[1], velocity[2]);
        let offset = self.lateral_reference_m.get() - tip;
        let lateral = offset - axis * axis.dot(&offset);
        let lateral_velocity = linear_velocity - axis * axis.dot(&linear_velocity);
        let force = lateral * press.lateral_stiffness_n_per_m
            - lateral_velocity * self.lateral_damping
            - axis * (self.setpoint_n.get() + self.axial_damping * axis.dot(&linear_velocity));
        let rotation_error = (self.reference_rotation * pose.rotation.inverse()).scaled_axis();
        let angular_velocity = Vector3::new(velocity[3], velocity[4], velocity[5]);
        let moment = rotation_error * press.rotational_stiffness_nm_per_rad
            - angular_velocity * press.rotational_damping_nm_s_per_rad;
        let wrench = nalgebra::Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z);
        let task = jacobian.transpose() * wrench;
        let gravity = runner.gravity_torques(robot, &q)?;
        let mut torques: Vec<f64> = (0..q.len()).map(|j| gravity[j] + task[j]).collect();
        if descending {
            let axial_velocity = axis * axis.dot(&linear_velocity);
            let twist = nalgebra::Vector6::new(axial_velocity.x, axial_velocity.y, axial_velocity.z, 0.0, 0.0, 0.0);
            if let Some(axial_q_dot) = joint_rates_for(&jacobian, &twist) {
                for (torque, rate) in torques.iter_mut().zip(axial_q_dot.iter()) {
                    *torque += self.kept_joint_damping * rate;
                }
            }
        }
        runner.world.set_arm_targets(robot, &q);
        runner.world.set_arm_joint_torques(robot, Some(&torques));
        Ok(tip)
    }
}

/// The joint rates `J⁺·twist` (the Moore-Penrose pseudo-inverse of the
/// tip Jacobian): from the normal equations by Cholesky (`JᵀJ` for at most
/// six joints, `JJᵀ` for more), a few hundred flops where an SVD takes
/// microseconds every descent step; through the SVD (singular values
/// under 1e-9 dropped) where the normal matrix is singular. `None` if the
/// SVD fails too.
fn joint_rates_for(jacobian: &Matrix6xX<f64>, twist: &Vector6<f64>) -> Option<DVector<f64>> {
    // A factor whose diagonal spans more than 1e6 (the Jacobian's condition
    // number over about 1e6) is left to the SVD.
    let well_conditioned = |smallest: f64, largest: f64| smallest > 1e-6 * largest;
    if jacobian.ncols() <= 6 {
        if let Some(cholesky) = (jacobian.transpose() * jacobian).cholesky()
            && well_conditioned(cholesky.l_dirty().diagonal().min(), cholesky.l_dirty().diagonal().max())
        {
            return Some(cholesky.solve(&(jacobian.transpose() * twist)));
        }
    } else if let Some(cholesky) = (jacobian * jacobian.transpose()).cholesky()
        && well_conditioned(cholesky.l_dirty().diagonal().min(), cholesky.l_dirty().diagonal().max())
    {
        return Some(jacobian.transpose() * cholesky.solve(twist));
    }
    let pseudo_inverse = jacobian.clone().pseudo_inverse(1e-9).ok()?;
    Some(pseudo_inverse * twist)
}

impl Runner<'_> {
    /// Force mode: the controller's impedance law in the cup frame, every
    /// step, from the nominal model and the joint readings:
    /// `τ = g(q) + Jᵀ·[k_lat·P⊥·(x_taught − x) − (F + d_ax·aᵀẋ)·a ; k_rot·log(R_ref·Rᵀ) − d_rot·ω]`,
    /// applied as joint torques (the servo's spring off), plus, while it
    /// descends, `d_joint·J⁺·(a·aᵀẋ)`: the drag of the drives' own damping
    /// at the tip's axial velocity, fed forward. Without it that drag,
    /// held only by the lateral spring, put the ur5e's needle down 3.9 mm
    /// off its taught point, and the ball took 1.4 s to slide to the centre.
    /// The needle descends at `F/d_ax` until the cup pushes back, then settles.
    pub(super) fn press_in_force_mode(
        &mut self,
        index: usize,
        robot: usize,
        taught_base: &Vector3<f64>,
        axis_base: &Vector3<f64>,
        reference: &[f64],
    ) -> Result<Settled> {
        let scene = self.scene;
        let sim = self.sim();
        let robot_scene = &scene.robots[robot];
        // The drives become torque sources (the servo's spring off) with a
        // little joint damping of their own.
        self.world.set_arm_gains(
            robot,
            (0.0, robot_scene.servo.damping * FORCE_MODE_JOINT_DAMPING_FRACTION),
        );
        let chain = &robot_scene.nominal.chain;
        let press = robot_scene.press;
        let law = ImpedanceLaw {
            robot,
            chain,
            press,
            axis: *axis_base,
            reference_rotation: chain.forward(reference)?.rotation,
            lateral_damping: press.lateral_damping_n_s_per_m,
            axial_damping: press
                .axial_damping_n_s_per_m
                .unwrap_or(sim.press_force_n / sim.descent_speed_m_per_s),
            kept_joint_damping: robot_scene.servo.damping * FORCE_MODE_JOINT_DAMPING_FRACTION,
            setpoint_n: Cell::new(sim.press_force_n),
            lateral_reference_m: Cell::new(*taught_base),
        };
        self.descend_to_cup(index, robot, &law, taught_base)?;
        let landing_world_m = self.world.tip_pose(robot).translation.vector;
        let axis_world = robot_scene.world_from_base.rotation * axis_base;
        let mut settled = self.settle(
            index,
            robot,
            &axis_world,
            sim.press_force_n,
            &mut |runner: &mut Runner| law.apply(runner, false).map(|_| ()),
        )?;
        // The reading procedure: hold the seated tip across the axis (the
        // lateral spring's pull off, as a controller re-references it),
        // relax to the reading force along it, settle again.
        if let Some(read_force_n) = press.read_force_n {
            let seated = chain.forward(&self.world.arm_joints(robot))?.translation.vector;
            law.lateral_reference_m.set(seated);
            law.setpoint_n.set(read_force_n);
            settled = self.settle(index, robot, &axis_world, read_force_n, &mut |runner: &mut Runner| {
                law.apply(runner, false).map(|_| ())
            })?;
        }
        self.targets[robot] = self.world.arm_joints(robot);
        Ok(Settled {
            landing_world_m: Some(landing_world_m),
            ..settled
        })
    }

    /// Descends under `law` until the cup pushes back, at most a cup's depth
    /// past the taught point (the controller's search distance) and for at
    /// most the watchdog; a needle that does not touch is a missed cup.
    fn descend_to_cup(
        &mut self,
        index: usize,
        robot: usize,
        law: &ImpedanceLaw,
        taught_base: &Vector3<f64>,
    ) -> Result<()> {
        let scene = self.scene;
        let sim = self.sim();
        let robot_scene = &scene.robots[robot];
        let axis = law.axis;
        let taught = *taught_base;
        let deadline_s = self.world.time_s + sim.watchdog_s;
        let search_m = scene.cup.rim_radius_m / scene.cup_half_angle_rad.tan();
        let mut past_taught_m = 0.0;
        while self.world.time_s < deadline_s {
            self.plan_step(Phase::Descend);
            let tip = law.apply(self, true)?;
            past_taught_m = -axis.dot(&(tip - taught));
            if past_taught_m > search_m {
                break;
            }
            self.step(index, Phase::Descend)?;
            if self.world.needle_force_n(robot) > CONTACT_FRACTION * sim.press_force_n {
                return Ok(());
            }
        }
        if past_taught_m > search_m {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::MissedCup,
                format!(
                    "the needle of '{}' descended {:.4} m past its taught point in force mode without touching the cup \
                     (teaching error {} m against a rim radius of {} m?)",
                    robot_scene.name, past_taught_m, scene.teaching_error_m, scene.cup.rim_radius_m
                ),
            ));
        }
        Err(contact_error(
            index,
            scene,
            EpisodeFailure::MissedCup,
            format!(
                "watchdog: the needle of '{}' descended for {} s in force mode without touching the cup \
                 (teaching error {} m against a rim radius of {} m?)",
                robot_scene.name, sim.watchdog_s, scene.teaching_error_m, scene.cup.rim_radius_m
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The normal equations give the SVD pseudo-inverse's joint rates for
    /// arms of 4, 6 and 7 joints, and a rank-deficient Jacobian falls back
    /// to the SVD.
    #[test]
    fn joint_rates_match_the_pseudo_inverse() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(21);
        for joints in [4, 6, 7] {
            for _ in 0..50 {
                let jacobian = Matrix6xX::from_fn(joints, |_, _| rng.random_range(-1.0..1.0));
                let twist = Vector6::from_fn(|_, _| rng.random_range(-0.1..0.1));
                let expected = jacobian.clone().pseudo_inverse(1e-9).unwrap() * twist;
                let rates = joint_rates_for(&jacobian, &twist).unwrap();
                assert!(
                    (rates - &expected).norm() <= 1e-9 * (1.0 + expected.norm()),
                    "{joints} joints"
                );
            }
        }
        let mut singular = Matrix6xX::from_fn(4, |r, c| (r + c) as f64);
        singular.set_column(3, &singular.column(2).clone_owned());
        let twist = Vector6::new(0.1, 0.0, -0.2, 0.0, 0.0, 0.0);
        let expected = singular.clone().pseudo_inverse(1e-9).unwrap() * twist;
        assert!((joint_rates_for(&singular, &twist).unwrap() - expected).norm() < 1e-9);
    }
}
