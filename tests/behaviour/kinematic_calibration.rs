//! `solve --calibrate`: each robot's base transform fitted jointly with its
//! joint zero offsets (and, with `lengths`, its joint origins). Invariants:
//! from noise-free readings of as-built robots (errors drawn on the
//! identifiable parameters), every identified parameter and every base
//! transform is recovered to 1e-9; the unidentifiable parameters are named
//! with a reason; with noise, the identified parameters' errors match their
//! stated σ (RMS of error/σ within 0.8–1.25 over a seeded Monte Carlo); bad
//! input is refused with one line naming the robot, file or field.

use std::collections::BTreeMap;
use std::path::Path;

use basecal::pose::{Pose, pose_from_xyz_rpy, rotation_from_rpy};
use basecal::readings::{KinematicsTruthEntry, Readings, ReadingsFile, Sigma};
use basecal::robot::urdf::load_chain;
use basecal::robot::{Chain, IkOptions, JointKind, KinematicCorrection};
use basecal::solve::kinematics::{Calibration, KinematicCalibration, parameters};
use basecal::solve::{Method, Solution, SolveOptions, solve_calibrated};
use basecal::stand::{CupReading, StandGeometry};
use basecal::synthetic::{SyntheticRobot, SyntheticSetup};
use rand_chacha::ChaCha8Rng;

use crate::common::{rng, robot_urdf, uniform};

/// A robot of a synthetic calibration: its model, a start configuration the
/// contacts are spread around, where on the rail it touches and how long a rod.
struct Arm {
    name: &'static str,
    model: &'static str,
    q0: &'static [f64],
    slide_m: f64,
    rod_length_m: [f64; 2],
    base_yaw_rad: f64,
}

const UR5E: Arm = Arm {
    name: "ur5e",
    model: "ur5e",
    q0: &[0.0, -1.2, 1.6, -1.97, -1.57, 0.0],
    slide_m: 0.0,
    rod_length_m: [0.05, 0.25],
    base_yaw_rad: 0.4,
};
const SCARA: Arm = Arm {
    name: "scara",
    model: "scara-650",
    q0: &[0.3, 1.6, 0.09, 0.0],
    slide_m: 2.0,
    rod_length_m: [0.03, 0.1],
    base_yaw_rad: 2.0,
};
const ARM6: Arm = Arm {
    name: "arm6",
    model: "paper-6r",
    q0: &[0.0, -1.4, 0.3, 0.2, 1.7416, 0.0],
    slide_m: 0.0,
    rod_length_m: [0.1, 0.25],
    base_yaw_rad: -0.7,
};
const PAPER_SCARA: Arm = Arm {
    name: "pscara",
    model: "paper-scara",
    q0: &[0.3, -0.6, 0.0, 0.0],
    slide_m: 2.0,
    rod_length_m: [0.03, 0.1],
    base_yaw_rad: 1.0,
};

