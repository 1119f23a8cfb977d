//! `run`, `sweep` and `budget` with `--calibrate`: the shipped
//! `ur5e-scara-6m-kincal` episode is recovered better with the calibration
//! than without; fast readings with `--calibrate` come from the as-built
//! robots, and the identified parameters scatter as their stated σ (RMS of
//! error/σ within 0.8–1.25 over a seeded Monte Carlo) when the as-built
//! errors lie in the model; the CSV carries the calibration columns only
//! with `--calibrate` and reads back; the budget's robot model row shrinks
//! when the model is calibrated; `--calibrate` with another method than
//! `ml` is a usage error.

use std::path::Path;

use basecal::commands::run::{RunOptions, run_and_solve};
use basecal::readings::Readings;
use basecal::scene::PlanRanges;
use basecal::solve::kinematics::Calibration;
use basecal::solve::{Method, SolveOptions, solve_calibrated};
use basecal::study::budget::{Source, linear_budget, linear_budget_calibrated};
use basecal::study::overrides::{Override, load_scene_with};
use basecal::study::sweep::{Mode, SweepSpec, SweepTable, run_sweep};

use crate::common::{basecal, repo};

const KINCAL: &str = "scenes/ur5e-scara-6m-kincal.toml";

fn overrides(sets: &[&str]) -> Vec<Override> {
    sets.iter().map(|s| Override::parse(s).unwrap()).collect()
}

fn fast_spec(trials: usize, calibration: Option<Calibration>, sets: &[&str]) -> SweepSpec {
    SweepSpec {
        scene_path: repo().join(KINCAL),
        overrides: overrides(sets),
        varies: Vec::new(),
        trials,
        mode: Mode::Fast,
        methods: vec![Method::Rigid, Method::Ml],
        calibration,
        shard: None,
        jobs: 2,
        progress: false,
    }
}

/// The as-built errors on the zero offsets only (link lengths as nominal).
const ZEROS_ONLY: [&str; 2] = [
    "robots.ur5e.as_built.link_length_error_m=[]",
    "robots.scara.as_built.link_length_error_m=[]",
];

#[test]
fn the_kincal_episode_is_recovered_better_with_calibration() {
    let scene = load_scene_with(&repo().join(KINCAL), &[], PlanRanges::Check).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let readings_path = dir.path().join("kincal.json");
    let report = run_and_solve(
        &scene,
        &RunOptions {
            seed: None,
            readings_out: Some(&readings_path),
            rrd_out: None,
            bag_out: None,
            overwrite: false,
            methods: &[Method::Ml],
            calibration: Some(Calibration::OffsetsAndLengths),
        },
    )
    .unwrap();
    assert!(report.contains("kinematics of ur5e (offsets,lengths)"), "{report}");
    assert!(report.contains("largest error vs truth"), "{report}");
    let readings = Readings::load(&readings_path).unwrap();
    let e_tran_m = |calibration| {
        let solution = solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), calibration).unwrap();
        solution.transforms[0].error.unwrap().tran_m
    };
    let plain = e_tran_m(None);
    let calibrated = e_tran_m(Some(Calibration::OffsetsAndLengths));
    // Measured (seed 7): 7.9 mm without, 0.8 mm with; the part left is the
    // SCARA's joint_1 origin z and both first joints' zeros, which no
    // contact separates from the bases.
    assert!(plain > 5e-3, "without calibration e_tran {plain} m");
    assert!(
        calibrated < 0.25 * plain && calibrated < 1.5e-3,
        "with calibration e_tran {calibrated} m against {plain} m without"
    );
}

