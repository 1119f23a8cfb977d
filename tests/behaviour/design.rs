//! `basecal design`: the shipped stands pass; each kind of flaw (including a
//! stand move that sweeps the rod through an arm, rehearsed in physics) fails
//! its own check with the numbers, and the command exits non-zero.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;

fn design(scene: &str, sets: &[&str]) -> (bool, String, String) {
    let mut args = vec!["design", scene];
    for set in sets {
        args.extend(["--set", set]);
    }
    let output = basecal(&args);
    (
        output.status.success(),
        String::from_utf8(output.stdout).unwrap(),
        String::from_utf8(output.stderr).unwrap(),
    )
}

#[test]
fn shipped_scenes_pass() {
    for scene in [
        "scenes/paper-exp1.toml",
        "scenes/paper-exp2.toml",
        "scenes/ur5e-scara-6m.toml",
        "scenes/ur5e-scara-6m-kincal.toml",
    ] {
        let (ok, text, stderr) = design(scene, &[]);
        assert!(ok, "{scene}: {text}{stderr}");
        assert!(text.contains("DESIGN OK"), "{text}");
        assert!(!text.contains("FAIL"), "{text}");
        assert!(
            text.contains("PASS  stand moves: no arm link overlaps the stand while it moves between the contacts"),
            "{text}"
        );
        assert!(
            text.contains("press: the cup centres the ball: the lateral spring pulls"),
            "{text}"
        );
    }
}

#[test]
fn each_flaw_fails_its_check() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["contacts[1].rod_length_m=0.9"],
            "FAIL  contacts[1] ur5e rod cup: stand ranges: rod length 0.9 m outside [0.2, 0.8]",
        ),
        (
            &["contacts[3].slide_m=4.2"],
            "FAIL  contacts[3] scara rod cup: reach: IK: inverse kinematics",
        ),
        (
            &["design.min_singular_value_m=0.2"],
            "FAIL  contacts[0] ur5e slide cup: singularity: smallest singular value of the tip position Jacobian 0.1775",
        ),
        (
            &["design.min_joint_margin=0.06"],
            "FAIL  contacts[3] scara rod cup: reach: IK reaches the seat and the approach point; smallest joint margin 0.0562",
        ),
        (
            &["robots.scara.world_from_base.xyz_m=[0.3, -0.1, 0.0]"],
            "FAIL  contacts[0] ur5e slide cup: collisions: at the approach pose robot 'scara' link 'base_link' overlaps",
        ),
        (
            // The rod swung from -100° to 160° at the UR5e's end of the rail:
            // it passes through the arm's base while the stand moves.
            &[
                "contacts[1].slide_m=0.05",
                "contacts[1].rod_angle_rad=-1.745",
                "contacts[1].rod_length_m=0.79",
                "contacts[2].slide_m=0.05",
                "contacts[2].rod_angle_rad=2.79",
                "contacts[2].rod_length_m=0.21",
            ],
            "FAIL  contacts[2] stand move: robot 'ur5e' link 'base_link' collides with the stand (rod (inner tube)) during stand move",
        ),
        (
            // The same poses are near a singularity of the UR5e's full Jacobian
            // (the force mode's 6-D law would drift there).
            &[
                "contacts[1].slide_m=0.05",
                "contacts[1].rod_angle_rad=-1.745",
                "contacts[1].rod_length_m=0.79",
            ],
            "FAIL  contacts[1] ur5e rod cup: singularity: smallest singular value of the tip position Jacobian 0.2445 m/rad \
             and of the full Jacobian (orientation rows in rad/rad, a 1 m lever) 0.0388 < design.min_singular_value_m 0.05",
        ),
        (
            &["design.target_e_tran_m=0.001"],
            "FAIL  accuracy e_tran of scara in ur5e's frame: predicted RMS 2.3560 mm",
        ),
        (
            // 20 N across the axis at the seat against the 18.10 N from
            // which friction holds a ball on a 45° wall at μ 0.05 and 20 N.
            &["robots.scara.press.lateral_stiffness_n_per_m=20000"],
            "FAIL  scara press: the cup centres the ball: the lateral spring pulls 20.00 N across the cup axis at \
             the seat point (lateral_stiffness_n_per_m 20000 × teaching_error_m 0.001) ≥ 18.10 N, where friction \
             holds a ball on the cone's wall (press 20 N, half angle 45°, friction 0.05); at this teaching error \
             it centres up to 18095 N/m of lateral stiffness, and from a press of 22.11 N",
        ),
        (
            // Read at 1.5 N, the spring let go at the held tip pulls the
            // ball back with 1.90 N, and friction holds it from 1.36 N.
            &[
                "robots.ur5e.press.lateral_stiffness_n_per_m=20000",
                "robots.ur5e.press.read_force_n=1.5",
            ],
            "the reading procedure moves the spring's reference to the seated tip and relaxes to 1.5 N, where the \
             spring pulls the ball back with 1.90 N ≥ 1.36 N",
        ),
        (
            // A ball that slows sticks: static friction 0.95 holds one on a
            // 45° wall at 20 N from 0.51 N (kinetic 0.9 from 1.05 N).
            &["stand.cup.friction=0.9", "stand.cup.static_friction=0.95"],
            "≥ 0.51 N, where friction holds a ball on the cone's wall (press 20 N, half angle 45°, static friction \
             0.95)",
        ),
        (
            // μ ≥ cot 45°: no pull is needed to hold a ball.
            &["stand.cup.friction=1"],
            "FAIL  ur5e press: the cup centres the ball: stand.cup.friction 1 is at least \
             cot(stand.cup.half_angle_deg 45): friction holds a ball pressed along the axis wherever it first touches",
        ),
    ];
    for (sets, expected) in cases {
        let (ok, text, stderr) = design("scenes/ur5e-scara-6m.toml", sets);
        assert!(!ok, "{sets:?} should fail: {text}");
        assert!(text.contains(expected), "{sets:?}: {text}");
        assert!(text.contains("DESIGN FAILS"), "{text}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains("scenes/ur5e-scara-6m.toml: ") && stderr.contains("design checks failed"),
            "{stderr}"
        );
    }
    // Read at 2.5 N, the 1.90 N pull back is below the 2.26 N limit.
    let (ok, text, _) = design(
        "scenes/ur5e-scara-6m.toml",
        &[
            "robots.*.press.lateral_stiffness_n_per_m=20000",
            "robots.*.press.read_force_n=2.5",
        ],
    );
    assert!(ok, "{text}");
    assert!(
        text.contains("relaxes to 2.5 N, where the spring pulls the ball back with 1.90 N < 2.26 N"),
        "{text}"
    );
    let (ok, text, _) = design(
        "scenes/ur5e-scara-6m.toml",
        &["design.target_e_tran_m=0.005", "design.target_e_rot_rad=0.001"],
    );
    assert!(ok, "{text}");
    assert!(
        text.contains("PASS  accuracy e_tran of scara in ur5e's frame: predicted RMS 2.3560 mm"),
        "{text}"
    );
}

