//! Synthetic readings without physics: tips from the nominal models by IK,
//! stand readings from the stand model, and optional seeded Gaussian noise on
//! every sensor and on the seating, assembled by [`crate::readings::build`].
//! Used by tests, benchmarks and examples; it is not the twin (no contact,
//! no servo, no as-built error).

use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

use crate::error::Result;
use crate::pose::{Pose, pose_from_xyz_rpy, rotation_from_rpy};
use crate::readings::build::{ReadingsBuilder, reference_from_robot};
use crate::readings::{Contact, KinematicsTruthEntry, Measurement, ReadingsFile, RobotEntry, Sigma};
use crate::robot::urdf::load_chain;
use crate::robot::{Chain, IkOptions, JointKind, KinematicCorrection};
use crate::sensors::gaussian;
use crate::stand::{CupReading, StandGeometry};

/// A robot of a synthetic set-up.
#[derive(Debug, Clone)]
pub struct SyntheticRobot {
    /// Name in the readings file.
    pub name: String,
    /// Its URDF.
    pub urdf_path: PathBuf,
    /// The chain to `needle_tip`.
    pub chain: Chain,
    /// True pose of its base.
    pub world_from_base: Pose,
    /// Reach each cup with the needle pointing straight down (full-pose IK);
    /// otherwise position-only IK.
    pub needle_down: bool,
    /// Joint values IK starts from.
    pub ik_start: Vec<f64>,
}

/// A synthetic set-up: the stand and the robots in a world frame, and a contact plan.
#[derive(Debug, Clone)]
pub struct SyntheticSetup {
    /// The built stand.
    pub stand: StandGeometry,
    /// True pose of the stand.
    pub world_from_stand: Pose,
    /// The robots; the first is the reference.
    pub robots: Vec<SyntheticRobot>,
    /// Contacts: (robot index, true stand readings).
    pub plan: Vec<(usize, CupReading)>,
}

impl SyntheticSetup {
    /// The true `reference_from_robot` of robot `index`.
    pub fn truth(&self, index: usize) -> Pose {
        reference_from_robot(&self.robots[0].world_from_base, &self.robots[index].world_from_base)
    }

    /// The joint values that put the needle tip on `world_point` (m).
    pub fn reach(&self, robot: &SyntheticRobot, world_point: &Vector3<f64>, start: &[f64]) -> Result<Vec<f64>> {
        let base_point = robot.world_from_base.inverse_transform_point(&(*world_point).into());
        let rotation = if robot.needle_down {
            robot.world_from_base.rotation.inverse() * rotation_from_rpy([std::f64::consts::PI, 0.0, 0.0])
        } else {
            UnitQuaternion::identity()
        };
        let target = Pose::from_parts(base_point.coords.into(), rotation);
        let options = IkOptions {
            position_only: !robot.needle_down,
            ..IkOptions::default()
        };
        robot.chain.inverse_kinematics(&target, start, &options)
    }

    /// The seat point of a planned contact in the world frame, m.
    pub fn world_seat_point(&self, reading: &CupReading) -> Vector3<f64> {
        self.stand.seat_point_in(&self.world_from_stand, reading, None)
    }

    /// Joint values at the exact seat point of every planned contact.
    pub fn nominal_joints(&self) -> Result<Vec<Vec<f64>>> {
        self.plan
            .iter()
            .map(|(index, reading)| {
                let robot = &self.robots[*index];
                self.reach(robot, &self.world_seat_point(reading), &robot.ik_start)
            })
            .collect()
    }

    /// A readings file of the plan. With `noise`, the tip is displaced from
    /// the seat point by the seating σ, and every joint and stand reading
    /// gets its σ of Gaussian noise; `nominal` (from [`Self::nominal_joints`])
    /// starts the IK. The file's `sigma` is the noise model's (or the
    /// defaults without noise); truths are included.
    pub fn readings<R: Rng>(&self, nominal: &[Vec<f64>], mut noise: Option<(&Sigma, &mut R)>) -> Result<ReadingsFile> {
        let mut contacts = Vec::with_capacity(self.plan.len());
        for ((index, reading), start) in self.plan.iter().zip(nominal) {
            let robot = &self.robots[*index];
            let seat = self.world_seat_point(reading);
            let (joints, measured) = match noise.as_mut() {
                None => (start.clone(), *reading),
                Some((sigma, rng)) => {
                    let seating = Vector3::new(
                        gaussian(rng, sigma.seat_m),
                        gaussian(rng, sigma.seat_m),
                        gaussian(rng, sigma.seat_m),
                    );
                    let q_true = self.reach(robot, &(seat + seating), start)?;
                    let joints = q_true
                        .iter()
                        .zip(&robot.chain.joints)
                        .map(|(q, joint)| q + gaussian(rng, sigma.joint(joint.kind)))
                        .collect();
                    let stand = &sigma.stand;
                    let measured = match *reading {
                        CupReading::Slide { slide_m } => CupReading::Slide {
                            slide_m: slide_m + gaussian(rng, stand.slide_m),
                        },
                        CupReading::Rod {
                            slide_m,
                            rod_angle_rad,
                            rod_length_m,
                        } => CupReading::Rod {
                            slide_m: slide_m + gaussian(rng, stand.slide_m),
                            rod_angle_rad: rod_angle_rad + gaussian(rng, stand.rod_angle_rad),
                            rod_length_m: rod_length_m + gaussian(rng, stand.rod_length_m),
                        },
                    };
                    (joints, measured)
                }
            };
            let contact = Contact {
                robot: robot.name.clone(),
                reading: measured,
                measurement: Measurement::Joints(joints),
            };
            contacts.push((contact, None));
        }
        let sigma = noise.map(|(sigma, _)| *sigma).unwrap_or_default();
        let mut builder = ReadingsBuilder::new(&self.robots[0].name)
            .stand(self.stand)
            .sigma(sigma.to_entry())
            .contacts(contacts)
            .meta(serde_json::json!({ "source": "synthetic (no physics)" }));
        for (index, robot) in self.robots.iter().enumerate() {
            let entry = RobotEntry::with_urdf(robot.urdf_path.display().to_string(), &robot.chain.tip_link);
            builder = builder.robot(&robot.name, entry);
            if index > 0 {
                builder = builder.truth_pose(&robot.name, &self.truth(index));
            }
        }
        Ok(builder.build())
    }
}

