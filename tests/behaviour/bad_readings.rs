//! Bad readings files make `basecal solve` exit non-zero with one line on
//! stderr naming the file, the field or contact, and what is wrong; never a
//! panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use crate::common::*;
use serde_json::{Value, json};

fn valid() -> Value {
    let text = std::fs::read_to_string(shipped_readings("paper-exp1.json")).unwrap();
    let mut value: Value = serde_json::from_str(&text).unwrap();
    value["robots"]["arm6"]["urdf"] = json!(robot_urdf("paper-6r").display().to_string());
    value["robots"]["scara"]["urdf"] = json!(robot_urdf("paper-scara").display().to_string());
    value
}

/// Runs `basecal solve` on `text` and returns its single stderr line.
fn solve_error(dir: &Path, name: &str, text: &str, method: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args(["solve", path.to_str().unwrap(), "--method", method])
        .output()
        .unwrap();
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert_eq!(output.status.code(), Some(1), "{name}: exit status; stderr: {stderr}");
    assert!(output.stdout.is_empty(), "{name}: nothing on stdout");
    assert_eq!(stderr.lines().count(), 1, "{name}: one line: {stderr}");
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    assert!(stderr.contains(name), "{name}: the file is named: {stderr}");
    stderr
}

fn case(dir: &Path, name: &str, edit: impl FnOnce(&mut Value), expected: &[&str]) {
    let mut value = valid();
    edit(&mut value);
    let line = solve_error(dir, name, &serde_json::to_string_pretty(&value).unwrap(), "ml");
    for part in expected {
        assert!(line.contains(part), "{name}: expected {part:?} in: {line}");
    }
}

#[test]
fn malformed_json_names_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let line = solve_error(
        dir.path(),
        "truncated.json",
        "{\n  \"format\": \"basecal/readings@1\",\n  \"contacts\": [",
        "ml",
    );
    assert!(line.contains("line 3 column"), "{line}");
    let line = solve_error(dir.path(), "nan.json", "{\"format\": NaN}", "ml");
    assert!(
        line.contains("line 1 column") && line.contains("expected value"),
        "{line}"
    );
    let line = solve_error(dir.path(), "empty.json", "", "ml");
    assert!(line.contains("EOF"), "{line}");
}

#[test]
fn schema_errors_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    case(
        d,
        "unknown-field.json",
        |v| v["contacts"][1]["tips_m"] = json!([0, 0, 0]),
        &["contacts[1]", "unknown field `tips_m`"],
    );
    case(
        d,
        "unknown-top.json",
        |v| v["sigmas"] = json!({}),
        &["unknown field `sigmas`"],
    );
    case(
        d,
        "wrong-type.json",
        |v| v["contacts"][2]["slide_m"] = json!("-2.6"),
        &["contacts[2].slide_m", "invalid type: string"],
    );
    case(
        d,
        "bad-cup.json",
        |v| v["contacts"][0]["cup"] = json!("table"),
        &["contacts[0].cup", "unknown variant `table`"],
    );
    case(
        d,
        "format.json",
        |v| v["format"] = json!("basecal/readings@2"),
        &["format", "expected \"basecal/readings@1\""],
    );
    case(
        d,
        "sigma.json",
        |v| v["sigma"] = json!({"joint_rad": 0.0}),
        &["sigma.joint_rad", "not a plausible 1σ"],
    );
    case(
        d,
        "sigma-relative.json",
        |v| v["sigma"] = json!({"joint_relative": -1e-5}),
        &["sigma.joint_relative", "-0.00001 must be in [0, 0.1]"],
    );
    case(
        d,
        "big-number.json",
        |v| v["contacts"][0]["slide_m"] = json!(1e300),
        &["contacts[0].slide_m", "millimetres"],
    );
}

