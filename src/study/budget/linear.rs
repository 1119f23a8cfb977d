//! The covariance part of the budget: `ml` linearised at the exact readings
//! of the planned contacts, per source.

use nalgebra::Vector6;

use super::{
    Budget, Contribution, Source, budget_sources, physical_reading, predicted_rms, sort_rows, stand_deflection_stand,
};
use crate::error::{Error, Result};
use crate::pose::{rpy_from_rotation, wrap_angle_rad};
use crate::readings::{Measurement, Readings};
use crate::robot::needle_joints;
use crate::scene::Scene;
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, SolveOptions, solve_calibrated};
use crate::stand::CupReading;
use crate::study::fast::{FastModel, PreparedContact};

/// `[x, y, z, roll, pitch, yaw]` of `ml`'s `reference_from_robot`, and its predicted RMS (mm, mrad).
pub(super) fn estimate(
    readings: &Readings,
    robot: &str,
    calibration: Option<Calibration>,
) -> Result<(Vector6<f64>, f64, f64)> {
    let solution = solve_calibrated(readings, Method::Ml, &SolveOptions::default(), calibration)?;
    let transform = solution
        .transforms
        .iter()
        .find(|t| t.robot == robot)
        .ok_or_else(|| Error::invalid(&readings.path, "robots", format!("'{robot}' was not located")))?;
    let pose = transform.reference_from_robot;
    let t = pose.translation.vector;
    let rpy = rpy_from_rotation(&pose.rotation);
    let (tran, rot) = predicted_rms(transform);
    Ok((Vector6::new(t.x, t.y, t.z, rpy[0], rpy[1], rpy[2]), tran, rot))
}

/// `a − b` with the angles wrapped.
pub(super) fn difference(a: &Vector6<f64>, b: &Vector6<f64>) -> Vector6<f64> {
    let mut d = a - b;
    for i in 3..6 {
        d[i] = wrap_angle_rad(d[i]);
    }
    d
}

/// `∂p/∂u` of one reading element by central differences.
pub(super) fn response(
    base: &Readings,
    robot: &str,
    step: f64,
    calibration: Option<Calibration>,
    perturb: &dyn Fn(&mut Readings, f64) -> Result<()>,
) -> Result<Vector6<f64>> {
    let mut plus = base.clone();
    perturb(&mut plus, step)?;
    let mut minus = base.clone();
    perturb(&mut minus, -step)?;
    let (p_plus, _, _) = estimate(&plus, robot, calibration)?;
    let (p_minus, _, _) = estimate(&minus, robot, calibration)?;
    Ok(difference(&p_plus, &p_minus) / (2.0 * step))
}

pub(super) fn joints_of(readings: &mut Readings, contact: usize) -> Option<&mut Vec<f64>> {
    match &mut readings.contacts[contact].measurement {
        Measurement::Joints(q) => Some(q),
        Measurement::Tip(_) => None,
    }
}

/// The covariance part of the budget, for every located robot.
pub fn linear_budget(scene: &Scene) -> Result<Vec<Budget>> {
    linear_budget_calibrated(scene, None)
}

/// [`linear_budget`] of `ml` with `calibration` (each robot's kinematic
/// parameters fitted with its base).
pub fn linear_budget_calibrated(scene: &Scene, calibration: Option<Calibration>) -> Result<Vec<Budget>> {
    let model = FastModel::new(scene)?;
    let base = model.exact_readings(scene);
    let mut budgets = Vec::new();
    for robot_index in 0..scene.robots.len() {
        if robot_index == scene.reference {
            continue;
        }
        let linearised = Linearised {
            scene,
            model: &model,
            base: &base,
            robot_index,
            calibration,
        };
        budgets.push(linearised.budget()?);
    }
    for budget in &mut budgets {
        sort_rows(budget);
    }
    Ok(budgets)
}

/// Per source, the squares of its contributions to `e_tran` and `e_rot`, m² and rad².
struct SourceSquares([[f64; 2]; Source::ALL.len()]);

impl SourceSquares {
    /// Adds a random element of σ `sigma_i` whose pose response is `r` (`∂p/∂uᵢ`).
    fn add(&mut self, source: Source, sigma_i: f64, r: &Vector6<f64>) {
        let slot = &mut self.0[source as usize];
        slot[0] += (sigma_i * r.fixed_rows::<3>(0).norm()).powi(2);
        slot[1] += (sigma_i * r.fixed_rows::<3>(3).norm()).powi(2);
    }

    /// A systematic source's squares: those of the pose error it causes.
    fn set_bias(&mut self, source: Source, bias: &Vector6<f64>) {
        self.0[source as usize] = [
            bias.fixed_rows::<3>(0).norm_squared(),
            bias.fixed_rows::<3>(3).norm_squared(),
        ];
    }
}

/// One located robot's `ml` estimate linearised at the scene's exact readings.
struct Linearised<'a> {
    scene: &'a Scene,
    model: &'a FastModel,
    /// The noise-free readings of the planned contacts.
    base: &'a Readings,
    robot_index: usize,
    calibration: Option<Calibration>,
}