/// The stand tolerances: the stand dimension that the 6 m answer is most
/// sensitive to is the slide cup's height (the lever of the rod over the
/// contacts' spread), and a tolerance built to it moves the answer by the target.
#[test]
fn design_reports_the_tolerance_of_each_stand_dimension() {
    // (The scene's own predicted accuracy, 2.36 mm, fails a 2 mm target: the tolerances still show.)
    let (_, text, _) = design(
        "scenes/ur5e-scara-6m.toml",
        &["design.target_e_tran_m=0.002", "design.target_e_rot_rad=0.0005"],
    );
    assert!(text.contains("stand tolerances"), "{text}");
    for row in [
        "| slide_cup_m[2] | scara | 0.4017 | 0.05690 | 49.8 µm |",
        "| rod_length_zero_m | scara | 0.0149 | 0.01300 | 384.6 µm |",
        "| laser_cosine_error_rad | scara | 0.0025 | 0.00000 | 28.286 mrad |",
        "| pivot_tilt_rad[1] | scara | 4.9999 | 0.00004 | 0.400 mrad |",
    ] {
        assert!(text.contains(row), "{row} in\n{text}");
    }
    // Built off by that tolerance in that dimension, the linear budget's stand row meets the target.
    let scene = basecal::study::overrides::load_scene_with(
        std::path::Path::new("scenes/ur5e-scara-6m.toml"),
        &[
            basecal::study::overrides::Override::parse("stand.as_built.slide_cup_m=[0.0, 0.08, 0.0000498]").unwrap(),
            basecal::study::overrides::Override::parse("stand.as_built.rod_pivot_m=[0.0, 0.0, 0.0]").unwrap(),
            basecal::study::overrides::Override::parse("stand.as_built.rod_cup_rise_m=0.01").unwrap(),
            basecal::study::overrides::Override::parse("stand.as_built.rod_length_zero_m=0.0").unwrap(),
            basecal::study::overrides::Override::parse("stand.as_built.laser_cosine_error_rad=0.0").unwrap(),
        ],
        basecal::scene::PlanRanges::Check,
    )
    .unwrap();
    let budget = basecal::study::budget::linear_budget(&scene).unwrap();
    let row = budget[0]
        .rows
        .iter()
        .find(|r| r.source == basecal::study::budget::Source::StandGeometry)
        .unwrap();
    assert!((row.tran_mm - 2.0).abs() < 0.01, "{row:?}");
}

