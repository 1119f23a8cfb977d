//! The command line: `solve` in every output format and `fk`, run as a user
//! runs them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use serde_json::Value;

fn stdout_of(args: &[&str]) -> String {
    let output = basecal(args);
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).unwrap()
}

#[test]
fn solve_prints_a_table_with_errors_against_truth() {
    let text = stdout_of(&["solve", "scenes/readings/paper-exp1-lambda0.1.json"]);
    assert!(text.starts_with("method ml"), "{text}");
    assert!(text.contains("arm6_from_scara  (4 DOF)"), "{text}");
    assert!(text.contains("yaw rad") && text.contains("assumed"), "{text}");
    assert!(text.contains("error vs truth: e_tran"), "{text}");
    assert!(text.contains("note: levelled stand assumed for scara"), "{text}");
}

#[test]
fn solve_json_is_a_solution_file() {
    for method in ["paper", "rigid", "ml"] {
        let text = stdout_of(&["solve", "scenes/readings/paper-exp2.json", "--method", method, "--json"]);
        let value: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(value["format"], "basecal/solution@1");
        assert_eq!(value["method"], method);
        let t = &value["transforms"][0];
        assert_eq!(t["reference"], "arm6");
        assert_eq!(t["robot"], "scara");
        assert_eq!(t["dof"], 4);
        let xyz: Vec<f64> = serde_json::from_value(t["pose"]["xyz_m"].clone()).unwrap();
        assert!((xyz[0] - 6.0).abs() < 1e-9 && (xyz[1] + 4.0).abs() < 1e-9 && (xyz[2] - 1.0).abs() < 1e-9);
        let matrix: Vec<Vec<f64>> = serde_json::from_value(t["pose"]["matrix"].clone()).unwrap();
        assert!(
            (matrix[0][1] + 1.0).abs() < 1e-9 && (matrix[1][0] - 1.0).abs() < 1e-9 && matrix[3] == [0.0, 0.0, 0.0, 1.0]
        );
        assert!(t["pose"]["quat_xyzw"].as_array().unwrap().len() == 4);
        assert!(t["error"]["tran_m"].as_f64().unwrap() < 1e-9);
        assert!(t["error"]["rot_geodesic_rad"].is_f64());
        assert_eq!(t["std"].is_object(), method == "ml");
        assert!(
            value["chi2_per_dof"].is_f64(),
            "every method reports its χ² against the stated σ"
        );
        assert!(value["notes"].is_array());
        assert!(!text.contains("NaN") && !text.contains("null"), "{text}");
    }
}

#[test]
fn solve_writes_urdf_and_ros2_snippets() {
    let urdf = stdout_of(&["solve", "scenes/readings/paper-exp1.json", "--format", "urdf"]);
    assert!(urdf.contains("<joint name=\"arm6_to_scara\" type=\"fixed\">"), "{urdf}");
    assert!(urdf.contains("<parent link=\"arm6_base_link\"/>") && urdf.contains("<child link=\"scara_base_link\"/>"));
    assert!(urdf.contains("xyz=\"4.000000000 -1.000000000 1.000000000\""), "{urdf}");
    assert!(urdf.contains("rpy=\"0.000000000 0.000000000 1.570796327\""), "{urdf}");
    let ros2 = stdout_of(&["solve", "scenes/readings/paper-exp1.json", "--format", "ros2"]);
    assert!(
        ros2.starts_with("ros2 run tf2_ros static_transform_publisher --x 4.000000000 --y -1.000000000"),
        "{ros2}"
    );
    assert!(
        ros2.contains("--frame-id arm6_base_link --child-frame-id scara_base_link"),
        "{ros2}"
    );
}

