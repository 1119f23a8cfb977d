//! `import --sigma-from-data`: the windows' scatter sets the readings' joint
//! σ (the standard error of a window's mean, docs/bags.md): on the `rosbags`
//! fixture's known white noise it is the noise over √n, on the same noise
//! made correlated (an exponential filter) the lag-1 correction keeps it
//! near the true standard error of the mean, a quantised encoder with no
//! scatter gets its quantum/√12 or an error, and the σ changes the
//! solution's weights and χ².

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::Path;

use basecal::bag::{cdr, import};
use basecal::readings::{Readings, ReadingsFile};
use basecal::solve::{Method, SolveOptions, solve_calibrated};
use basecal::study::overrides::{Override, load_scene_with};
use serde_json::Value;

use crate::common::repo;
use crate::ros_bags::{fixture, import_error, options, paper_exp1, rewrite};

/// The fixture's joint noise (make_paper_exp1_bag.py): revolute, rad; the SCARA's prismatic joint, m.
const NOISE_RAD: f64 = 2e-5;
const NOISE_M: f64 = 1e-6;
/// A joint's pooled sample std over a robot's two windows (~64 degrees of
/// freedom) has a relative 1σ of about 1/√128 = 9 %: each joint's within 30 %
/// (3.4σ), the mean of the nine revolute joints' within 10 % (3.3σ of that mean).
const ONE_JOINT: f64 = 0.30;
const NINE_JOINTS: f64 = 0.10;

fn import_with_sigma(scene: &basecal::scene::Scene, bag: &Path, out: &Path) -> ReadingsFile {
    let mut opts = options(bag, out);
    opts.sigma_from_data = true;
    import(scene, &opts).unwrap();
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

/// The per-joint entries of the file's `meta.sigma_from_data`: (robot, entry).
fn joints(file: &ReadingsFile) -> Vec<(String, Value)> {
    let meta = file.meta.as_ref().unwrap();
    let joints = meta["sigma_from_data"]["joints"].as_object().unwrap();
    joints
        .iter()
        .flat_map(|(robot, list)| list.as_array().unwrap().iter().map(|j| (robot.clone(), j.clone())))
        .collect()
}

fn is_prismatic(robot: &str, joint: &Value) -> bool {
    robot == "scara" && joint["joint"] == "joint_3"
}

fn chi2(path: &Path) -> f64 {
    let readings = Readings::load(path).unwrap();
    solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), None)
        .unwrap()
        .chi2_per_dof
        .unwrap()
}

#[test]
fn white_noise_gives_its_sigma_over_root_n_and_changes_chi2() {
    let scene = paper_exp1();
    let dir = tempfile::tempdir().unwrap();
    let bag = fixture("paper-exp1-rosbags");
    let out = dir.path().join("sigma.json");
    let file = import_with_sigma(&scene, &bag, &out);
    let entries = joints(&file);
    assert_eq!(entries.len(), 10);
    let (mut ratio_sum, mut revolute, mut largest_rad) = (0.0, 0, 0.0_f64);
    for (robot, joint) in &entries {
        let noise = if is_prismatic(robot, joint) { NOISE_M } else { NOISE_RAD };
        let std = joint["sample_std"].as_f64().unwrap();
        assert!((std / noise - 1.0).abs() < ONE_JOINT, "{robot} {joint}");
        // The reading's σ: the noise over √n of the robot's shortest window.
        let n = joint["fewest_samples"].as_f64().unwrap();
        let sigma = joint["sigma"].as_f64().unwrap();
        assert!(
            (sigma * n.sqrt() / noise - 1.0).abs() < ONE_JOINT + 0.1,
            "{robot} {joint}"
        );
        if !is_prismatic(robot, joint) {
            ratio_sum += std / noise;
            revolute += 1;
            largest_rad = largest_rad.max(sigma);
        }
    }
    assert!((ratio_sum / revolute as f64 - 1.0).abs() < NINE_JOINTS, "{ratio_sum}");
    // One σ per joint kind in the readings format: the largest joint's.
    assert_eq!(file.sigma.joint_rad, Some(largest_rad));
    assert_eq!(file.sigma.joint_relative, None);

    // The scene's Eq. 12 joint σ (λ·1e-3/√12 per rad, ~4.5e-5 at 1.57 rad)
    // against the data's ~4e-6: heavier joint weights, a larger χ².
    let plain = dir.path().join("plain.json");
    import(&scene, &options(&bag, &plain)).unwrap();
    let (with_data, without) = (chi2(&out), chi2(&plain));
    assert!(with_data > without * 1.1, "chi2 {with_data} against {without}");
}

