//! `ml`'s 1σ matches Monte Carlo scatter: over 200 seeded noisy episodes of
//! a UR5e and a SCARA on a tilted stand (joint, stand-sensor and seating
//! noise, tips through IK and FK), the RMS of (error / σ) per axis lies in
//! [0.8, 1.25].

mod common;

use std::collections::BTreeMap;

use basecal::pose::{Pose, pose_from_xyz_rpy, rotation_from_rpy, wrap_angle_rad};
use basecal::readings::{READINGS_FORMAT, ReadingsFile, RobotEntry, SigmaEntry};
use basecal::robot::urdf::load_chain;
use basecal::robot::{Chain, IkOptions, JointKind};
use basecal::solve::{Dof, Method, SolveOptions, pose_parameters, solve};
use basecal::stand::{CupReading, StandGeometry};
use common::*;
use nalgebra::Vector3;
use rand_distr::{Distribution, Normal};

const SIGMA_JOINT_RAD: f64 = 1e-4;
const SIGMA_JOINT_M: f64 = 2e-5;
const SIGMA_SLIDE_M: f64 = 1e-4;
const SIGMA_ANGLE_RAD: f64 = 1e-4;
const SIGMA_LENGTH_M: f64 = 5e-5;
const SIGMA_SEAT_M: f64 = 3e-5;

struct Robot {
    name: &'static str,
    urdf: std::path::PathBuf,
    chain: Chain,
    world_from_base: Pose,
    /// Full-pose IK with the needle pointing down, or position only.
    needle_down: bool,
    start: Vec<f64>,
}

fn rod(slide_m: f64, rod_angle_rad: f64, rod_length_m: f64) -> CupReading {
    CupReading::Rod {
        slide_m,
        rod_angle_rad,
        rod_length_m,
    }
}

fn solve_ik(robot: &Robot, world_point: &Vector3<f64>, start: &[f64]) -> Vec<f64> {
    let base_point = robot
        .world_from_base
        .inverse_transform_point(&(*world_point).into());
    let rotation = if robot.needle_down {
        robot.world_from_base.rotation.inverse()
            * rotation_from_rpy([std::f64::consts::PI, 0.0, 0.0])
    } else {
        nalgebra::UnitQuaternion::identity()
    };
    let target = Pose::from_parts(base_point.coords.into(), rotation);
    let options = IkOptions {
        position_only: !robot.needle_down,
        ..IkOptions::default()
    };
    robot
        .chain
        .inverse_kinematics(&target, start, &options)
        .expect("planned contact is reachable")
}