#[test]
fn json_and_format_conflict() {
    let output = basecal(&["solve", "scenes/readings/paper-exp1.json", "--json", "--format", "urdf"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("cannot be used with"));
}

#[test]
fn fk_prints_the_tip_pose() {
    let text = stdout_of(&[
        "fk",
        "assets/robots/paper-6r/robot.urdf",
        "--tip",
        "needle_tip",
        "0.6283",
        "-1.5707963",
        "0",
        "0",
        "1.5707963",
        "0",
    ]);
    assert!(
        text.contains("xyz_m       1.173090     0.852267     1.300000"),
        "{text}"
    );
    assert!(text.contains("rpy_rad     3.141593"), "{text}");
    assert!(text.contains("matrix"));
    let output = basecal(&["fk", "assets/robots/paper-6r/robot.urdf", "--tip", "needle_tip", "0.1"]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("robot.urdf: chain to 'needle_tip' has 6 joints, got 1 values"),
        "{stderr}"
    );
}

#[test]
fn run_takes_set_like_sweep() {
    let output = basecal(&[
        "run",
        "scenes/paper-exp1.toml",
        "--method",
        "ml",
        "--set",
        "robots.*.press.mode=\"position\"",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.starts_with("episode paper-exp1"), "{text}");
    let output = basecal(&["run", "scenes/paper-exp1.toml", "--set", "stand.cup.friction=-1"]);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("stand.cup.friction: -1 is outside [0, 2] (after --set stand.cup.friction=-1)"),
        "{stderr}"
    );
}

/// Every command's `--help` ends with examples, and each example names a
/// file that exists in the repository (so the examples stay runnable).
#[test]
fn every_command_help_has_runnable_examples() {
    for command in ["solve", "run", "sweep", "merge", "budget", "design", "plan", "fk"] {
        let output = basecal(&[command, "--help"]);
        assert!(output.status.success());
        let help = String::from_utf8(output.stdout).unwrap();
        let examples: Vec<&str> = help
            .lines()
            .skip_while(|l| !l.starts_with("Example"))
            .skip(1)
            .filter(|l| l.trim_start().starts_with("basecal "))
            .collect();
        assert!(!examples.is_empty(), "{command}: no examples in\n{help}");
        for example in examples {
            for word in example.split_whitespace() {
                if (word.starts_with("scenes/") || word.starts_with("assets/")) && !word.contains('*') {
                    assert!(repo().join(word).exists(), "{command}: example names a missing {word}");
                }
            }
        }
    }
}

/// `run --out` is `run --readings` (the output flag `sweep` and `merge` use).
#[test]
fn run_takes_out_like_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    let output = basecal(&[
        "run",
        "scenes/paper-exp1.toml",
        "--method",
        "ml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(out.exists());
}

/// `run --format json` (basecal/run@1): the episode's contacts and every
/// method's basecal/solution@1, with the errors against the truth.
#[test]
fn run_json_has_the_episode_and_every_solution() {
    let output = basecal(&["run", "scenes/paper-exp1.toml", "--format", "json"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let run: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(run["format"], "basecal/run@1");
    assert_eq!(run["scene"], "paper-exp1");
    let contacts = run["contacts"].as_array().unwrap();
    assert_eq!(contacts.len(), 4);
    assert!(contacts.iter().all(|c| c["seating_m"].as_f64().unwrap() < 1e-4));
    // The shipped cup centres the ball: no note.
    assert_eq!(run["notes"], serde_json::json!([]));
    let solutions = run["solutions"].as_array().unwrap();
    assert_eq!(solutions.len(), 3);
    let ml = solutions.iter().find(|s| s["method"] == "ml").unwrap();
    assert_eq!(ml["solution"]["format"], "basecal/solution@1");
}

/// The `--format` values a command's `-h` lists.
fn format_values(command: &str) -> Vec<String> {
    let help = stdout_of(&[command, "-h"]);
    let after = help
        .split_once("--format <FORMAT>")
        .unwrap_or_else(|| panic!("{command} has no --format:\n{help}"))
        .1;
    let list = after.split_once("[possible values: ").unwrap().1;
    list[..list.find(']').unwrap()]
        .split(", ")
        .map(str::to_string)
        .collect()
}

/// Every command that prints a result takes `--format text|json` (issue
/// 13): each value its `-h` lists runs, `json` prints one JSON document
/// tagged with the command's format, and a value not listed is a usage
/// error (exit 2) naming the possible values. A new command or format
/// value fails here until it is added (`solve`'s `urdf`, `ros2` and
/// `ur-calibration` are checked in this file and in
/// `kinematic_calibration.rs`).
#[test]
fn every_command_that_prints_a_result_takes_format_text_or_json() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("shard.csv").display().to_string();
    stdout_of(&[
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "4",
        "--out",
        &csv,
    ]);
    let urdf = "assets/robots/ur5e/robot.urdf";
    let imported = dir.path().join("imported.json").display().to_string();
    // (command, arguments before --format, after it, the JSON's format tag)
    let commands: Vec<(&str, Vec<&str>, Vec<&str>, &str)> = vec![
        (
            "solve",
            vec!["scenes/readings/paper-exp1.json"],
            vec![],
            "basecal/solution@1",
        ),
        (
            "run",
            vec!["scenes/paper-exp1.toml", "--method", "ml"],
            vec![],
            "basecal/run@1",
        ),
        (
            "sweep",
            vec!["scenes/paper-exp1.toml", "--fast", "--trials", "4"],
            vec![],
            "basecal/sweep@1",
        ),
        ("merge", vec![&csv], vec![], "basecal/sweep@1"),
        ("budget", vec!["scenes/paper-exp1.toml"], vec![], "basecal/budget@1"),
        ("design", vec!["scenes/paper-exp1.toml"], vec![], "basecal/design@1"),
        (
            "plan",
            vec!["scenes/ur5e-scara-6m.toml", "--contacts", "3"],
            vec![],
            "basecal/plan@1",
        ),
        (
            "import",
            vec![
                "tests/behaviour/fixtures/bags/paper-exp1-rosbags",
                "--scene",
                "scenes/paper-exp1.toml",
                "--out",
                &imported,
                "--force",
            ],
            vec![],
            "basecal/import@1",
        ),
        (
            "fk",
            vec![urdf, "--tip", "needle_tip"],
            vec!["0", "-1.57", "1.57", "0", "1.57", "0"],
            "basecal/fk@1",
        ),
    ];
    // Every subcommand is in the list.
    let help = stdout_of(&["--help"]);
    let listed: Vec<&str> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .collect();
    assert_eq!(listed, commands.iter().map(|c| c.0).collect::<Vec<_>>(), "{help}");
    for (command, before, after, tag) in &commands {
        let args = |format: &'static str| {
            let mut args = vec![*command];
            args.extend(before.iter().copied());
            args.extend(["--format", format]);
            args.extend(after.iter().copied());
            args
        };
        let values = format_values(command);
        let mut expected = vec!["text", "json"];
        if *command == "solve" {
            expected = vec!["text", "json", "urdf", "ros2", "ur-calibration"];
        }
        assert_eq!(values, expected, "{command}");
        for format in ["text", "json"] {
            let output = basecal(&args(format));
            assert!(
                output.status.success(),
                "{command} --format {format}: {}",
                String::from_utf8_lossy(&output.stderr)
            );
            let stdout = String::from_utf8(output.stdout).unwrap();
            let parsed = serde_json::from_str::<Value>(&stdout);
            if format == "json" {
                let value = parsed.unwrap_or_else(|e| panic!("{command} --format json: {e}\n{stdout}"));
                assert_eq!(value["format"], *tag, "{command}");
            } else {
                assert!(parsed.is_err(), "{command} --format text printed JSON");
                assert!(!stdout.trim().is_empty(), "{command} --format text printed nothing");
            }
        }
        let output = basecal(&args("xml"));
        assert_eq!(output.status.code(), Some(2), "{command} --format xml");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.starts_with("error: invalid value 'xml' for '--format <FORMAT>'")
                && stderr.contains("[possible values: "),
            "{command}: {stderr}"
        );
    }
}

/// `solve --format json` is `solve --json`: the same basecal/solution@1 document.
#[test]
fn solve_format_json_is_solve_json() {
    let file = "scenes/readings/paper-exp1-lambda0.1.json";
    let json: Value = serde_json::from_str(&stdout_of(&["solve", file, "--json"])).unwrap();
    let format: Value = serde_json::from_str(&stdout_of(&["solve", file, "--format", "json"])).unwrap();
    assert_eq!(json, format);
    assert_eq!(format["format"], "basecal/solution@1");
}

/// A usage error is one line (the problem, what it names and the usage)
/// and clap's hint, exit 2; `--help` still prints the help, exit 0.
#[test]
fn a_usage_error_is_one_line_and_the_hint() {
    let output = basecal(&["run"]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    assert!(
        lines[0].starts_with("error: the following required arguments were not provided: <SCENE> (Usage: basecal run"),
        "{stderr}"
    );
    assert_eq!(lines[1], "For more information, try '--help'.");
    let help = basecal(&["run", "--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&help.stdout).contains("Usage: basecal run"));
}

/// A press whose lateral spring friction can hold against leaves balls off
/// their seat points, and the run says which and why, per robot:
/// `ur5e-scara-6m` at 20 000 N/m (its balls rest 15-135 µm off; at the
/// shipped 2000 N/m within 0.05 µm, and no note).
#[test]
fn run_names_the_balls_friction_holds_off_their_seat_points() {
    let run = basecal_json(&[
        "run",
        "scenes/ur5e-scara-6m.toml",
        "--method",
        "rigid",
        "--format",
        "json",
        "--set",
        "robots.*.press.lateral_stiffness_n_per_m=20000",
    ]);
    let held: Vec<usize> = run["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["seating_m"].as_f64().unwrap() > basecal::twin::HELD_OFF_SEAT_M)
        .map(|c| c["index"].as_u64().unwrap() as usize)
        .collect();
    assert_eq!(
        held,
        (0..6).collect::<Vec<_>>(),
        "the balls held off their seats at 20 000 N/m"
    );
    let notes = run_notes(&run);
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(
        notes[0].starts_with("ur5e, contacts 0-2: their balls rest "),
        "{}",
        notes[0]
    );
    assert!(
        notes[1].starts_with("scara, contacts 3-5: their balls rest "),
        "{}",
        notes[1]
    );
    for note in &notes {
        assert!(note.contains("N across the cup axis against 20.0 N along it"), "{note}");
        assert!(note.contains(".press.lateral_stiffness_n_per_m)"), "{note}");
    }

    // The position press holds a ball off its seat with the servos: the
    // note says so, and names the force mode.
    let run = basecal_json(&[
        "run",
        "scenes/paper-exp1.toml",
        "--method",
        "rigid",
        "--format",
        "json",
        "--set",
        "robots.*.press.mode=\"position\"",
    ]);
    let notes = run_notes(&run);
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(notes[0].starts_with("arm6, contacts 0-1: "), "{}", notes[0]);
    assert!(notes[0].contains("robots.arm6.press.mode = \"force\""), "{}", notes[0]);
}

/// A `basecal/run@1` document's notes.
fn run_notes(run: &serde_json::Value) -> Vec<String> {
    run["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_string())
        .collect()
}