impl Linearised<'_> {
    /// The located robot's name.
    fn robot(&self) -> &str {
        self.scene.robots[self.robot_index].name.as_str()
    }

    /// The pose's response to `perturb` (central differences of step `step`).
    fn response(&self, step: f64, perturb: &dyn Fn(&mut Readings, f64) -> Result<()>) -> Result<Vector6<f64>> {
        response(self.base, self.robot(), step, self.calibration, perturb)
    }

    /// The robot's budget (rows unsorted): the random sources' squares
    /// summed over the contacts (`Σ σᵢ²·|∂p/∂uᵢ|²`, translation and rotation),
    /// then the systematic sources' errors.
    fn budget(&self) -> Result<Budget> {
        let scene = self.scene;
        let robot = self.robot();
        let (truth_p, predicted_tran, predicted_rot) = estimate(self.base, robot, self.calibration)?;
        let mut sums = SourceSquares([[0.0f64; 2]; Source::ALL.len()]);
        for (i, contact) in self.model.contacts().iter().enumerate() {
            self.add_encoders(&mut sums, i, contact)?;
            self.add_stand_sensors(&mut sums, i, contact)?;
            self.add_seating(&mut sums, i, contact)?;
        }
        // The robot model error: the answer from the as-built robots' exact readings.
        let as_built = touched_readings(scene, self.model, self.base, |contact| {
            let robot = &scene.robots[contact.robot];
            (&robot.as_built, contact.seat_base_m, "the as-built robot")
        })?;
        let (as_built_p, _, _) = estimate(&as_built, robot, self.calibration)?;
        sums.set_bias(Source::RobotModel, &difference(&as_built_p, &truth_p));
        let robot_model_between_model_bases = self.between_model_bases(&truth_p, &as_built_p);
        sums.set_bias(Source::StandGeometry, &self.stand_geometry_bias(&truth_p)?);
        sums.set_bias(Source::StandCompliance, &self.stand_compliance_bias(&truth_p)?);
        let rows = budget_sources(scene)
            .into_iter()
            .map(|source| Contribution {
                source,
                tran_mm: sums.0[source as usize][0].sqrt() * 1e3,
                rot_mrad: sums.0[source as usize][1].sqrt() * 1e3,
                systematic: matches!(
                    source,
                    Source::RobotModel | Source::StandGeometry | Source::StandCompliance
                ),
                physics: None,
            })
            .collect();
        Ok(Budget {
            scene: crate::names::text_escape(&scene.name),
            reference: scene.robots[scene.reference].name.clone(),
            robot: robot.to_string(),
            seating_sigma_m: self.base.sigma.seat_m,
            calibration: self.calibration,
            rows,
            ml_predicted_tran_mm: predicted_tran,
            ml_predicted_rot_mrad: predicted_rot,
            robot_model_between_model_bases,
            physics_floor: None,
            physics_all: None,
        })
    }

    /// Contact `i`'s joint encoders, one joint at a time.
    fn add_encoders(&self, sums: &mut SourceSquares, i: usize, contact: &PreparedContact) -> Result<()> {
        let sigma = self.base.sigma;
        let chain = &self.scene.robots[contact.robot].nominal.chain;
        for (j, (joint, value)) in chain.joints.iter().zip(&contact.nominal_joints).enumerate() {
            let perturb = |r: &mut Readings, h: f64| {
                if let Some(q) = joints_of(r, i) {
                    q[j] += h;
                }
                Ok(())
            };
            let r = self.response(1e-6, &perturb)?;
            sums.add(Source::Encoders, sigma.joint_at(joint.kind, *value), &r);
        }
        Ok(())
    }

    /// Contact `i`'s stand sensors: the laser, and at the rod cup the angle and displacement sensors.
    fn add_stand_sensors(&self, sums: &mut SourceSquares, i: usize, contact: &PreparedContact) -> Result<()> {
        let sigma = self.base.sigma;
        let stand_elements: &[(Source, f64, usize)] = match contact.reading {
            CupReading::Slide { .. } => &[(Source::Laser, sigma.stand.slide_m, 0)],
            CupReading::Rod { .. } => &[
                (Source::Laser, sigma.stand.slide_m, 0),
                (Source::AngleSensor, sigma.stand.rod_angle_rad, 1),
                (Source::DisplacementSensor, sigma.stand.rod_length_m, 2),
            ],
        };
        for &(source, sigma_i, element) in stand_elements {
            let perturb = |r: &mut Readings, h: f64| {
                r.contacts[i].reading = match r.contacts[i].reading {
                    CupReading::Slide { slide_m } => CupReading::Slide { slide_m: slide_m + h },
                    CupReading::Rod {
                        slide_m,
                        rod_angle_rad,
                        rod_length_m,
                    } => {
                        let mut v = [slide_m, rod_angle_rad, rod_length_m];
                        v[element] += h;
                        CupReading::Rod {
                            slide_m: v[0],
                            rod_angle_rad: v[1],
                            rod_length_m: v[2],
                        }
                    }
                };
                Ok(())
            };
            let r = self.response(1e-6, &perturb)?;
            sums.add(source, sigma_i, &r);
        }
        Ok(())
    }

    /// Contact `i`'s seating: the seated tip moved along each axis of the robot's base.
    fn add_seating(&self, sums: &mut SourceSquares, i: usize, contact: &PreparedContact) -> Result<()> {
        let sigma = self.base.sigma;
        let chain = &self.scene.robots[contact.robot].nominal.chain;
        for axis in 0..3 {
            let perturb = |r: &mut Readings, h: f64| {
                let mut target = contact.seat_base_m;
                target[axis] += h;
                let q = needle_joints(chain, &target, &contact.needle_base, &contact.nominal_joints)?;
                if let Some(joints) = joints_of(r, i) {
                    *joints = q;
                }
                Ok(())
            };
            let r = self.response(1e-5, &perturb)?;
            sums.add(Source::Seating, sigma.seat_m, &r);
        }
        Ok(())
    }

    /// The robot model error against the truth between the model bases: the
    /// answer of the nominal robots moved by the robots' base moves (`None`
    /// when neither robot's as-built errors move its base).
    fn between_model_bases(&self, truth_p: &Vector6<f64>, as_built_p: &Vector6<f64>) -> Option<[f64; 2]> {
        let scene = self.scene;
        let moves = [scene.reference, self.robot_index].map(|r| {
            let robot = &scene.robots[r];
            crate::solve::gauge::base_move(&robot.nominal.chain, &robot.as_built_correction)
        });
        moves.iter().any(Option::is_some).then(|| {
            let pose_of = |p: &Vector6<f64>| crate::pose::pose_from_xyz_rpy([p[0], p[1], p[2]], [p[3], p[4], p[5]]);
            let model_truth =
                crate::solve::gauge::model_frames_truth(&pose_of(truth_p), moves[0].as_ref(), moves[1].as_ref());
            let error = crate::pose::PoseError::between(&pose_of(as_built_p), &model_truth);
            [error.tran_m * 1e3, error.rot_rad * 1e3]
        })
    }

    /// The stand geometry error: the robots (exact) touch the cups where
    /// the built stand has them, at the physical coordinates that make
    /// the sensors read the plan; the readings carry the nominal geometry.
    fn stand_geometry_bias(&self, truth_p: &Vector6<f64>) -> Result<Vector6<f64>> {
        let stand_built = stand_readings(self.scene, self.model, self.base)?;
        let (stand_p, _, _) = estimate(&stand_built, self.robot(), self.calibration)?;
        Ok(difference(&stand_p, truth_p))
    }

    /// The stand's compliance: the robots (exact) touch the cups where
    /// the press and the rod's weight move them (`stand_deflection_stand`);
    /// the readings see no bending.
    fn stand_compliance_bias(&self, truth_p: &Vector6<f64>) -> Result<Vector6<f64>> {
        let scene = self.scene;
        let bent = touched_readings(scene, self.model, self.base, |contact| {
            let robot = &scene.robots[contact.robot];
            let shift = stand_deflection_stand(scene, &contact.reading);
            let seat = contact.seat_base_m + scene.base_from_stand(contact.robot).rotation * shift;
            (&robot.nominal.chain, seat, "on the bent rod, robot")
        })?;
        let (bent_p, _, _) = estimate(&bent, self.robot(), self.calibration)?;
        Ok(difference(&bent_p, truth_p))
    }
}