/// Readings of two as-built robots (the first the reference) touching
/// `contacts` random stand points each; with `noise`, every sensor and the
/// seating get their σ. The truth carries the poses and the kinematic errors.
fn readings(
    arms: [&Arm; 2],
    errors: &[KinematicCorrection; 2],
    contacts: usize,
    seed: u64,
    noise: Option<(&Sigma, &mut ChaCha8Rng)>,
) -> Readings {
    let mut rng = rng(seed);
    let stand = StandGeometry {
        slide_cup_m: [0.03, -0.02, 0.01],
        rod_pivot_m: [0.0, 0.05, 0.0],
        rod_cup_rise_m: 0.02,
    };
    let world_from_stand = pose_from_xyz_rpy([0.45, -0.25, 0.05], [0.004, -0.003, 0.3]);
    let mut robots = Vec::new();
    let mut plan = Vec::new();
    for (index, (arm, error)) in arms.iter().zip(errors).enumerate() {
        let urdf_path = robot_urdf(arm.model);
        let nominal = load_chain(&urdf_path, "needle_tip").unwrap().chain;
        let tip0 = nominal.forward(arm.q0).unwrap().translation.vector;
        let centre = stand.seat_point(&CupReading::Rod {
            slide_m: arm.slide_m,
            rod_angle_rad: 0.0,
            rod_length_m: 0.0,
        });
        let world_centre = world_from_stand.transform_point(&centre.into()).coords;
        let rotation = rotation_from_rpy([
            uniform(&mut rng, -0.01, 0.01),
            uniform(&mut rng, -0.01, 0.01),
            arm.base_yaw_rad,
        ]);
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
            let slide_m = arm.slide_m + uniform(&mut rng, -0.05, 0.05);
            let reading = if i % 5 == 0 {
                CupReading::Slide { slide_m }
            } else {
                CupReading::Rod {
                    slide_m,
                    rod_angle_rad: uniform(&mut rng, -3.1, 3.1),
                    rod_length_m: uniform(&mut rng, arm.rod_length_m[0], arm.rod_length_m[1]),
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
    let starts: Vec<Vec<f64>> = setup
        .plan
        .iter()
        .map(|(index, reading)| {
            let robot = &setup.robots[*index];
            let seat = setup.world_seat_point(reading);
            (0..100)
                .find_map(|attempt| {
                    let spread = if attempt < 99 { 0.4 } else { 0.0 };
                    let start: Vec<f64> = robot
                        .ik_start
                        .iter()
                        .zip(&robot.chain.joints)
                        .map(|(q, joint)| match joint.kind {
                            JointKind::Revolute => q + spread * uniform(&mut rng, -1.0, 1.0),
                            JointKind::Prismatic => q + spread * uniform(&mut rng, -0.02, 0.02),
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
                .unwrap_or_else(|| panic!("{} cannot reach {reading:?}", robot.name))
        })
        .collect();
    let mut file: ReadingsFile = setup.readings(&starts, noise).unwrap();
    for (arm, error) in arms.iter().zip(errors) {
        let dof = setup.robots.iter().find(|r| r.name == arm.name).unwrap().chain.dof();
        file.truth
            .kinematics
            .insert(arm.name.to_string(), KinematicsTruthEntry::from_correction(error, dof));
    }
    Readings::from_file(&file, Path::new("synthetic.json"), Path::new("/")).unwrap()
}

fn nominal_chain(arm: &Arm) -> Chain {
    load_chain(&robot_urdf(arm.model), "needle_tip").unwrap().chain
}

fn calibrate(readings: &Readings, mode: Calibration) -> Solution {
    solve_calibrated(readings, Method::Ml, &SolveOptions::default(), Some(mode)).unwrap()
}

fn calibration_of<'a>(solution: &'a Solution, robot: &str) -> &'a KinematicCalibration {
    solution.kinematics.iter().find(|k| k.robot == robot).unwrap()
}

/// Random errors on the parameters `identified` names (up to 5e-4 rad or m), 0 elsewhere.
fn errors_on(chain: &Chain, mode: Calibration, identified: &[String], rng: &mut ChaCha8Rng) -> KinematicCorrection {
    let mut correction = KinematicCorrection::zeros(chain.dof());
    for parameter in parameters(chain, mode) {
        if identified.contains(&parameter.name(chain)) {
            let value = uniform(rng, -5e-4, 5e-4);
            match parameter.kind {
                basecal::solve::kinematics::ParameterKind::Zero => correction.zero[parameter.joint] = value,
                basecal::solve::kinematics::ParameterKind::Origin(axis) => {
                    correction.origin_m[parameter.joint][axis] = value
                }
            }
        }
    }
    correction
}

fn identified_names(calibration: &KinematicCalibration) -> Vec<String> {
    calibration
        .parameters
        .iter()
        .filter(|p| p.identified)
        .map(|p| p.name.clone())
        .collect()
}

fn unidentified(calibration: &KinematicCalibration) -> BTreeMap<String, String> {
    calibration
        .parameters
        .iter()
        .filter(|p| !p.identified)
        .map(|p| (p.name.clone(), p.reason.clone().unwrap_or_default()))
        .collect()
}

/// One noise-free case: which parameters the contacts identify (at the
/// nominal model), then errors on those, then recovery.
fn noise_free_case(arms: [&Arm; 2], mode: Calibration, seed: u64) -> [KinematicCalibration; 2] {
    let chains = [nominal_chain(arms[0]), nominal_chain(arms[1])];
    let none = [
        KinematicCorrection::zeros(chains[0].dof()),
        KinematicCorrection::zeros(chains[1].dof()),
    ];
    let probe = calibrate(&readings(arms, &none, 24, seed, None), mode);
    let mut draw = rng(seed ^ 0x5eed);
    let errors = [0, 1].map(|i| {
        let names = identified_names(calibration_of(&probe, arms[i].name));
        errors_on(&chains[i], mode, &names, &mut draw)
    });
    let readings = readings(arms, &errors, 24, seed, None);
    let solution = calibrate(&readings, mode);
    for (i, arm) in arms.iter().enumerate() {
        let calibration = calibration_of(&solution, arm.name);
        assert_eq!(
            unidentified(calibration),
            unidentified(calibration_of(&probe, arm.name)),
            "{}: the identified set depends on the errors",
            arm.name
        );
        for (parameter, estimate) in parameters(&chains[i], mode).iter().zip(&calibration.parameters) {
            let truth = parameter.value_in(&errors[i]);
            if estimate.identified {
                assert!(
                    (estimate.value - truth).abs() < 1e-9,
                    "{} {mode:?} seed {seed}: {} = {:e}, truth {truth:e}",
                    arm.name,
                    estimate.name,
                    estimate.value
                );
                assert!(estimate.std.is_some_and(|s| s.is_finite() && s > 0.0));
            } else {
                assert_eq!(estimate.value, 0.0);
                assert!(estimate.std.is_none() && estimate.reason.is_some());
            }
        }
        let error = calibration.error.expect("truth.kinematics given");
        for e in [error.zero_rad_max, error.origin_m_max].into_iter().flatten() {
            assert!(e < 1e-9, "{}: {error:?}", arm.name);
        }
        assert!(calibration.condition_number.is_finite() && calibration.condition_number >= 1.0);
        assert!(calibration.observability_o1 > 0.0);
    }
    for transform in &solution.transforms {
        let e = transform.error.expect("truth given");
        assert!(
            e.tran_m < 1e-9 && e.rot_geodesic_rad < 1e-9,
            "{} {mode:?} seed {seed}: {e:?}",
            transform.robot
        );
    }
    [0, 1].map(|i| calibration_of(&solution, arms[i].name).clone())
}

#[test]
fn noise_free_readings_recover_every_identified_parameter_and_the_base() {
    for mode in [Calibration::Offsets, Calibration::OffsetsAndLengths] {
        for (pair, seeds) in [([&UR5E, &SCARA], [1, 2, 3]), ([&ARM6, &PAPER_SCARA], [4, 5, 6])] {
            for seed in seeds {
                let calibrations = noise_free_case(pair, mode, seed);
                for c in &calibrations {
                    eprintln!(
                        "{} {}: seed {seed}, condition {:.3e}, O1 {:.3e}, errors {:?}, unidentified {:?}",
                        c.robot,
                        mode.name(),
                        c.condition_number,
                        c.observability_o1,
                        c.error,
                        unidentified(c)
                    );
                }
            }
        }
    }
}
