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

use basecal::fixtures::synthetic::{CalibrationArm, calibration_readings};
use basecal::readings::{Readings, ReadingsFile, Sigma};
use basecal::robot::urdf::load_chain;
use basecal::robot::{Chain, KinematicCorrection};
use basecal::solve::kinematics::{Calibration, KinematicCalibration, parameters};
use basecal::solve::{Method, Solution, SolveOptions, gauge, solve_calibrated};
use rand_chacha::ChaCha8Rng;

use crate::common::{basecal, parse_ur_yaml, repo, rng, robot_urdf, uniform, ur_macro_tool0};

/// The robots of the synthetic calibrations.
type Arm = CalibrationArm;

const UR5E: Arm = basecal::fixtures::synthetic::UR5E_CALIBRATION_ARM;
const SCARA: Arm = basecal::fixtures::synthetic::SCARA_CALIBRATION_ARM;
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
    let file = readings_file(arms, errors, contacts, seed, noise);
    Readings::from_file(&file, Path::new("synthetic.json"), Path::new("/")).unwrap()
}

/// The file of [`readings`] (URDF paths absolute).
fn readings_file(
    arms: [&Arm; 2],
    errors: &[KinematicCorrection; 2],
    contacts: usize,
    seed: u64,
    noise: Option<(&Sigma, &mut ChaCha8Rng)>,
) -> ReadingsFile {
    calibration_readings(&repo().join("assets/robots"), arms, errors, contacts, seed, noise).unwrap()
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

/// Every identified parameter of `calibration` within 1e-9 of its as-built error.
fn assert_identified_exact(
    label: &str,
    chain: &Chain,
    calibration: &KinematicCalibration,
    errors: &KinematicCorrection,
) {
    for (parameter, estimate) in parameters(chain, calibration.mode).iter().zip(&calibration.parameters) {
        let truth = parameter.value_in(errors);
        if estimate.identified {
            assert!(
                (estimate.value - truth).abs() < 1e-9,
                "{label}: {} = {:e}, truth {truth:e}",
                estimate.name,
                estimate.value
            );
        }
    }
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
        assert_identified_exact(
            &format!("{} {mode:?} seed {seed}", arm.name),
            &chains[i],
            calibration,
            &errors[i],
        );
        for estimate in &calibration.parameters {
            if estimate.identified {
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

/// The parameters each robot's contacts cannot identify, and why, in `offsets` mode.
fn expected_offsets_unidentified(robot: &str) -> BTreeMap<String, String> {
    let entries: &[(&str, &str)] = match robot {
        "ur5e" => &[
            ("shoulder_pan_joint.zero_rad", "not separable from the base yaw"),
            ("wrist_3_joint.zero_rad", "not observable from these contacts"),
        ],
        "arm6" => &[
            ("joint_1.zero_rad", "not separable from the base yaw"),
            ("joint_6.zero_rad", "not observable from these contacts"),
        ],
        _ => &[
            ("joint_1.zero_rad", "not separable from the base yaw"),
            ("joint_3.zero_m", "not separable from the base z"),
            ("joint_4.zero_rad", "not observable from these contacts"),
        ],
    };
    entries.iter().map(|(n, r)| (n.to_string(), r.to_string())).collect()
}

#[test]
fn noise_free_readings_recover_every_identified_parameter_and_the_base() {
    for mode in [Calibration::Offsets, Calibration::OffsetsAndLengths] {
        for (pair, seeds) in [([&UR5E, &SCARA], [1, 2, 3]), ([&ARM6, &PAPER_SCARA], [4, 5, 6])] {
            for seed in seeds {
                let calibrations = noise_free_case(pair, mode, seed);
                for c in &calibrations {
                    let found = unidentified(c);
                    let expected = expected_offsets_unidentified(&c.robot);
                    if mode == Calibration::Offsets {
                        assert_eq!(found, expected, "{}", c.robot);
                    } else {
                        // The offsets' reasons stand; the first joint's origin is the base's translation.
                        for (name, reason) in &expected {
                            assert_eq!(found.get(name), Some(reason), "{}: {name}", c.robot);
                        }
                        let first = &c.parameters[0].name.split('.').next().unwrap().to_string();
                        for axis in ["x", "y", "z"] {
                            assert_eq!(
                                found.get(&format!("{first}.origin_{axis}_m")).map(String::as_str),
                                Some(format!("not separable from the base {axis}").as_str()),
                                "{}",
                                c.robot
                            );
                        }
                    }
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

/// Seeded Monte Carlo with every sensor's noise: the identified parameters'
/// errors in units of their stated σ have an RMS near 1.
#[test]
fn the_stated_sigma_of_the_identified_parameters_matches_their_scatter() {
    let arms = [&UR5E, &SCARA];
    let chains = [nominal_chain(arms[0]), nominal_chain(arms[1])];
    let sigma = Sigma::default();
    for (mode, seed) in [(Calibration::Offsets, 11), (Calibration::OffsetsAndLengths, 12)] {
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
        let mut noise = rng(seed + 1000);
        let (mut sum, mut count) = (0.0, 0usize);
        let trials = 60;
        for _ in 0..trials {
            let readings = readings(arms, &errors, 24, seed, Some((&sigma, &mut noise)));
            let solution = calibrate(&readings, mode);
            for (i, arm) in arms.iter().enumerate() {
                let calibration = calibration_of(&solution, arm.name);
                for (parameter, estimate) in parameters(&chains[i], mode).iter().zip(&calibration.parameters) {
                    if let Some(std) = estimate.std {
                        let z = (estimate.value - parameter.value_in(&errors[i])) / std;
                        sum += z * z;
                        count += 1;
                    }
                }
            }
        }
        let rms = (sum / count as f64).sqrt();
        eprintln!(
            "{}: RMS(error/σ) = {rms:.3} over {count} estimates ({trials} trials)",
            mode.name()
        );
        assert!((0.8..=1.25).contains(&rms), "{}: RMS(error/σ) = {rms}", mode.name());
    }
}

/// Writes a readings file into `dir` and returns its path as text.
fn write_file(dir: &Path, name: &str, file: &ReadingsFile) -> String {
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string_pretty(file).unwrap()).unwrap();
    path.display().to_string()
}

/// The one stderr line of a failed run.
fn refused(output: &std::process::Output) -> String {
    assert!(
        !output.status.success(),
        "expected a refusal: {}",
        String::from_utf8_lossy(&output.stdout)
    );
    let stderr = String::from_utf8_lossy(&output.stderr).to_string();
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    stderr
}

fn no_errors(arms: [&Arm; 2]) -> [KinematicCorrection; 2] {
    [0, 1].map(|i| KinematicCorrection::zeros(nominal_chain(arms[i]).dof()))
}

#[test]
fn too_few_contacts_for_the_parameters_are_refused_naming_the_robot_and_counts() {
    let output = basecal(&["solve", "scenes/readings/paper-exp1.json", "--calibrate", "offsets"]);
    let line = refused(&output);
    assert!(
        line.contains("robot 'arm6': --calibrate offsets: 2 contacts give 6 residuals, fewer than the 10 parameters")
            && line.contains("touch at least 4 points"),
        "{line}"
    );
    let readings = readings([&UR5E, &SCARA], &no_errors([&UR5E, &SCARA]), 6, 3, None);
    let error = solve_calibrated(
        &readings,
        Method::Ml,
        &SolveOptions::default(),
        Some(Calibration::OffsetsAndLengths),
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("robot 'scara': --calibrate offsets,lengths: 6 contacts give 18 residuals, fewer than the 22"),
        "{error}"
    );
}

#[test]
fn calibrate_needs_joint_readings_and_the_ml_method() {
    let dir = tempfile::tempdir().unwrap();
    // Tip readings only: nothing to calibrate.
    let mut file = readings_file([&UR5E, &SCARA], &no_errors([&UR5E, &SCARA]), 8, 5, None);
    for contact in &mut file.contacts {
        let robot = if contact.robot == "ur5e" { &UR5E } else { &SCARA };
        let chain = nominal_chain(robot);
        let tip = chain
            .forward(contact.joints.as_ref().unwrap())
            .unwrap()
            .translation
            .vector;
        contact.joints = None;
        contact.tip_m = Some(tip.into());
    }
    file.truth.kinematics.clear();
    let path = write_file(dir.path(), "tips.json", &file);
    let line = refused(&basecal(&["solve", &path, "--calibrate", "offsets"]));
    assert!(
        line.contains("tips.json: contacts: --calibrate needs joint readings, but every contact gives tip_m"),
        "{line}"
    );
    let line = refused(&basecal(&[
        "solve",
        &path,
        "--method",
        "rigid",
        "--calibrate",
        "offsets",
    ]));
    assert!(
        line.contains("--calibrate fits kinematic parameters with --method ml only, not --method rigid"),
        "{line}"
    );
    let usage = basecal(&["solve", &path, "--calibrate", "lengths"]);
    assert_eq!(usage.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&usage.stderr);
    assert!(
        stderr.contains("give 'offsets' (joint zero offsets) or 'offsets,lengths'"),
        "{stderr}"
    );
}

/// A change to a readings file's JSON.
type Edit = fn(&mut serde_json::Value);

#[test]
fn bad_truth_kinematics_are_refused_naming_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let good = readings_file([&UR5E, &SCARA], &no_errors([&UR5E, &SCARA]), 8, 6, None);
    let cases: [(&str, Edit, &str); 4] = [
        (
            "short.json",
            |v| v["truth"]["kinematics"]["ur5e"]["joint_zero_error_rad"] = serde_json::json!([0, 0]),
            "short.json: truth.kinematics.ur5e.joint_zero_error_rad: 2 values, but the chain of 'ur5e' has 6 moving joints",
        ),
        (
            "degrees.json",
            |v| v["truth"]["kinematics"]["scara"]["joint_origin_error_m"][1][0] = serde_json::json!(0.5),
            "degrees.json: truth.kinematics.scara.joint_origin_error_m[1][0]: 0.5 is beyond ±0.1 (rad or m)",
        ),
        (
            "unknown.json",
            |v| {
                let entry = v["truth"]["kinematics"]["ur5e"].clone();
                v["truth"]["kinematics"]["kuka"] = entry;
            },
            "unknown.json: truth.kinematics.kuka: unknown robot 'kuka' (robots: scara, ur5e)",
        ),
        (
            "typo.json",
            |v| v["truth"]["kinematics"]["ur5e"]["joint_zero_errors"] = serde_json::json!([]),
            "unknown field `joint_zero_errors`",
        ),
    ];
    for (name, edit, expected) in cases {
        let mut value = serde_json::to_value(&good).unwrap();
        edit(&mut value);
        let path = dir.path().join(name);
        std::fs::write(&path, serde_json::to_string_pretty(&value).unwrap()).unwrap();
        let line = refused(&basecal(&["solve", path.to_str().unwrap()]));
        assert!(line.contains(expected), "{line}");
    }
}

#[test]
fn without_calibrate_the_solution_has_no_kinematics_and_truth_kinematics_round_trip() {
    let arms = [&UR5E, &SCARA];
    let file = readings_file(arms, &no_errors(arms), 8, 7, None);
    let text = serde_json::to_string(&file).unwrap();
    let back: ReadingsFile = basecal::readings::parse_readings(&text, Path::new("x.json")).unwrap();
    assert_eq!(back.truth.poses.len(), 1);
    for (robot, entry) in &file.truth.kinematics {
        let read = &back.truth.kinematics[robot];
        assert_eq!(read.joint_zero_error_rad.len(), entry.joint_zero_error_rad.len());
        assert_eq!(read.joint_origin_error_m.len(), entry.joint_origin_error_m.len());
    }
    let readings = Readings::from_file(&file, Path::new("x.json"), Path::new("/")).unwrap();
    let solution = solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), None).unwrap();
    assert!(solution.kinematics.is_empty());
    assert!(!basecal::report::to_json(&solution).unwrap().contains("kinematics"));
}

/// The file `--format ur-calibration` writes, built as ur_description's
/// ur_macro.xacro builds it (each entry the origin of its joint, then the
/// flange and tool0 rotations), is the identified model: tool0 within 1e-9 m
/// and 1e-9 rad of the as-built arm's at random configurations.
#[test]
fn ur_calibration_yaml_builds_the_identified_arm_in_ur_macro() {
    let arms = [&UR5E, &SCARA];
    let chains = [nominal_chain(arms[0]), nominal_chain(arms[1])];
    let mode = Calibration::OffsetsAndLengths;
    let probe = calibrate(&readings(arms, &no_errors(arms), 24, 8, None), mode);
    let mut draw = rng(8);
    let errors = [0, 1].map(|i| {
        errors_on(
            &chains[i],
            mode,
            &identified_names(calibration_of(&probe, arms[i].name)),
            &mut draw,
        )
    });
    let dir = tempfile::tempdir().unwrap();
    let path = write_file(dir.path(), "ur.json", &readings_file(arms, &errors, 24, 8, None));
    let output = basecal(&[
        "solve",
        &path,
        "--calibrate",
        "offsets,lengths",
        "--format",
        "ur-calibration",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = String::from_utf8(output.stdout).unwrap();
    let (entries, hash) = parse_ur_yaml(&text);
    assert!(hash.starts_with("basecal_"), "{hash}");
    let names = ["shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3"];
    assert_eq!(
        entries.keys().cloned().collect::<std::collections::BTreeSet<_>>(),
        names.iter().map(|n| n.to_string()).collect()
    );
    let as_built_tool0 = load_chain(&robot_urdf(UR5E.model), "tool0")
        .unwrap()
        .chain
        .corrected(&errors[0]);
    let mut q_rng = rng(9);
    for _ in 0..20 {
        let q: Vec<f64> = (0..6).map(|_| uniform(&mut q_rng, -3.0, 3.0)).collect();
        let a = ur_macro_tool0(&entries, &q);
        let b = as_built_tool0.forward(&q).unwrap();
        let distance = (a.translation.vector - b.translation.vector).norm();
        assert!(distance < 1e-9, "tool0 {distance:e} m apart at {q:?}");
        assert!(a.rotation.angle_to(&b.rotation) < 1e-9, "{q:?}");
    }
    // The URDF output carries the corrected joints too; a non-UR robot alone is refused.
    let urdf = basecal(&["solve", &path, "--calibrate", "offsets", "--format", "urdf"]);
    let urdf = String::from_utf8(urdf.stdout).unwrap();
    // One well-formed XML document (a '--' in a comment, or two roots, is not).
    let elements = crate::fuzz_inputs::parse_xml(&urdf).unwrap_or_else(|e| panic!("{e}:\n{urdf}"));
    assert_eq!(elements[0].name, "robot");
    assert!(
        urdf.contains("  <joint name=\"elbow_joint\" type=\"revolute\">"),
        "{urdf}"
    );
    let scara_only = basecal(&["solve", "scenes/readings/paper-exp1.json", "--format", "ur-calibration"]);
    let line = refused(&scara_only);
    assert!(line.contains("--format ur-calibration needs --calibrate"), "{line}");
}

/// The as-built errors that move the tip as a base move would: the first
/// joint's zero and origin, and for the SCARA the heights of its vertical
/// joints and its prismatic zero. Named by the chain, not by a plan.
#[test]
fn the_base_move_parameters_of_the_shipped_robots() {
    let names = |arm: &Arm| -> Vec<String> {
        let chain = nominal_chain(arm);
        gauge::base_move_parameters(&chain)
            .iter()
            .map(|p| p.name(&chain))
            .collect()
    };
    assert_eq!(
        names(&UR5E),
        [
            "shoulder_pan_joint.zero_rad",
            "shoulder_pan_joint.origin_x_m",
            "shoulder_pan_joint.origin_y_m",
            "shoulder_pan_joint.origin_z_m",
            "shoulder_lift_joint.origin_z_m",
        ]
    );
    assert_eq!(
        names(&SCARA),
        [
            "joint_1.zero_rad",
            "joint_1.origin_x_m",
            "joint_1.origin_y_m",
            "joint_1.origin_z_m",
            "joint_2.origin_z_m",
            "joint_3.zero_m",
            "joint_3.origin_z_m",
            "joint_4.origin_z_m",
        ]
    );
}

/// Noise-free readings of robots whose as-built errors include base moves
/// (drawn on every base-move parameter besides the identified ones): the
/// calibration puts the base moves into the transform, so the error against
/// the as-built bases is their size, while the error against the truth
/// between the model bases (`error_model_frames`) is below 1e-9, with every
/// folded error named; the identified parameters are still exact.
#[test]
fn base_moves_go_into_the_transform_and_fold_out_exactly() {
    for mode in [Calibration::Offsets, Calibration::OffsetsAndLengths] {
        for (pair, seed) in [([&UR5E, &SCARA], 21), ([&ARM6, &PAPER_SCARA], 22)] {
            let chains = [nominal_chain(pair[0]), nominal_chain(pair[1])];
            let none = [
                KinematicCorrection::zeros(chains[0].dof()),
                KinematicCorrection::zeros(chains[1].dof()),
            ];
            let probe = calibrate(&readings(pair, &none, 24, seed, None), mode);
            let mut draw = rng(seed);
            let mut folded_expected = Vec::new();
            let errors = [0, 1].map(|i| {
                let moves: Vec<String> = gauge::base_move_parameters(&chains[i])
                    .iter()
                    .map(|p| p.name(&chains[i]))
                    .collect();
                folded_expected.extend(moves.iter().map(|m| format!("{}.{m}", pair[i].name)));
                let mut names = identified_names(calibration_of(&probe, pair[i].name));
                names.extend(moves);
                errors_on(&chains[i], Calibration::OffsetsAndLengths, &names, &mut draw)
            });
            let solution = calibrate(&readings(pair, &errors, 24, seed, None), mode);
            for (i, arm) in pair.iter().enumerate() {
                let calibration = calibration_of(&solution, arm.name);
                assert_identified_exact(&format!("{} {mode:?}", arm.name), &chains[i], calibration, &errors[i]);
            }
            for transform in &solution.transforms {
                let physical = transform.error.expect("truth given");
                assert!(
                    physical.tran_m > 1e-5 || physical.rot_geodesic_rad > 1e-5,
                    "{} {mode:?}: the base moves should show against the as-built bases: {physical:?}",
                    transform.robot
                );
                let model = transform.error_model_frames.as_ref().expect("base moves in the truth");
                assert!(
                    model.error.tran_m < 1e-9 && model.error.rot_geodesic_rad < 1e-9,
                    "{} {mode:?}: {model:?}",
                    transform.robot
                );
                assert_eq!(model.folded, folded_expected);
            }
            let json = basecal::report::to_json(&solution).unwrap();
            assert!(
                json.contains("\"error_model_frames\"") && json.contains("\"folded\""),
                "{json}"
            );
            let text = basecal::report::to_text(&solution);
            assert!(
                text.contains("error vs truth between the model bases: e_tran 0.0000 mm"),
                "{text}"
            );
        }
    }
}

/// Without base moves in the truth there is nothing to fold: no `error_model_frames`.
#[test]
fn no_base_moves_no_model_frames_error() {
    let chains = [nominal_chain(&UR5E), nominal_chain(&SCARA)];
    let mut draw = rng(23);
    let probe = calibrate(
        &readings([&UR5E, &SCARA], &no_errors([&UR5E, &SCARA]), 24, 23, None),
        Calibration::Offsets,
    );
    let errors = [0, 1].map(|i| {
        let arm = [&UR5E, &SCARA][i];
        let names = identified_names(calibration_of(&probe, arm.name));
        errors_on(&chains[i], Calibration::Offsets, &names, &mut draw)
    });
    let solution = calibrate(&readings([&UR5E, &SCARA], &errors, 24, 23, None), Calibration::Offsets);
    assert!(solution.transforms.iter().all(|t| t.error_model_frames.is_none()));
    assert!(
        !basecal::report::to_json(&solution)
            .unwrap()
            .contains("error_model_frames")
    );
}