/// `base` with every contact's joints replaced by the IK solution that puts
/// the needle on a seat point: `target` gives, per contact, the chain that
/// touches, the seat point in its base frame and what to call that chain in
/// an error.
pub(super) fn touched_readings<'a>(
    scene: &'a Scene,
    model: &FastModel,
    base: &Readings,
    target: impl Fn(&PreparedContact) -> (&'a crate::robot::Chain, nalgebra::Vector3<f64>, &'static str),
) -> Result<Readings> {
    let mut touched = base.clone();
    for (i, contact) in model.contacts().iter().enumerate() {
        let (chain, seat_base_m, what) = target(contact);
        let q = needle_joints(chain, &seat_base_m, &contact.needle_base, &contact.nominal_joints).map_err(|e| {
            Error::invalid(
                &scene.path,
                format!("contacts[{i}]"),
                format!(
                    "{what} '{}' cannot reach the seat point: {e}",
                    scene.robots[contact.robot].name
                ),
            )
        })?;
        if let Some(joints) = joints_of(&mut touched, i) {
            *joints = q;
        }
    }
    Ok(touched)
}

/// Exact readings of the scene's plan taken on its as-built stand (robots
/// exact, sensors reading the plan), carrying the nominal stand geometry.
pub(super) fn stand_readings(scene: &Scene, model: &FastModel, base: &Readings) -> Result<Readings> {
    touched_readings(scene, model, base, |contact| {
        let robot = &scene.robots[contact.robot];
        let physical = physical_reading(scene, &contact.reading);
        let seat = scene.physical_seat_point_in(&scene.base_from_stand(contact.robot), &physical);
        (&robot.nominal.chain, seat, "on the as-built stand, robot")
    })
}
