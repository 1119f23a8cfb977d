//! Scene files are strict: unknown keys, wrong types, impossible values and
//! bad references are one-line errors naming the file, the line or key, and
//! the problem; `basecal run` exits non-zero without a panic. A good run
//! writes a readings file that `basecal solve` accepts, and never overwrites
//! one without `--force`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use crate::common::*;

/// The shipped paper-exp1 scene with absolute URDF paths, edited by `edit`.
fn scene_text(edit: impl FnOnce(String) -> String) -> String {
    let text = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).unwrap();
    let text = text.replace("\"../assets/", &format!("\"{}/assets/", repo().display()));
    edit(text)
}

fn run_error(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let output = basecal(&["run", path.to_str().unwrap()]);
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert_eq!(output.status.code(), Some(1), "{name}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{name}: one line: {stderr}");
    assert!(
        stderr.contains(name) && !stderr.contains("panicked"),
        "{name}: {stderr}"
    );
    stderr
}

/// An edit of a scene's text.
type Edit = Box<dyn FnOnce(String) -> String>;

#[test]
fn bad_scenes_are_located_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(&str, Edit, Vec<&str>)> = vec![
        (
            "unknown-key.toml",
            Box::new(|t| t.replace("dt_s = 0.001", "dt_s = 0.001\nsubsteps = 2")),
            vec!["line 12", "simulation.substeps", "unknown field `substeps`"],
        ),
        (
            "unknown-top.toml",
            Box::new(|t| t.replace("seed = 1", "seed = 1\ncolour = \"red\"")),
            vec!["line 7", "unknown field `colour`"],
        ),
        (
            "wrong-type.toml",
            Box::new(|t| t.replace("seed = 1", "seed = \"one\"")),
            vec!["line 6", "seed", "invalid type: string"],
        ),
        (
            "missing.toml",
            Box::new(|t| t.replace("reference = \"arm6\"\n", "")),
            vec!["missing field `reference`"],
        ),
        (
            "both-rpy.toml",
            Box::new(|t| {
                t.replace(
                    "rpy_deg = [0.0, 0.0, 90.0] }\nhome",
                    "rpy_deg = [0.0, 0.0, 90.0], rpy_rad = [0.0, 0.0, 1.5707963] }\nhome",
                )
            }),
            vec!["robots[1].world_from_base", "not both"],
        ),
        (
            "rail.toml",
            Box::new(|t| {
                t.replace(
                    "slide_m = -2.6208\nrod_angle_rad = -0.7897",
                    "slide_m = -3.6208\nrod_angle_rad = -0.7897",
                )
            }),
            vec!["contacts[2].slide_m", "outside the rail travel [-3, 1]"],
        ),
        (
            "rod.toml",
            Box::new(|t| t.replace("rod_length_m = 4.408408843950389", "rod_length_m = 5.408408843950389")),
            vec!["contacts[2].rod_length_m", "outside the rod length range"],
        ),
        (
            "urdf.toml",
            Box::new(|t| t.replace("paper-scara/robot.urdf", "paper-scara/missing.urdf")),
            vec!["robots[1].urdf", "missing.urdf", "No such file"],
        ),
        (
            "robot.toml",
            Box::new(|t| t.replacen("robot = \"scara\"", "robot = \"scara2\"", 1)),
            vec!["contacts[2].robot", "unknown robot 'scara2'"],
        ),
        (
            "dt.toml",
            Box::new(|t| t.replace("dt_s = 0.001", "dt_s = 0.05")),
            vec!["simulation.dt_s", "is outside [1e-5, 0.01] s"],
        ),
        (
            "free-dt.toml",
            Box::new(|t| t.replace("dt_s = 0.001", "dt_s = 0.001\nfree_motion_dt_s = 0.0005")),
            vec![
                "simulation.free_motion_dt_s",
                "0.0005 is outside [0.001, 0.01] s (at least dt_s)",
            ],
        ),
        (
            "static-friction.toml",
            Box::new(|t| t.replace("friction = 0.15 }", "friction = 0.15, static_friction = 0.1 }")),
            vec![
                "stand.cup.static_friction",
                "0.1 is below stand.cup.friction 0.15 (the friction while the ball slides): static friction is at \
                 least the kinetic one",
            ],
        ),
        (
            "stick-speed.toml",
            Box::new(|t| t.replace("friction = 0.15 }", "friction = 0.15, stick_speed_m_per_s = 0.0 }")),
            vec!["stand.cup.stick_speed_m_per_s", "0 is outside (0, 0.01] m/s"],
        ),
        (
            "static-friction-nan.toml",
            Box::new(|t| t.replace("friction = 0.15 }", "friction = 0.15, static_friction = nan }")),
            vec!["stand.cup.static_friction", "NaN is outside [0, 2]"],
        ),
        (
            "free-substeps.toml",
            Box::new(|t| t.replace("dt_s = 0.001", "dt_s = 0.001\nfree_motion_substeps = 0")),
            vec!["simulation.free_motion_substeps", "0 is outside [1, 64]"],
        ),
        (
            "tilt.toml",
            Box::new(|t| t.replacen("slide_m = ", "needle_tilt_deg = [45.0, 0.0]\nslide_m = ", 1)),
            vec!["contacts[0].needle_tilt_deg (about x)", "45 is outside [-30, 30]°"],
        ),
        (
            "scara-tilt.toml",
            Box::new(|t| {
                t.replacen(
                    "robot = \"scara\"",
                    "robot = \"scara\"\nneedle_tilt_deg = [10.0, 0.0]",
                    1,
                )
            }),
            vec![
                "contacts[2].needle_tilt_deg",
                "robot 'scara' has 4 axes and holds its needle vertical: a needle tilt needs 6 or more",
            ],
        ),
        (
            "rotational-damping.toml",
            Box::new(|t| {
                t.replacen(
                    "lateral_stiffness_n_per_m = 2000.0 }",
                    "lateral_stiffness_n_per_m = 2000.0, rotational_damping_nm_s_per_rad = -1.0 }",
                    1,
                )
            }),
            vec![
                "robots[0].press.rotational_damping_nm_s_per_rad",
                "-1 is outside [0, 10000] N·m·s/rad",
            ],
        ),
        (
            "no-force.toml",
            Box::new(|t| t.replace("dt_s = 0.001", "dt_s = 0.001\npress_force_n = 0.0")),
            vec!["simulation.press_force_n", "presses in force mode, which needs a force"],
        ),
        (
            "cup.toml",
            Box::new(|t| t.replace("half_angle_deg = 45.0", "half_angle_deg = 89.0")),
            vec!["stand.cup.half_angle_deg", "between 5 and 85"],
        ),
        (
            "home.toml",
            Box::new(|t| t.replace("home_joints = [0.0, 0.0, -0.05, 0.0]", "home_joints = [0.0, 0.0]")),
            vec!["robots[1].home_joints", "2 values, but the chain has 4 joints"],
        ),
        (
            "syntax.toml",
            Box::new(|t| t.replace("seed = 1", "seed = = 1")),
            vec!["line 6"],
        ),
    ];
    for (name, edit, expected) in cases {
        let line = run_error(d, name, &scene_text(edit));
        for part in expected {
            assert!(line.contains(part), "{name}: expected {part:?} in: {line}");
        }
    }
}