#[test]
fn fast_readings_with_calibrate_come_from_the_as_built_robots() {
    let rigid_mean_mm = |calibration| {
        let (table, _) = run_sweep(&fast_spec(20, calibration, &[])).unwrap();
        let values: Vec<f64> = table.rows.iter().map(|r| r.methods[0].unwrap().e_tran_mm).collect();
        values.iter().sum::<f64>() / values.len() as f64
    };
    // The nominal robots touch without --calibrate (rigid ~0.2 mm); the
    // as-built ones with it (their link errors bend rigid's answer ~8 mm).
    let nominal = rigid_mean_mm(None);
    let as_built = rigid_mean_mm(Some(Calibration::Offsets));
    assert!(nominal < 1.0, "nominal readings: rigid e_tran {nominal} mm");
    assert!(as_built > 5.0, "as-built readings: rigid e_tran {as_built} mm");
}

#[test]
fn fast_calibrated_parameters_scatter_as_their_stated_sigma() {
    let (table, _) = run_sweep(&fast_spec(200, Some(Calibration::OffsetsAndLengths), &ZEROS_ONLY)).unwrap();
    let check = table.kinematic_check(0).unwrap();
    assert_eq!(check.trials, 200);
    assert!(check.estimates >= 200 * 8, "{} estimates", check.estimates);
    let z = check.z_rms.unwrap();
    // Measured: 0.994 over 3600 estimates (400 trials: 0.994).
    assert!((0.8..=1.25).contains(&z), "RMS(error/σ) {z}");
    let summary = table.summary();
    assert!(
        summary.contains("RMS(error/σ) of the identified parameters"),
        "{summary}"
    );
    assert!(summary.contains("as-built robots' IK"), "{summary}");
    // With the link lengths off too, `offsets` cannot hold them: its zero
    // offsets absorb them and scatter far beyond their σ.
    let (biased, _) = run_sweep(&fast_spec(50, Some(Calibration::Offsets), &[])).unwrap();
    let z_biased = biased.kinematic_check(0).unwrap().z_rms.unwrap();
    assert!(z_biased > 3.0, "offsets against length errors: RMS(error/σ) {z_biased}");
}

#[test]
fn calibration_columns_appear_only_with_calibrate_and_read_back() {
    let (plain, _) = run_sweep(&fast_spec(3, None, &[])).unwrap();
    let header = plain.to_csv().lines().next().unwrap().to_string();
    assert!(!header.contains("calibrate"), "{header}");
    assert!(!plain.summary().contains("--calibrate"));
    let (calibrated, _) = run_sweep(&fast_spec(3, Some(Calibration::OffsetsAndLengths), &[])).unwrap();
    let csv = calibrated.to_csv();
    let header = csv.lines().next().unwrap();
    for column in [
        "calibrate",
        "ml_zero_rad_max",
        "ml_origin_m_max",
        "ml_param_z_rms",
        "ml_params_identified",
    ] {
        assert!(header.split(',').any(|c| c == column), "{column} missing in {header}");
    }
    let row = calibrated.rows[0].kinematics.unwrap();
    assert!(row.zero_rad_max.is_some() && row.origin_m_max.is_some() && row.identified > 0);
    // The as-built robots' base moves: every method's errors between the
    // model bases too, after the methods' own columns, and ml's prediction
    // is checked against them.
    assert!(
        !plain.has_model_frames(),
        "nominal fast readings carry no as-built errors"
    );
    let columns: Vec<&str> = header.split(',').collect();
    let at = |name: &str| {
        columns
            .iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("{name} in {header}"))
    };
    assert!(at("ml_e_rot_mrad") < at("rigid_e_tran_model_mm"));
    assert_eq!(at("rigid_e_tran_model_mm") + 3, at("ml_e_rot_model_mrad"));
    assert!(
        calibrated
            .rows
            .iter()
            .all(|r| r.model_frames.iter().all(Option::is_some))
    );
    assert!(calibrated.ml_check(0).unwrap().against_model_frames);
    assert!(calibrated.summary().contains("between the robots' model bases"));
    let svg = basecal::study::sweep::plot_svg(&calibrated);
    assert!(svg.contains("e_tran between the robots' model bases"), "{svg}");
    assert!(!basecal::study::sweep::plot_svg(&plain).contains("model bases"));
    let written = basecal::study::sweep::summary::WrittenFiles {
        csv: None,
        plot: None,
        recording: None,
    };
    let report = basecal::study::sweep::summary::SweepReport::of(&calibrated, "sweep", written);
    let json: serde_json::Value = serde_json::from_str(&report.to_json().unwrap()).unwrap();
    let case = &json["cases"][0];
    assert_eq!(case["ml_prediction"]["against_model_frames"], serde_json::json!(true));
    for method in case["methods"].as_array().unwrap() {
        assert!(method["e_tran_model_mm"]["mean"].is_f64(), "{method}");
        assert!(method["e_rot_model_mrad"]["mean"].is_f64(), "{method}");
    }
    let back = SweepTable::from_csv(&csv, Path::new("calibrated.csv")).unwrap();
    assert_eq!(back.calibration, Some(Calibration::OffsetsAndLengths));
    assert_eq!(back.to_csv(), csv);
    for (read, written) in back.rows.iter().zip(&calibrated.rows) {
        assert_eq!(read.model_frames, written.model_frames);
    }
    // A shard swept without --calibrate is not part of the same sweep.
    let error = basecal::study::sweep::merge(&[("a.csv".into(), back), ("b.csv".into(), plain)]).unwrap_err();
    assert!(error.to_string().contains("b.csv"), "{error}");
}

