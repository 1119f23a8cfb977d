//! `basecal fk` on hostile joint values, run as a user would: negative numbers
//! in every form Python writes are values, not flags; non-finite values are a
//! usage error (exit 2) naming the joint; values outside the URDF limits are
//! refused (exit 1) by the rule `solve` applies to readings. Every error is
//! one line on stderr, never a panic.

use std::process::Output;

use crate::common::basecal;

const URDF: &str = "assets/robots/paper-6r/robot.urdf";

fn fk(joints: &[&str]) -> Output {
    let mut args = vec!["fk", URDF, "--tip", "needle_tip"];
    args.extend_from_slice(joints);
    basecal(&args)
}

/// Asserts a failure with `code` and a one-line stderr containing `message`.
fn assert_fails(output: &Output, code: i32, message: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(code), "{stderr}");
    assert!(output.stdout.is_empty(), "{}", String::from_utf8_lossy(&output.stdout));
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains(message), "expected {message:?} in {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

fn stdout_ok(output: &Output) -> String {
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout.clone()).unwrap()
}

#[test]
fn negative_numbers_in_every_form_are_joint_values() {
    let text = stdout_ok(&fk(&["-1e-3", "-.5", "-1e-05", "-0.25", "-1E+0", "-0"]));
    for expected in [
        "-0.001000 rad",
        "-0.500000 rad",
        "-0.000010 rad",
        "-0.250000 rad",
        "-1.000000 rad",
    ] {
        assert!(text.contains(expected), "{expected} in {text}");
    }
    // The same values after `--` give the same pose.
    let escaped = stdout_ok(&fk(&["--", "-1e-3", "-.5", "-1e-05", "-0.25", "-1E+0", "-0"]));
    assert_eq!(text, escaped);
    let inner = stdout_ok(&fk(&["-1e-3", "--", "-.5", "-1e-05", "-0.25", "-1E+0", "-0"]));
    assert_eq!(text, inner);
}

#[test]
fn non_finite_values_are_a_usage_error_naming_the_joint() {
    for (joints, message) in [
        (
            ["0", "nan", "0", "0", "0", "0"],
            "joints[1] = 'nan' is not a finite number",
        ),
        (
            ["0", "0", "inf", "0", "0", "0"],
            "joints[2] = 'inf' is not a finite number",
        ),
        (
            ["0", "0", "0", "-inf", "0", "0"],
            "joints[3] = '-inf' is not a finite number",
        ),
        (
            ["0", "0", "0", "0", "1e400", "0"],
            "joints[4] = '1e400' is not a finite number",
        ),
        (
            ["0", "0", "0", "0", "0", "-NaN"],
            "joints[5] = '-NaN' is not a finite number",
        ),
        (
            ["0", "infinity", "0", "0", "0", "0"],
            "joints[1] = 'infinity' is not a finite number",
        ),
    ] {
        assert_fails(&fk(&joints), 2, message);
    }
}

#[test]
fn text_that_is_not_a_number_is_a_usage_error() {
    assert_fails(&fk(&["0", "abc"]), 2, "joints[1] = 'abc' is not a number");
    assert_fails(&fk(&["0", "1,5"]), 2, "joints[1] = '1,5' is not a number");
    assert_fails(
        &fk(&["0", "\u{1b}[2J\nx"]),
        2,
        "joints[1] = '\\u{1b}[2J\\nx' is not a number",
    );
    // An option after the joint values is taken as a value: say where it goes.
    let output = basecal(&["fk", URDF, "--tip", "needle_tip", "0", "--verbose"]);
    assert_fails(
        &output,
        2,
        "joints[1] = '--verbose' is not a number: put options such as --tip before the joint values",
    );
}