/// A UR5e (reference) and a 0.65 m SCARA about 3 m apart on a stand tilted
/// by about 0.3°, three contacts each (6 DOF); `robots` is the folder of the
/// shipped robot models.
pub fn ur5e_scara_setup(robots: &Path) -> Result<SyntheticSetup> {
    let ur5e = robots.join("ur5e/robot.urdf");
    let scara = robots.join("scara-650/robot.urdf");
    let rod = |slide_m, rod_angle_rad, rod_length_m| CupReading::Rod {
        slide_m,
        rod_angle_rad,
        rod_length_m,
    };
    Ok(SyntheticSetup {
        stand: StandGeometry {
            slide_cup_m: [0.03, -0.02, 0.01],
            rod_pivot_m: [0.0, 0.05, 0.0],
            rod_cup_rise_m: 0.02,
        },
        world_from_stand: pose_from_xyz_rpy([0.45, -0.25, 0.05], [0.004, -0.003, 0.3]),
        robots: vec![
            SyntheticRobot {
                name: "ur5e".to_string(),
                chain: load_chain(&ur5e, "needle_tip")?.chain,
                urdf_path: ur5e,
                world_from_base: Pose::identity(),
                needle_down: true,
                ik_start: vec![0.0, -1.2, 1.6, -1.97, -1.57, 0.0],
            },
            SyntheticRobot {
                name: "scara".to_string(),
                chain: load_chain(&scara, "needle_tip")?.chain,
                urdf_path: scara,
                world_from_base: pose_from_xyz_rpy([3.05, 0.45, -0.1], [0.002, 0.001, 2.0]),
                needle_down: false,
                ik_start: vec![0.3, 1.0, 0.09, 0.0],
            },
        ],
        plan: vec![
            (0, CupReading::Slide { slide_m: 0.0 }),
            (0, rod(0.0, 0.0, 0.25)),
            (0, rod(0.0, 0.8, 0.25)),
            (1, rod(2.0, -0.5, 0.4)),
            (1, rod(2.0, 0.0, 0.4)),
            (1, rod(2.0, 0.6, 0.4)),
        ],
    })
}

/// A robot of [`calibration_readings`]: its model, a start configuration
/// the contacts are spread around, where on the rail it touches and how long a rod.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationArm {
    /// Name in the readings file.
    pub name: &'static str,
    /// Folder of its model under the robots folder (`<model>/robot.urdf`).
    pub model: &'static str,
    /// Joint values the IK starts of its contacts are drawn around, rad or m.
    pub q0: &'static [f64],
    /// Rail position its contacts are centred on, m.
    pub slide_m: f64,
    /// Range of its rod lengths, m.
    pub rod_length_m: [f64; 2],
    /// Yaw of its base in the world, rad (roll and pitch are drawn within ±0.01 rad).
    pub base_yaw_rad: f64,
}

/// The UR5e of the calibration examples: contacts around a bent-elbow pose at rail 0.
pub const UR5E_CALIBRATION_ARM: CalibrationArm = CalibrationArm {
    name: "ur5e",
    model: "ur5e",
    q0: &[0.0, -1.2, 1.6, -1.97, -1.57, 0.0],
    slide_m: 0.0,
    rod_length_m: [0.05, 0.25],
    base_yaw_rad: 0.4,
};

/// The 0.65 m SCARA of the calibration examples: contacts at rail 2 m, a short rod.
pub const SCARA_CALIBRATION_ARM: CalibrationArm = CalibrationArm {
    name: "scara",
    model: "scara-650",
    q0: &[0.3, 1.6, 0.09, 0.0],
    slide_m: 2.0,
    rod_length_m: [0.03, 0.1],
    base_yaw_rad: 2.0,
};

