//! `basecal plan`: the D-optimal plan beats random plans of the same size,
//! its TOML is a scene's `[[contacts]]` whose every contact passes `design`,
//! `--out` never overwrites without `--force` (nor an input at all), and bad
//! counts or pools are clear errors.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use basecal::scene::load_scene;
use basecal::solve::kinematics::Calibration;
use basecal::study::design::{Verdict, check_design};
use basecal::study::plan::plan;

use crate::common::*;

const SCENE: &str = "scenes/ur5e-scara-6m.toml";
const KINCAL: &str = "scenes/ur5e-scara-6m-kincal.toml";

/// A copy of a shipped scene in `folder` with its `[[contacts]]` replaced by `contacts_toml`.
fn spliced_scene(scene: &str, contacts_toml: &str, folder: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo().join(scene)).unwrap();
    let head = &text[..text.find("[[contacts]]").unwrap()];
    let assets = repo().join("assets");
    let head = head.replace("\"../assets", &format!("\"{}", assets.display()));
    let path = folder.join("planned.toml");
    std::fs::write(&path, format!("{head}{contacts_toml}")).unwrap();
    path
}

#[test]
fn the_plan_beats_random_plans_of_its_size() {
    let scene = load_scene(&repo().join(SCENE)).unwrap();
    let planned = plan(&scene, &[3], None, 11).unwrap();
    let (_, tran, rot) = planned.accuracy.located[0];
    let (_, random_tran, random_rot) = planned.random.located[0];
    assert!(planned.random.solved >= 10, "{:?}", planned.random);
    assert!(tran < 0.5 * random_tran, "plan {tran} mm, random {random_tran} mm");
    assert!(rot < random_rot, "plan {rot} mrad, random {random_rot} mrad");
    for selection in &planned.selections {
        assert_eq!(selection.chosen.len(), 3);
        assert!(selection.log_det > selection.random_log_det, "{selection:?}");
    }

    // Calibrated: the same, with the kinematic parameters in the information.
    let scene = load_scene(&repo().join(KINCAL)).unwrap();
    let planned = plan(&scene, &[16, 12], Some(Calibration::OffsetsAndLengths), 11).unwrap();
    let (_, tran, _) = planned.accuracy.located[0];
    let (_, random_tran, _) = planned.random.located[0];
    assert!(tran < random_tran, "plan {tran} mm, random {random_tran} mm");
    assert_eq!(planned.accuracy.calibration.len(), 2);
    assert!(
        planned.selections.iter().all(|s| s.columns > 6),
        "{:?}",
        planned.selections
    );
    // Deterministic: the seed drives only the random plans.
    let again = plan(&scene, &[16, 12], Some(Calibration::OffsetsAndLengths), 12).unwrap();
    assert_eq!(again.scene.contacts, planned.scene.contacts);
}

#[test]
fn the_written_plan_is_a_scenes_contacts_and_passes_design() {
    let folder = tempfile::tempdir().unwrap();
    let out = folder.path().join("plan.toml");
    let output = basecal(&["plan", SCENE, "--contacts", "4,3", "--out", out.to_str().unwrap()]);
    let report = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{report}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(report.contains("predicted accuracy"), "{report}");
    assert!(report.contains("wrote 7 contacts"), "{report}");
    let toml = std::fs::read_to_string(&out).unwrap();
    let scene = load_scene(&spliced_scene(SCENE, &toml, folder.path())).unwrap();
    assert_eq!(scene.contacts.len(), 7);
    assert_eq!(scene.contacts.iter().filter(|c| c.robot == 0).count(), 4);
    let checks = check_design(&scene).unwrap();
    let failed: Vec<_> = checks.iter().filter(|c| c.verdict == Verdict::Fail).collect();
    assert!(failed.is_empty(), "{failed:?}");

    // Without --out the same TOML follows the report.
    let output = basecal(&["plan", SCENE, "--contacts", "4,3"]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.ends_with(&toml), "{stdout}");
}