#[test]
fn ml_sigma_matches_monte_carlo_scatter() {
    let stand = StandGeometry {
        slide_cup_m: [0.03, -0.02, 0.01],
        rod_pivot_m: [0.0, 0.05, 0.0],
        rod_cup_rise_m: 0.02,
    };
    let world_from_stand = pose_from_xyz_rpy([0.45, -0.25, 0.05], [0.004, -0.003, 0.3]);
    let robots = [
        Robot {
            name: "ur5e",
            urdf: robot_urdf("ur5e"),
            chain: load_chain(&robot_urdf("ur5e"), "needle_tip").unwrap().chain,
            world_from_base: Pose::identity(),
            needle_down: true,
            start: vec![0.0, -1.2, 1.6, -1.97, -1.57, 0.0],
        },
        Robot {
            name: "scara",
            urdf: robot_urdf("scara-650"),
            chain: load_chain(&robot_urdf("scara-650"), "needle_tip")
                .unwrap()
                .chain,
            world_from_base: pose_from_xyz_rpy([3.05, 0.45, -0.1], [0.002, 0.001, 2.0]),
            needle_down: false,
            start: vec![0.3, 1.0, 0.09, 0.0],
        },
    ];
    let plan: Vec<(usize, CupReading)> = vec![
        (0, CupReading::Slide { slide_m: 0.0 }),
        (0, rod(0.0, 0.0, 0.25)),
        (0, rod(0.0, 0.8, 0.25)),
        (1, rod(2.0, -0.5, 0.4)),
        (1, rod(2.0, 0.0, 0.4)),
        (1, rod(2.0, 0.6, 0.4)),
    ];
    // Nominal joint solutions, used as IK starts for the noisy trials.
    let nominal: Vec<Vec<f64>> = plan
        .iter()
        .map(|(r, reading)| {
            let world_seat = world_from_stand
                .transform_point(&stand.seat_point(reading).into())
                .coords;
            solve_ik(&robots[*r], &world_seat, &robots[*r].start)
        })
        .collect();
    let truth = robots[0].world_from_base.inverse() * robots[1].world_from_base;
    let truth_parameters = pose_parameters(&truth);

    let mut r = rng(2024);
    let unit = Normal::new(0.0, 1.0).unwrap();
    let trials = 200;
    let mut sum_squares = [0.0; 6];
    for _ in 0..trials {
        let mut contacts = Vec::new();
        for ((robot_index, reading), start) in plan.iter().zip(&nominal) {
            let robot = &robots[*robot_index];
            let seat = world_from_stand
                .transform_point(&stand.seat_point(reading).into())
                .coords;
            let seating = Vector3::from_fn(|_, _| SIGMA_SEAT_M * unit.sample(&mut r));
            let q_true = solve_ik(robot, &(seat + world_from_stand.rotation * seating), start);
            let joints: Vec<f64> = q_true
                .iter()
                .zip(&robot.chain.joints)
                .map(|(q, j)| {
                    let sigma = if j.kind == JointKind::Revolute {
                        SIGMA_JOINT_RAD
                    } else {
                        SIGMA_JOINT_M
                    };
                    q + sigma * unit.sample(&mut r)
                })
                .collect();
            let noisy = match *reading {
                CupReading::Slide { slide_m } => CupReading::Slide {
                    slide_m: slide_m + SIGMA_SLIDE_M * unit.sample(&mut r),
                },
                CupReading::Rod {
                    slide_m,
                    rod_angle_rad,
                    rod_length_m,
                } => rod(
                    slide_m + SIGMA_SLIDE_M * unit.sample(&mut r),
                    rod_angle_rad + SIGMA_ANGLE_RAD * unit.sample(&mut r),
                    rod_length_m + SIGMA_LENGTH_M * unit.sample(&mut r),
                ),
            };
            contacts.push(contact_entry(robot.name, &noisy, Some(joints), None));
        }
        let file = ReadingsFile {
            format: READINGS_FORMAT.to_string(),
            reference: "ur5e".to_string(),
            robots: robots
                .iter()
                .map(|robot| {
                    let entry = RobotEntry {
                        urdf: Some(robot.urdf.display().to_string()),
                        tip_link: Some("needle_tip".to_string()),
                    };
                    (robot.name.to_string(), entry)
                })
                .collect::<BTreeMap<_, _>>(),
            stand,
            sigma: SigmaEntry {
                joint_rad: Some(SIGMA_JOINT_RAD),
                joint_m: Some(SIGMA_JOINT_M),
                tip_m: None,
                slide_m: Some(SIGMA_SLIDE_M),
                rod_angle_rad: Some(SIGMA_ANGLE_RAD),
                rod_length_m: Some(SIGMA_LENGTH_M),
                seat_m: Some(SIGMA_SEAT_M),
            },
            contacts,
            truth: BTreeMap::new(),
            meta: None,
        };
        let readings = validate(&file);
        let solution = solve(&readings, Method::Ml, &SolveOptions::default()).unwrap();
        let estimate = &solution.transforms[0];
        assert_eq!(estimate.dof, Dof::Full6);
        let std = estimate.std.unwrap();
        let sigmas = [
            std.xyz_m[0],
            std.xyz_m[1],
            std.xyz_m[2],
            std.rpy_rad[0],
            std.rpy_rad[1],
            std.rpy_rad[2],
        ];
        let parameters = pose_parameters(&estimate.reference_from_robot);
        for axis in 0..6 {
            let error = if axis >= 3 {
                wrap_angle_rad(parameters[axis] - truth_parameters[axis])
            } else {
                parameters[axis] - truth_parameters[axis]
            };
            sum_squares[axis] += (error / sigmas[axis]).powi(2);
        }
    }
    let rms: Vec<f64> = sum_squares
        .iter()
        .map(|s| (s / trials as f64).sqrt())
        .collect();
    eprintln!("RMS(error/σ) per axis x y z roll pitch yaw: {rms:.3?}");
    for (axis, value) in ["x", "y", "z", "roll", "pitch", "yaw"].iter().zip(&rms) {
        assert!(
            (0.8..=1.25).contains(value),
            "{axis}: RMS(error/σ) = {value:.3}"
        );
    }
}