/// Readings of two as-built robots (the first the reference) touching
/// `contacts` stand points each, drawn from `seed`: every fifth the slide
/// cup, the others the rod cup at random angles; each robot's base placed so
/// that its tip at `q0` sits on the rod pivot, each contact reached by
/// position-only IK of the as-built chain (`nominal.corrected(error)`) from a
/// random start near `q0` (to 1e-14 m, so noise-free readings are exact to
/// rounding). With `noise`, every sensor and the seating get their σ. The
/// truth carries the poses and `kinematics`. For tests and the README's
/// calibration example.
pub fn calibration_readings<R: Rng>(
    robots_folder: &Path,
    arms: [&CalibrationArm; 2],
    errors: &[KinematicCorrection; 2],
    contacts: usize,
    seed: u64,
    noise: Option<(&Sigma, &mut R)>,
) -> Result<ReadingsFile> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = |lo: f64, hi: f64| rng.random_range(lo..hi);
    let stand = StandGeometry {
        slide_cup_m: [0.03, -0.02, 0.01],
        rod_pivot_m: [0.0, 0.05, 0.0],
        rod_cup_rise_m: 0.02,
    };
    let world_from_stand = pose_from_xyz_rpy([0.45, -0.25, 0.05], [0.004, -0.003, 0.3]);
    let mut robots = Vec::new();
    let mut plan = Vec::new();
    for (index, (arm, error)) in arms.iter().zip(errors).enumerate() {
        let urdf_path = robots_folder.join(arm.model).join("robot.urdf");
        let nominal = load_chain(&urdf_path, "needle_tip")?.chain;
        let tip0 = nominal.forward(arm.q0)?.translation.vector;
        let centre = CupReading::Rod {
            slide_m: arm.slide_m,
            rod_angle_rad: 0.0,
            rod_length_m: 0.0,
        };
        let world_centre = stand.seat_point_in(&world_from_stand, &centre, None);
        let rotation = rotation_from_rpy([uniform(-0.01, 0.01), uniform(-0.01, 0.01), arm.base_yaw_rad]);
        let world_from_base = Pose::from_parts((world_centre - rotation * tip0).into(), rotation);
        robots.push(SyntheticRobot {
            name: arm.name.to_string(),
            urdf_path,
            chain: nominal.corrected(error),
            world_from_base,
            needle_down: false,
            ik_start: arm.q0.to_vec(),
        });
        for i in 0..contacts {
            let slide_m = arm.slide_m + uniform(-0.05, 0.05);
            let reading = if i % 5 == 0 {
                CupReading::Slide { slide_m }
            } else {
                CupReading::Rod {
                    slide_m,
                    rod_angle_rad: uniform(-3.1, 3.1),
                    rod_length_m: uniform(arm.rod_length_m[0], arm.rod_length_m[1]),
                }
            };
            plan.push((index, reading));
        }
    }
    let setup = SyntheticSetup {
        stand,
        world_from_stand,
        robots,
        plan,
    };
    // Spread the configurations: IK from a random start near q0 for each contact.
    let mut starts = Vec::with_capacity(setup.plan.len());
    for (index, reading) in &setup.plan {
        let robot = &setup.robots[*index];
        let seat = setup.world_seat_point(reading);
        let found = {
            (0..100).find_map(|attempt| {
                let spread = if attempt < 99 { 0.4 } else { 0.0 };
                let start: Vec<f64> = robot
                    .ik_start
                    .iter()
                    .zip(&robot.chain.joints)
                    .map(|(q, joint)| match joint.kind {
                        JointKind::Revolute => q + spread * uniform(-1.0, 1.0),
                        JointKind::Prismatic => q + spread * uniform(-0.02, 0.02),
                    })
                    .collect();
                let q = setup.reach(robot, &seat, &start).ok()?;
                // Tighter than reach's 1e-10 m, so that the readings are exact to rounding.
                let base_point = robot.world_from_base.inverse_transform_point(&seat.into());
                let options = IkOptions {
                    position_only: true,
                    tolerance_m: 1e-14,
                    ..IkOptions::default()
                };
                robot
                    .chain
                    .inverse_kinematics(
                        &Pose::translation(base_point.x, base_point.y, base_point.z),
                        &q,
                        &options,
                    )
                    .ok()
            })
        };
        let Some(q) = found else {
            return Err(crate::error::Error::Degenerate {
                robot: robot.name.clone(),
                message: format!("no configuration reaches the seat point of {reading:?}"),
            });
        };
        starts.push(q);
    }
    let mut file = setup.readings(&starts, noise)?;
    for (robot, error) in setup.robots.iter().zip(errors) {
        let entry = KinematicsTruthEntry::from_correction(error, robot.chain.dof());
        file.truth.kinematics.insert(robot.name.clone(), entry);
    }
    Ok(file)
}