#[test]
fn correlated_noise_is_corrected_for_its_lag1_autocorrelation() {
    // Each robot joint through y_k = A·y_(k-1) + (1 − A)·x_k: in a still
    // window the white noise becomes AR(1) with ρ = A and variance
    // σ²(1 − A)/(1 + A), while the variance of a window's mean stays about σ²/n.
    const A: f64 = 0.5;
    let scene = paper_exp1();
    let dir = tempfile::tempdir().unwrap();
    let filtered = dir.path().join("filtered.mcap");
    let state: RefCell<BTreeMap<String, Vec<f64>>> = RefCell::default();
    rewrite(
        &fixture("paper-exp1-rosbags/paper-exp1-rosbags.mcap"),
        &filtered,
        |_| true,
        |topic, _, data| {
            if topic == "/stand/joint_states" {
                return data;
            }
            let message = cdr::decode_joint_state(&data).unwrap();
            let mut state = state.borrow_mut();
            let y = state
                .entry(topic.to_string())
                .or_insert_with(|| message.position.clone());
            for (y, x) in y.iter_mut().zip(&message.position) {
                *y = A * *y + (1.0 - A) * x;
            }
            let names: Vec<&str> = message.name.iter().map(String::as_str).collect();
            cdr::encode_joint_state(message.stamp_ns, "", &names, y)
        },
    );
    let file = import_with_sigma(&scene, &filtered, &dir.path().join("sigma.json"));
    let (mut corrected, mut uncorrected, mut revolute) = (0.0, 0.0, 0);
    for (robot, joint) in joints(&file) {
        if is_prismatic(&robot, &joint) {
            continue;
        }
        let n = joint["fewest_samples"].as_f64().unwrap();
        // The exact variance of the mean of n AR(1) samples.
        let var_y = NOISE_RAD.powi(2) * (1.0 - A) / (1.0 + A);
        let factor = (1.0 + A) / (1.0 - A) - 2.0 * A * (1.0 - A.powf(n)) / (n * (1.0 - A).powi(2));
        let true_standard_error = (var_y * factor / n).sqrt();
        corrected += joint["standard_error"].as_f64().unwrap() / true_standard_error;
        uncorrected += joint["sample_std"].as_f64().unwrap() / n.sqrt() / true_standard_error;
        revolute += 1;
        let rho = joint["lag1_autocorrelation"].as_f64().unwrap();
        assert!(rho > 0.2 && rho < 0.7, "{robot} {joint}");
    }
    let (corrected, uncorrected) = (corrected / revolute as f64, uncorrected / revolute as f64);
    // The sample lag-1 autocorrelation of ~33 samples is biased low (by about
    // (1 + 4ρ)/n), so the correction falls a little short; without it the
    // standard error would be √((1 − ρ)/(1 + ρ)) = 0.58 of the truth.
    assert!(
        (0.75..1.25).contains(&corrected),
        "corrected {corrected}, uncorrected {uncorrected}"
    );
    assert!(uncorrected < 0.7, "uncorrected {uncorrected}");
}

#[test]
fn a_quantised_encoder_without_scatter_gets_its_quantum_or_an_error() {
    // Every robot joint rounded to 1e-3 (rad or m): the noise (2e-5) never
    // crosses a step at the contacts' joints, so every window is constant.
    const STEP: f64 = 1e-3;
    let dir = tempfile::tempdir().unwrap();
    let quantised = dir.path().join("quantised.mcap");
    rewrite(
        &fixture("paper-exp1-rosbags/paper-exp1-rosbags.mcap"),
        &quantised,
        |_| true,
        |topic, _, data| {
            if topic == "/stand/joint_states" {
                return data;
            }
            let message = cdr::decode_joint_state(&data).unwrap();
            let position: Vec<f64> = message.position.iter().map(|q| (q / STEP).round() * STEP).collect();
            let names: Vec<&str> = message.name.iter().map(String::as_str).collect();
            cdr::encode_joint_state(message.stamp_ns, "", &names, &position)
        },
    );
    let scene = paper_exp1();
    let mut opts = options(&quantised, &dir.path().join("out.json"));
    opts.sigma_from_data = true;
    let error = import_error(&scene, &opts);
    assert!(
        error.contains("quantised.mcap: --sigma-from-data: every revolute joint is constant in every window")
            && error.contains("states no resolution"),
        "{error}"
    );

    // The scene states the encoder's resolution: σ = resolution/√12 (a uniform error).
    let stated = load_scene_with(
        &repo().join("scenes/paper-exp1.toml"),
        &[Override::parse(&format!("sensors.joint.resolution={STEP}")).unwrap()],
        basecal::scene::PlanRanges::Check,
    )
    .unwrap();
    let file = import_with_sigma(&stated, &quantised, &dir.path().join("stated.json"));
    let expected = STEP / 12f64.sqrt();
    assert!(
        (file.sigma.joint_rad.unwrap() - expected).abs() < 1e-15,
        "{:?}",
        file.sigma
    );
    assert!(
        (file.sigma.joint_m.unwrap() - expected).abs() < 1e-15,
        "{:?}",
        file.sigma
    );
    for (robot, joint) in joints(&file) {
        assert_eq!(joint["sample_std"].as_f64(), Some(0.0), "{robot} {joint}");
        assert_eq!(joint["quantum"].as_f64(), Some(STEP), "{robot} {joint}");
    }
}