#[test]
fn the_budget_robot_model_row_shrinks_when_the_model_is_calibrated() {
    let scene = load_scene_with(&repo().join(KINCAL), &[], PlanRanges::Check).unwrap();
    let model_row = |budgets: Vec<basecal::study::budget::Budget>| {
        let row = budgets[0].rows.iter().find(|r| r.source == Source::RobotModel).unwrap();
        row.tran_mm
    };
    let plain_budgets = linear_budget(&scene).unwrap();
    let plain_model_bases = plain_budgets[0].robot_model_between_model_bases.unwrap();
    let plain = model_row(plain_budgets);
    let calibrated = linear_budget_calibrated(&scene, Some(Calibration::OffsetsAndLengths)).unwrap();
    let text = basecal::study::budget::to_text(&calibrated[0]);
    assert!(text.contains("ml --calibrate offsets,lengths linearised"), "{text}");
    // Between the model bases the calibrated fit leaves nothing of the
    // as-built errors at these contacts (measured 0.0000 mm; 5.955 mm uncalibrated).
    let [tran_mm, rot_mrad] = calibrated[0].robot_model_between_model_bases.unwrap();
    assert!(tran_mm < 1e-3 && rot_mrad < 1e-4, "{tran_mm} mm, {rot_mrad} mrad");
    assert!(plain_model_bases[0] > 5.0, "{plain_model_bases:?}");
    assert!(
        text.contains("robot model error between the robots' model bases"),
        "{text}"
    );
    let json = serde_json::to_value(&calibrated[0]).unwrap();
    assert!(json["robot_model_between_model_bases"][0].is_f64(), "{json}");
    let calibrated = model_row(calibrated);
    // Measured: 6.63 mm uncalibrated, 0.81 mm calibrated.
    assert!(plain > 5.0, "uncalibrated robot model row {plain} mm");
    assert!(
        calibrated < 0.2 * plain,
        "calibrated robot model row {calibrated} mm against {plain} mm"
    );
}

#[test]
fn calibrate_with_another_method_is_a_usage_error() {
    for command in ["run", "sweep"] {
        let output = basecal(&[command, KINCAL, "--calibrate", "offsets", "--method", "rigid"]);
        assert_eq!(output.status.code(), Some(2), "{command}");
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert!(
            stderr.contains("--calibrate fits kinematic parameters with --method ml only, not --method rigid"),
            "{command}: {stderr}"
        );
    }
    let output = basecal(&["budget", KINCAL, "--calibrate", "lengths"]);
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert!(stderr.contains("give 'offsets'"), "{stderr}");
}