#[test]
fn wrong_units_and_lengths_name_the_contact() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    case(
        d,
        "degrees.json",
        |v| v["contacts"][2]["rod_angle_rad"] = json!(-45.2),
        &["contacts[2].rod_angle_rad", "degrees"],
    );
    case(
        d,
        "joint-degrees.json",
        |v| v["contacts"][0]["joints"][1] = json!(-90.0),
        &["contacts[0].joints[1]", "joint_2", "degrees"],
    );
    case(
        d,
        "mm.json",
        |v| {
            v["contacts"][3].as_object_mut().unwrap().remove("joints");
            v["contacts"][3]["tip_m"] = json!([630.7, 303.7, 300.0]);
        },
        &["contacts[3].tip_m[0]", "millimetres"],
    );
    case(
        d,
        "joint-count.json",
        |v| v["contacts"][3]["joints"] = json!([0.1, 0.0, 0.0]),
        &["contacts[3].joints", "3 values", "4 joints"],
    );
    case(
        d,
        "negative-length.json",
        |v| v["contacts"][2]["rod_length_m"] = json!(-4.0),
        &["contacts[2].rod_length_m", "positive"],
    );
    case(
        d,
        "missing-angle.json",
        |v| {
            v["contacts"][2].as_object_mut().unwrap().remove("rod_angle_rad");
        },
        &["contacts[2].rod_angle_rad", "required for the rod cup"],
    );
    case(
        d,
        "slide-angle.json",
        |v| v["contacts"][1]["rod_angle_rad"] = json!(0.1),
        &["contacts[1].rod_angle_rad", "only read for the rod cup"],
    );
    case(
        d,
        "both.json",
        |v| v["contacts"][0]["tip_m"] = json!([1.0, 0.0, 1.0]),
        &["contacts[0].joints", "exactly one of joints and tip_m"],
    );
}

#[test]
fn unknown_robots_links_and_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    case(
        d,
        "unknown-robot.json",
        |v| v["contacts"][3]["robot"] = json!("scara2"),
        &["contacts[3].robot", "unknown robot 'scara2'"],
    );
    case(
        d,
        "unknown-reference.json",
        |v| v["reference"] = json!("arm7"),
        &["reference", "'arm7' is not one of the robots"],
    );
    case(
        d,
        "unknown-link.json",
        |v| v["robots"]["scara"]["tip_link"] = json!("needle"),
        &["robots.scara.urdf", "tip link 'needle' is not a link"],
    );
    case(
        d,
        "missing-urdf.json",
        |v| v["robots"]["scara"]["urdf"] = json!("no/such/robot.urdf"),
        &["robots.scara.urdf", "no/such/robot.urdf", "No such file"],
    );
    case(
        d,
        "bad-truth.json",
        |v| v["truth"] = json!({"scara_from_arm6": {"xyz_m": [0, 0, 0], "rpy_rad": [0, 0, 0]}}),
        &["truth.scara_from_arm6", "arm6_from_<robot>"],
    );
}

#[test]
fn too_few_and_collinear_contacts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    case(
        d,
        "too-few.json",
        |v| {
            v["contacts"].as_array_mut().unwrap().remove(3);
        },
        &["contacts", "robot 'scara' has 1 contact(s); at least 2 are needed"],
    );
    // Both SCARA contacts at one stand point: nothing is observable.
    case(
        d,
        "coincident.json",
        |v| v["contacts"][3] = v["contacts"][2].clone(),
        &["robot 'scara'", "contacts 2, 3 touch the same stand point"],
    );
    // Stand points on a vertical line (a rod cup with a rise straight above the slide cup).
    let mut value = valid();
    value["stand"]["rod_cup_rise_m"] = json!(0.2);
    value["contacts"][0]["rod_length_m"] = json!(1e-9);
    let line = solve_error(d, "vertical.json", &serde_json::to_string(&value).unwrap(), "rigid");
    assert!(
        line.contains("robot 'arm6'") && line.contains("too close together across the vertical"),
        "{line}"
    );
}

#[test]
fn paper_method_refuses_what_it_cannot_solve() {
    let dir = tempfile::tempdir().unwrap();
    let mut value = valid();
    value["stand"]["rod_pivot_m"] = json!([0.0, 0.05, 0.0]);
    let line = solve_error(
        dir.path(),
        "offsets.json",
        &serde_json::to_string(&value).unwrap(),
        "paper",
    );
    assert!(
        line.contains("method 'paper'") && line.contains("idealised stand"),
        "{line}"
    );
}
