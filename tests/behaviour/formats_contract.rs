//! The examples of docs/formats.md (the contract) are accepted as written: the
//! readings example parses with the strict schema, and a solution file
//! carries every field of the solution example with the same types; so do
//! the sweep, plan and fk reports of the commands their examples name.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use basecal::readings::parse_readings;
use serde_json::Value;
use std::path::Path;

const READINGS_EXAMPLE: &str = r#"{
  "format": "basecal/readings@1",
  "reference": "arm6",
  "robots": {
    "arm6":  { "urdf": "assets/robots/paper-6r/robot.urdf", "tip_link": "needle_tip" },
    "scara": { "urdf": "assets/robots/paper-scara/robot.urdf", "tip_link": "needle_tip" }
  },
  "stand": { "slide_cup_m": [0, 0, 0], "rod_pivot_m": [0, 0, 0], "rod_cup_rise_m": 0.0 },
  "sigma": { "joint_rad": 1e-5, "joint_m": 1e-6, "tip_m": 5e-5,
             "slide_m": 5e-5, "rod_angle_rad": 2e-5, "rod_length_m": 1e-5, "seat_m": 2e-5 },
  "contacts": [
    { "robot": "arm6", "cup": "rod", "slide_m": 0.0, "rod_angle_rad": 0.0,
      "rod_length_m": 1.7046, "joints": [0.6283, -1.5708, 0, 0, 1.5708, 0] },
    { "robot": "arm6", "cup": "slide", "slide_m": 0.0,
      "joints": [-0.6283, -1.5708, 0, 0, 1.5708, 0] },
    { "robot": "scara", "cup": "rod", "slide_m": -2.6206, "rod_angle_rad": -0.6826,
      "rod_length_m": 4.0, "tip_m": [0.6307, 0.3037, 0.3] }
  ],
  "truth": { "arm6_from_scara": { "xyz_m": [4, -1, 1], "rpy_rad": [0, 0, 1.5707963] } },
  "meta": { "scene": "paper-exp1", "seed": 1 }
}"#;

const SOLUTION_EXAMPLE: &str = r#"{
  "format": "basecal/solution@1",
  "method": "ml",
  "transforms": [
    { "reference": "arm6", "robot": "scara", "dof": 6,
      "pose": { "xyz_m": [4.0, -1.0, 1.0], "rpy_rad": [0.0, 0.0, 1.5708],
                "quat_xyzw": [0, 0, 0.7071, 0.7071],
                "matrix": [[0,-1,0,4],[1,0,0,-1],[0,0,1,1],[0,0,0,1]] },
      "std": { "xyz_m": [1e-4, 1e-4, 1e-4], "rpy_rad": [1e-5, 1e-5, 1e-5] },
      "error": { "tran_m": 1.4e-4, "rot_rad": 1.0e-4, "rot_geodesic_rad": 1.0e-4 } }
  ],
  "residual_rms_m": 3e-5,
  "chi2_per_dof": 1.02,
  "notes": ["levelled stand assumed for scara: 2 contacts"]
}"#;

#[test]
fn readings_example_parses() {
    let file = parse_readings(READINGS_EXAMPLE, Path::new("docs/formats.md")).unwrap();
    assert_eq!(file.contacts.len(), 3);
    assert_eq!(file.contacts[2].tip_m, Some([0.6307, 0.3037, 0.3]));
    assert_eq!(file.sigma.seat_m, Some(2e-5));
}

fn same_shape(example: &Value, ours: &Value, at: &str) {
    match (example, ours) {
        (Value::Object(e), Value::Object(o)) => {
            for (key, value) in e {
                let inner = o.get(key).unwrap_or_else(|| panic!("{at}.{key} missing"));
                same_shape(value, inner, &format!("{at}.{key}"));
            }
        }
        (Value::Array(e), Value::Array(o)) => {
            assert!(!o.is_empty() || e.is_empty(), "{at}: empty");
            if let (Some(first), Some(ours_first)) = (e.first(), o.first()) {
                same_shape(first, ours_first, &format!("{at}[0]"));
            }
        }
        (Value::Number(_), Value::Number(_))
        | (Value::String(_), Value::String(_))
        | (Value::Bool(_), Value::Bool(_))
        | (Value::Null, Value::Null) => {}
        _ => panic!("{at}: {example} vs {ours}"),
    }
}

#[test]
fn solution_output_has_the_example_fields() {
    // A tilted 6-DOF case so that every field of the example is present.
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args(["solve", "scenes/readings/paper-exp1-lambda0.1.json", "--json"])
        .current_dir(crate::common::repo())
        .output()
        .unwrap();
    assert!(output.status.success());
    let ours: Value = serde_json::from_slice(&output.stdout).unwrap();
    let example: Value = serde_json::from_str(SOLUTION_EXAMPLE).unwrap();
    same_shape(&example, &ours, "solution");
}

/// The ```json block that follows the heading naming `tag` in docs/formats.md.
fn formats_md_example(tag: &str) -> Value {
    let text = std::fs::read_to_string(crate::common::repo().join("docs/formats.md")).unwrap();
    let heading = text
        .lines()
        .position(|l| l.starts_with('#') && l.contains(&format!("\"format\": \"{tag}\"")))
        .unwrap_or_else(|| panic!("no heading for {tag} in docs/formats.md"));
    let block: Vec<&str> = text
        .lines()
        .skip(heading)
        .skip_while(|l| *l != "```json")
        .skip(1)
        .take_while(|l| *l != "```")
        .collect();
    serde_json::from_str(&block.join("\n")).unwrap_or_else(|e| panic!("{tag} example: {e}"))
}

#[test]
fn sweep_plan_and_fk_reports_have_the_example_fields() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("lambda.csv").display().to_string();
    let sweep = crate::common::basecal_json(&[
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "200",
        "--vary",
        "sensors.joint.lambda=0.1,0.5",
        "--method",
        "ml",
        "--out",
        &csv,
        "--format",
        "json",
    ]);
    same_shape(&formats_md_example("basecal/sweep@1"), &sweep, "sweep");
    let plan_toml = dir.path().join("plan.toml").display().to_string();
    let plan = crate::common::basecal_json(&[
        "plan",
        "scenes/ur5e-scara-6m-kincal.toml",
        "--contacts",
        "8,6",
        "--calibrate",
        "offsets",
        "--out",
        &plan_toml,
        "--format",
        "json",
    ]);
    same_shape(&formats_md_example("basecal/plan@1"), &plan, "plan");
    let fk = crate::common::basecal_json(&[
        "fk",
        "assets/robots/paper-6r/robot.urdf",
        "--tip",
        "needle_tip",
        "--format",
        "json",
        "0.3",
        "-1.2",
        "0.5",
        "0",
        "1.1",
        "-0.4",
    ]);
    let example = formats_md_example("basecal/fk@1");
    same_shape(&example, &fk, "fk");
    assert_eq!(example["joints"][1], fk["joints"][1]);
}