/// Exit codes tell a failed check from a failed run: 3 when the design
/// fails a check, 1 when the scene cannot be read, 0 when it passes.
#[test]
fn a_failed_design_check_exits_3_and_an_unreadable_scene_1() {
    let failing = basecal(&[
        "design",
        "scenes/ur5e-scara-6m.toml",
        "--set",
        "design.target_e_tran_m=0.0001",
    ]);
    assert_eq!(
        failing.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&failing.stderr)
    );
    assert!(String::from_utf8_lossy(&failing.stderr).contains("design checks failed"));
    let missing = basecal(&["design", "scenes/no-such-scene.toml"]);
    assert_eq!(
        missing.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&missing.stderr)
    );
    assert_eq!(basecal(&["design", "scenes/paper-exp1.toml"]).status.code(), Some(0));
}

/// `design --format json` is the same report as data (basecal/design@1):
/// every check with its verdict, the failed count, the stand sensitivities;
/// a failing design still exits 3 after printing it.
#[test]
fn design_json_carries_every_check_and_the_failed_count() {
    let output = basecal(&[
        "design",
        "scenes/ur5e-scara-6m.toml",
        "--format",
        "json",
        "--set",
        "design.target_e_tran_m=0.0001",
    ]);
    assert_eq!(output.status.code(), Some(3));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["format"], "basecal/design@1");
    assert_eq!(report["scene"], "ur5e-scara-6m");
    let checks = report["checks"].as_array().unwrap();
    let failed = checks.iter().filter(|c| c["verdict"] == "fail").count();
    assert!(failed >= 1);
    assert_eq!(report["failed"].as_u64(), Some(failed as u64));
    assert!(
        checks
            .iter()
            .all(|c| c["subject"].is_string() && c["detail"].is_string())
    );
    let sensitivities = report["stand_sensitivities"].as_array().unwrap();
    let tilt = sensitivities
        .iter()
        .find(|s| s["dimension"] == "pivot_tilt_rad[1]")
        .unwrap();
    assert_eq!(tilt["law"], "angle");
    assert!(tilt["tran_per_unit"].as_f64().unwrap() > 1.0);
    // The text report has the same checks.
    let (_, text, _) = design("scenes/ur5e-scara-6m.toml", &["design.target_e_tran_m=0.0001"]);
    assert_eq!(text.lines().filter(|l| l.starts_with("FAIL")).count(), failed, "{text}");
}

/// `design`'s stiffness limits: the least rod EI for the target is where
/// the budget's compliance row (∝ 1/EI) leaves the target's room, and the
/// design passes at it and fails just below; likewise the largest press.
#[test]
fn design_finds_the_least_rod_stiffness_and_the_largest_press() {
    use basecal::study::budget::{Source, linear_budget};
    use basecal::study::design::stiffness_limits;
    use basecal::study::overrides::{Override, load_scene_with};
    let tube = "stand.as_built.rod = { young_modulus_pa = 69e9, outer_diameter_m = 0.025, wall_m = 0.002 }";
    let load = |texts: &[String]| {
        let overrides: Vec<Override> = texts.iter().map(|t| Override::parse(t).unwrap()).collect();
        load_scene_with(
            std::path::Path::new("scenes/ur5e-scara-6m.toml"),
            &overrides,
            basecal::scene::PlanRanges::Check,
        )
        .unwrap()
    };
    let scene = load(&[tube.to_string(), "design.target_e_tran_m=0.003".into()]);
    let limits = stiffness_limits(&scene).unwrap().unwrap();
    let least = limits.least_rod_bending_n_m2.unwrap();
    let force = limits.largest_press_force_n.unwrap();
    // The budget: the compliance row scales as P/EI (weightless rod).
    let budget = &linear_budget(&scene).unwrap()[0];
    let row = budget
        .rows
        .iter()
        .find(|r| r.source == Source::StandCompliance)
        .unwrap()
        .tran_mm;
    let (total, _) = budget.total();
    let rest = (total * total - row * row).sqrt();
    let room = (3.0f64.powi(2) - rest * rest).sqrt();
    let own = limits.rod_bending_n_m2.unwrap();
    println!(
        "least EI {least:.1} N·m² (scene {own:.1}), largest press {force:.3} N; row {row:.4} mm, rest {rest:.4} mm"
    );
    assert!((least / (own * row / room) - 1.0).abs() < 0.01, "{least}");
    assert!((force / (20.0 * room / row) - 1.0).abs() < 0.01, "{force}");
    let at = |ei: f64| {
        let (ok, text, _) = design(
            "scenes/ur5e-scara-6m.toml",
            &[
                "design.target_e_tran_m=0.003",
                &format!("stand.as_built.rod_bending_stiffness_n_m2={ei}"),
            ],
        );
        assert!(text.contains("least rod EI for the targets at 20 N"), "{text}");
        ok
    };
    assert!(at(least * 1.01));
    assert!(!at(least * 0.99));
}