#[test]
fn run_writes_readings_that_solve_and_never_overwrites() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("episode.json");
    let out_str = out.to_str().unwrap();
    let output = basecal(&["run", "scenes/paper-exp1.toml", "--readings", out_str, "--method", "ml"]);
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(
        stdout.starts_with("episode paper-exp1 (seed 1): 4 contacts"),
        "{stdout}"
    );
    assert!(
        stdout.contains("seating µm") && stdout.contains("method ml") && stdout.contains("error vs truth"),
        "{stdout}"
    );
    let written = std::fs::read_to_string(&out).unwrap();
    assert!(written.contains("\"seating_error_m\"") && written.contains("basecal twin (rapier physics)"));

    // The written file is a readings file like any other (URDF paths relative to it).
    let solved = basecal(&["solve", out_str, "--json"]);
    assert!(solved.status.success(), "{}", String::from_utf8_lossy(&solved.stderr));

    let again = basecal(&["run", "scenes/paper-exp1.toml", "--readings", out_str]);
    assert_eq!(again.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert!(
        stderr.contains("episode.json") && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&out).unwrap(), written, "the file is untouched");

    let forced = basecal(&[
        "run",
        "scenes/paper-exp1.toml",
        "--readings",
        out_str,
        "--force",
        "--seed",
        "2",
    ]);
    assert!(forced.status.success());
    assert_ne!(std::fs::read_to_string(&out).unwrap(), written, "--force replaced it");
}

/// A cup whose friction is at least cot(half angle) cannot slide an axially
/// pressed ball down its wall: the scene says so (`run` prints it), naming
/// the keys and the bound; any other cup says nothing.
#[test]
fn a_cup_that_cannot_centre_the_ball_is_named() {
    use basecal::scene::PlanRanges;
    use basecal::study::overrides::{Override, load_scene_with};
    let notes = |texts: &[&str]| {
        let overrides: Vec<Override> = texts.iter().map(|t| Override::parse(t).unwrap()).collect();
        load_scene_with(
            std::path::Path::new("scenes/paper-exp1.toml"),
            &overrides,
            PlanRanges::Check,
        )
        .unwrap()
        .cup_notes()
    };
    assert!(notes(&[]).is_empty());
    assert!(notes(&["stand.cup.friction=0.99"]).is_empty());
    let at_45 = notes(&["stand.cup.friction=1"]);
    assert_eq!(at_45.len(), 1);
    assert!(
        at_45[0].starts_with("stand.cup.friction 1 is at least cot(stand.cup.half_angle_deg 45) = 1.000"),
        "{}",
        at_45[0]
    );
    // cot 65° = 0.466: μ 0.5 holds the ball where it lands, 0.45 does not.
    assert_eq!(
        notes(&["stand.cup.half_angle_deg=65", "stand.cup.friction=0.5"]).len(),
        1
    );
    assert!(notes(&["stand.cup.half_angle_deg=65", "stand.cup.friction=0.45"]).is_empty());
    // A ball that slows sticks: the static friction is the one that holds.
    let sticking = notes(&["stand.cup.friction=0.9", "stand.cup.static_friction=1.05"]);
    assert_eq!(sticking.len(), 1);
    assert!(
        sticking[0].starts_with("stand.cup.static_friction 1.05 is at least cot(stand.cup.half_angle_deg 45)"),
        "{}",
        sticking[0]
    );
}