#[test]
fn values_outside_the_urdf_limits_are_refused() {
    assert_fails(
        &fk(&["0", "0", "2.7", "0", "0", "0"]),
        1,
        "robot.urdf: joints[2] = 2.7 rad is outside the limits [-2.6, 2.6] of joint 'joint_3'",
    );
    assert_fails(
        &fk(&["0", "0", "0", "0", "-2.5000001", "0"]),
        1,
        "joints[4] = -2.5000001 rad is outside the limits [-2.5, 2.5] of joint 'joint_5'",
    );
    assert_fails(
        &fk(&["90", "0", "0", "0", "0", "0"]),
        1,
        "joints[0] = 90 rad is outside the limits [-3.14159265, 3.14159265] of joint 'joint_1': is it in degrees? values are in radians",
    );
    // Limits are inclusive, as in `solve`.
    stdout_ok(&fk(&["3.14159265", "-3.14159265", "2.6", "0", "-2.5", "6.28318531"]));
}

#[test]
fn prismatic_limits_are_in_metres() {
    let output = basecal(&[
        "fk",
        "assets/robots/scara-650/robot.urdf",
        "--tip",
        "needle_tip",
        "0",
        "0",
        "100",
        "0",
    ]);
    assert_fails(
        &output,
        1,
        "joints[2] = 100 m is outside the limits [0, 0.18] of joint 'joint_3': is it in millimetres? values are in metres",
    );
}

#[test]
fn the_joint_count_is_checked_before_the_limits() {
    assert_fails(&fk(&["9", "0"]), 1, "chain to 'needle_tip' has 6 joints, got 2 values");
}

/// `fk --format json` (basecal/fk@1): the chain's links, each joint with
/// its kind and value, and the tip pose of the library's FK (xyz, RPY,
/// quaternion, matrix); the text printout shows the same pose.
#[test]
fn fk_json_is_the_pose_of_the_chain() {
    use basecal::pose::PoseOutput;
    let joints = ["0.3", "-1.2", "0.5", "0", "1.1", "-0.4"];
    let mut args = vec!["fk", URDF, "--tip", "needle_tip", "--format", "json"];
    args.extend_from_slice(&joints);
    let text = stdout_ok(&basecal(&args));
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(value["format"], "basecal/fk@1");
    assert_eq!(value["tip_link"], "needle_tip");
    let model = basecal::robot::urdf::load_chain(&crate::common::repo().join(URDF), "needle_tip").unwrap();
    assert_eq!(value["base_link"].as_str(), Some(model.chain.base_link.as_str()));
    let listed = value["joints"].as_array().unwrap();
    assert_eq!(listed.len(), model.chain.joints.len());
    let q: Vec<f64> = joints.iter().map(|j| j.parse().unwrap()).collect();
    for ((json, joint), q) in listed.iter().zip(&model.chain.joints).zip(&q) {
        assert_eq!(json["name"].as_str(), Some(joint.name.as_str()));
        assert_eq!(json["kind"], "revolute");
        assert_eq!(json["value"].as_f64(), Some(*q));
    }
    let pose: PoseOutput = serde_json::from_value(value["pose"].clone()).unwrap();
    let expected = PoseOutput::from_pose(&model.chain.forward(&q).unwrap());
    // serde_json reads a number back to within an ulp.
    let flat = |p: &PoseOutput| -> Vec<f64> {
        let mut all = [p.xyz_m.to_vec(), p.rpy_rad.to_vec(), p.quat_xyzw.to_vec()].concat();
        all.extend(p.matrix.iter().flatten());
        all
    };
    for (got, exact) in flat(&pose).iter().zip(flat(&expected)) {
        assert!((got - exact).abs() <= 1e-14, "{pose:?} against {expected:?}");
    }
    // The text printout: the same translation to its 6 decimals.
    let text = stdout_ok(&fk(&joints));
    let xyz = text.lines().find(|l| l.starts_with("xyz_m")).unwrap();
    let printed: Vec<f64> = xyz.split_whitespace().skip(1).map(|v| v.parse().unwrap()).collect();
    for (printed, exact) in printed.iter().zip(expected.xyz_m) {
        assert!((printed - exact).abs() <= 5e-7, "{xyz} against {:?}", expected.xyz_m);
    }
}