#[test]
fn out_never_overwrites_without_force_nor_an_input() {
    let folder = tempfile::tempdir().unwrap();
    let out = folder.path().join("plan.toml");
    std::fs::write(&out, "keep me\n").unwrap();
    let output = basecal(&["plan", SCENE, "--contacts", "3", "--out", out.to_str().unwrap()]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("file exists") && stderr.contains("--force"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep me\n");

    let output = basecal(&[
        "plan",
        SCENE,
        "--contacts",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(std::fs::read_to_string(&out).unwrap().contains("[[contacts]]"));

    // The scene itself is never an output, even with --force.
    let copy = folder.path().join("scene.toml");
    std::fs::copy(spliced_scene(SCENE, "", folder.path()), &copy).unwrap();
    std::fs::write(
        &copy,
        std::fs::read_to_string(&copy).unwrap() + &std::fs::read_to_string(&out).unwrap(),
    )
    .unwrap();
    let before = std::fs::read_to_string(&copy).unwrap();
    let path = copy.to_str().unwrap();
    let output = basecal(&["plan", path, "--contacts", "3", "--out", path, "--force"]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("also an input"), "{stderr}");
    assert_eq!(std::fs::read_to_string(&copy).unwrap(), before);
}

#[test]
fn bad_counts_and_pools_are_clear_errors() {
    for bad in ["0", "201", "three", "3,0"] {
        let output = basecal(&["plan", SCENE, "--contacts", bad]);
        assert_eq!(output.status.code(), Some(2), "--contacts {bad}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains("--contacts"), "{stderr}");
    }
    let cases: &[(&[&str], &str)] = &[
        (&["--contacts", "3,4,5"], "--contacts: 3 counts given for 2 robots"),
        (
            &["--contacts", "100", "--set", "stand.rod_angle_range_deg=[-1.0, 1.0]"],
            "robot 'ur5e' has 32 candidate contacts passing the design checks, fewer than the 100 asked for",
        ),
        (
            &["--contacts", "3", "--set", "stand.rail_travel_m=[5.0, 5.2]"],
            "robots.ur5e: no candidate contact passes the design checks",
        ),
    ];
    for (args, expected) in cases {
        let mut all = vec!["plan", SCENE];
        all.extend_from_slice(args);
        let output = basecal(&all);
        assert_eq!(output.status.code(), Some(1), "{args:?}");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.starts_with(&format!("error: {SCENE}")), "{stderr}");
        assert!(stderr.contains(expected), "{stderr}");
    }
}

/// Tilted needles (`design.plan_needle_tilt_deg`) pose the UR5e's wrist in
/// more ways at the same seat points: the pool identifies more of its
/// kinematic parameters, and the planned tilts reach the written contacts.
/// (The SCARA's needle cannot tilt: it has four axes.)
#[test]
fn tilted_needles_identify_more_wrist_parameters() {
    let mut scene = load_scene(&repo().join(KINCAL)).unwrap();
    scene.design.plan_needle_tilt_deg = 0.0;
    let untilted = plan(&scene, &[16, 12], Some(Calibration::OffsetsAndLengths), 11).unwrap();
    scene.design.plan_needle_tilt_deg = 20.0;
    let tilted = plan(&scene, &[16, 12], Some(Calibration::OffsetsAndLengths), 11).unwrap();
    let ur5e = |p: &basecal::study::plan::Plan| {
        p.selections
            .iter()
            .find(|s| s.robot == "ur5e")
            .map(|s| (s.columns, s.held.len()))
            .unwrap()
    };
    let (columns_flat, held_flat) = ur5e(&untilted);
    let (columns_tilted, held_tilted) = ur5e(&tilted);
    eprintln!("ur5e information columns {columns_flat} → {columns_tilted}, held {held_flat} → {held_tilted}");
    assert!(columns_tilted > columns_flat, "{columns_flat} → {columns_tilted}");
    assert!(held_tilted < held_flat);
    assert!(
        tilted.scene.contacts.iter().any(|c| c.needle_tilt_rad != [0.0; 2]),
        "no planned contact is tilted"
    );
    let scara = tilted.scene.robots.iter().position(|r| r.name == "scara").unwrap();
    assert!(
        tilted
            .scene
            .contacts
            .iter()
            .filter(|c| c.robot == scara)
            .all(|c| c.needle_tilt_rad == [0.0; 2]),
        "a SCARA contact is tilted"
    );
    // The planned scene passes design, its stand moves rehearsed included.
    let failed: Vec<_> = check_design(&tilted.scene)
        .unwrap()
        .into_iter()
        .filter(|c| c.verdict == Verdict::Fail)
        .collect();
    assert!(failed.is_empty(), "{failed:?}");
    let text = basecal::study::plan::contacts_toml(&tilted.scene, &tilted.scene.contacts);
    assert!(text.contains("needle_tilt_deg = ["), "{text}");
}

/// `plan --format json` (basecal/plan@1): the contacts carry the fields of
/// the `[[contacts]]` TOML the same run wrote; the predicted accuracy, the
/// random plans and each robot's `log det` are those of the library's
/// [`plan`] with the same seed, and the text report prints the same numbers.
#[test]
fn plan_json_is_the_plan_as_data() {
    let folder = tempfile::tempdir().unwrap();
    let out = folder.path().join("plan.toml");
    let random_out = folder.path().join("random.toml");
    let output = basecal(&[
        "plan",
        SCENE,
        "--contacts",
        "4,3",
        "--out",
        out.to_str().unwrap(),
        "--random-out",
        random_out.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["format"], "basecal/plan@1");
    assert_eq!(report["scene"], "ur5e-scara-6m");
    assert_eq!(report["reference"], "ur5e");
    assert_eq!(report["method"], "ml");
    assert_eq!(report["calibration"], serde_json::Value::Null);
    assert_eq!(report["written"]["plan"], out.to_str().unwrap());
    assert_eq!(report["written"]["random"], random_out.to_str().unwrap());
    assert!(random_out.exists());

    // The contacts: every field of the written [[contacts]] tables, in file order.
    let written: toml::Table = std::fs::read_to_string(&out).unwrap().parse().unwrap();
    let tables = written["contacts"].as_array().unwrap();
    let contacts = report["contacts"].as_array().unwrap();
    assert_eq!(contacts.len(), 7);
    assert_eq!(tables.len(), contacts.len());
    for (table, contact) in tables.iter().zip(contacts) {
        let table = table.as_table().unwrap();
        assert_eq!(contact["robot"].as_str(), table["robot"].as_str());
        assert_eq!(contact["cup"].as_str(), table["cup"].as_str());
        let number = |v: &toml::Value| v.as_float().or(v.as_integer().map(|i| i as f64)).unwrap();
        for key in ["slide_m", "rod_angle_deg", "rod_length_m"] {
            match table.get(key) {
                Some(value) => assert_eq!(contact[key].as_f64(), Some(number(value)), "{key}: {contact}"),
                None => assert!(contact.get(key).is_none(), "{key}: {contact}"),
            }
        }
        assert_eq!(contact["needle_tilt_deg"], serde_json::json!([0.0, 0.0]));
    }

    // The numbers: those of the library's plan.
    let scene = load_scene(&repo().join(SCENE)).unwrap();
    let planned = plan(&scene, &[4, 3], None, scene.seed).unwrap();
    let close = |got: &serde_json::Value, expected: f64| {
        let got = got.as_f64().unwrap();
        assert!(
            (got - expected).abs() <= 1e-9 * expected.abs().max(1e-9),
            "{got} against {expected}"
        );
    };
    let (robot, tran, rot) = &planned.accuracy.located[0];
    let accuracy = &report["accuracy"][0];
    assert_eq!(accuracy["robot"].as_str(), Some(robot.as_str()));
    assert_eq!(accuracy["reference"], "ur5e");
    close(&accuracy["plan"]["e_tran_mm"], *tran);
    close(&accuracy["plan"]["e_rot_mrad"], *rot);
    let (_, random_tran, random_rot) = &planned.random.located[0];
    close(&accuracy["random"]["e_tran_mm"], *random_tran);
    close(&accuracy["random"]["e_rot_mrad"], *random_rot);
    let (_, scene_tran, _) = planned.current.as_ref().unwrap().located[0];
    close(&accuracy["scene_contacts"]["e_tran_mm"], scene_tran);
    assert_eq!(report["scene_contacts_error"], serde_json::Value::Null);
    let random = &report["random_plans"];
    assert_eq!(random["plans"], 20);
    assert_eq!(random["seed"], scene.seed);
    assert_eq!(random["solved"].as_u64(), Some(planned.random.solved as u64));
    assert_eq!(random["failed"].as_u64(), Some(planned.random.failed as u64));
    let selections = report["selections"].as_array().unwrap();
    assert_eq!(selections.len(), planned.selections.len());
    for (json, selection) in selections.iter().zip(&planned.selections) {
        assert_eq!(json["robot"].as_str(), Some(selection.robot.as_str()));
        assert_eq!(json["contacts"].as_u64(), Some(selection.chosen.len() as u64));
        assert_eq!(json["candidates"].as_u64(), Some(selection.candidates.len() as u64));
        assert_eq!(json["information_columns"], 6);
        close(&json["log_det"], selection.log_det);
        close(&json["random_log_det"], selection.random_log_det);
    }
    assert_eq!(report["calibration_figures"], serde_json::json!([]));
    assert_eq!(report["other_branch"].as_u64(), Some(planned.other_branch as u64));

    // The text report's accuracy row shows the same numbers.
    let output = basecal(&["plan", SCENE, "--contacts", "4,3"]);
    let text = String::from_utf8(output.stdout).unwrap();
    let row = format!(
        "| scara in ur5e's frame | {tran:.4} | {random_tran:.4} | {scene_tran:.4} | {rot:.5} | {random_rot:.5} |"
    );
    assert!(text.contains(&row), "{row} not in\n{text}");
}

/// `plan --calibrate --format json`: each robot's identified and held
/// counts and condition number, for the plan, the random plans and the
/// scene's contacts, and the parameters the pool holds with their reasons.
#[test]
fn calibrated_plan_json_has_the_calibration_figures() {
    let output = basecal(&[
        "plan",
        KINCAL,
        "--contacts",
        "8,6",
        "--calibrate",
        "offsets",
        "--format",
        "json",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["method"], "ml --calibrate offsets");
    assert_eq!(report["calibration"], "offsets");
    assert_eq!(report["written"]["plan"], serde_json::Value::Null);
    let scene = load_scene(&repo().join(KINCAL)).unwrap();
    let planned = plan(&scene, &[8, 6], Some(Calibration::Offsets), scene.seed).unwrap();
    let figures = report["calibration_figures"].as_array().unwrap();
    assert_eq!(figures.len(), planned.accuracy.calibration.len());
    for (json, expected) in figures.iter().zip(&planned.accuracy.calibration) {
        assert_eq!(json["robot"].as_str(), Some(expected.robot.as_str()));
        assert_eq!(json["plan"]["identified"].as_u64(), Some(expected.identified as u64));
        assert_eq!(json["plan"]["held"].as_u64(), Some(expected.held as u64));
        let condition = json["plan"]["condition_number"].as_f64().unwrap();
        assert!((condition - expected.condition_number).abs() <= 1e-9 * expected.condition_number);
        assert!(json["random"]["condition_number"].as_f64().unwrap() > 0.0);
        assert!(json["scene_contacts"]["identified"].is_u64());
    }
    for (json, selection) in report["selections"].as_array().unwrap().iter().zip(&planned.selections) {
        let held: Vec<(String, String)> = json["held"]
            .as_array()
            .unwrap()
            .iter()
            .map(|h| {
                (
                    h["parameter"].as_str().unwrap().into(),
                    h["reason"].as_str().unwrap().into(),
                )
            })
            .collect();
        assert_eq!(held, selection.held);
        assert_eq!(json["information_columns"].as_u64(), Some(selection.columns as u64));
    }
}
