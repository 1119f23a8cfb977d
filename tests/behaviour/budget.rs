//! `basecal budget`: each source's share adds up to ml's own prediction, a
//! single source's row matches a Monte Carlo of that source alone, the
//! robot model error appears only when the scene has as-built errors, and
//! the physics columns run.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::scene::PlanRanges;
use basecal::solve::Method;
use basecal::solve::{SolveOptions, solve};
use basecal::study::budget::{Source, linear_budget};
use basecal::study::fast::{FastModel, fast_sigma};
use basecal::study::overrides::{Override, load_scene_with};

fn scene(name: &str, sets: &[&str]) -> basecal::scene::Scene {
    let overrides: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    load_scene_with(&repo().join("scenes").join(name), &overrides, PlanRanges::Check).unwrap()
}

#[test]
fn random_sources_add_up_to_the_ml_prediction() {
    for name in ["paper-exp1.toml", "paper-exp2.toml", "ur5e-scara-6m.toml"] {
        let budgets = linear_budget(&scene(name, &[])).unwrap();
        assert_eq!(budgets.len(), 1);
        let b = &budgets[0];
        let random = |f: &dyn Fn(&basecal::study::budget::Contribution) -> f64| {
            b.rows
                .iter()
                .filter(|r| !r.systematic)
                .map(|r| f(r).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let tran = random(&|r| r.tran_mm);
        let rot = random(&|r| r.rot_mrad);
        assert!(
            (tran / b.ml_predicted_tran_mm - 1.0).abs() < 1e-3,
            "{name}: {tran} vs {}",
            b.ml_predicted_tran_mm
        );
        assert!(
            (rot / b.ml_predicted_rot_mrad - 1.0).abs() < 1e-3,
            "{name}: {rot} vs {}",
            b.ml_predicted_rot_mrad
        );
        // Sorted, largest first.
        assert!(
            b.rows.windows(2).all(|w| w[0].tran_mm >= w[1].tran_mm),
            "{name}: {:?}",
            b.rows
        );
        let model = b.rows.iter().find(|r| r.source == Source::RobotModel).unwrap();
        if name.starts_with("paper") {
            // No as-built errors in the paper scenes; exact stand sensors.
            assert!(model.tran_mm < 1e-9, "{name}: {model:?}");
            let laser = b.rows.iter().find(|r| r.source == Source::Laser).unwrap();
            assert!(laser.tran_mm < 1e-4, "{name}: {laser:?}");
        } else {
            assert!(model.tran_mm > 0.1 && model.systematic, "{name}: {model:?}");
        }
    }
}

#[test]
fn one_source_row_matches_a_monte_carlo_of_that_source() {
    // The budget's row of a source is the scatter of the full scene's
    // estimator (its weights) when only that source is noisy.
    let full = scene("ur5e-scara-6m.toml", &[]);
    let b = &linear_budget(&full).unwrap()[0];
    let quiet = ["sensors.joint.resolution=0", "design.seating_sigma_m=0"];
    for (source, off) in [
        (
            Source::AngleSensor,
            ["sensors.laser.model=none", "sensors.displacement.model=none"],
        ),
        (
            Source::Laser,
            ["sensors.angle.model=none", "sensors.displacement.model=none"],
        ),
    ] {
        let sets: Vec<&str> = quiet.iter().chain(&off).copied().collect();
        let only = scene("ur5e-scara-6m.toml", &sets);
        let model = FastModel::new(&only).unwrap();
        let mut readings = model.template();
        readings.sigma = fast_sigma(&full);
        let trials = 2000;
        let (mut tran, mut rot) = (0.0, 0.0);
        for trial in 0..trials {
            let mut r = rng(trial);
            model.fill(&only, &mut r, &mut readings).unwrap();
            let solution = solve(&readings, Method::Ml, &SolveOptions::default()).unwrap();
            let e = solution.transforms[0].error.unwrap();
            tran += e.tran_m.powi(2);
            rot += e.rot_rad.powi(2);
        }
        let row = b.rows.iter().find(|r| r.source == source).unwrap();
        let tran = (tran / trials as f64).sqrt() * 1e3 / row.tran_mm;
        let rot = (rot / trials as f64).sqrt() * 1e3 / row.rot_mrad;
        eprintln!(
            "{} alone: Monte Carlo RMS / budget row: e_tran {tran:.3}, e_rot {rot:.3}",
            source.name()
        );
        assert!(
            (tran - 1.0).abs() < 0.1 && (rot - 1.0).abs() < 0.1,
            "{}: {tran} {rot}",
            source.name()
        );
    }
}

#[test]
fn budget_command_prints_the_table_and_the_physics_columns() {
    let output = basecal(&["budget", "scenes/paper-exp1.toml", "--physics", "1", "--jobs", "2"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = String::from_utf8(output.stdout).unwrap();
    for expected in [
        "error budget of paper-exp1: scara in arm6's frame",
        "| joint encoders |",
        "| robot model error (systematic) |",
        "physics, 1 episodes, only this source",
        "| physics floor (every source off) |",
        "dominant source of e_tran:",
    ] {
        assert!(text.contains(expected), "{expected}: {text}");
    }
    let bad = basecal(&["budget", "scenes/paper-exp1.toml", "--set", "sensors.joint.lamda=0.5"]);
    assert!(!bad.status.success());
    let stderr = String::from_utf8(bad.stderr).unwrap();
    assert!(
        stderr.contains("sensors.joint.lamda: unknown field `lamda`"),
        "{stderr}"
    );
}

/// The stand as built (`[stand.as_built]` of ur5e-scara-6m: offsets of
/// 10-20 µm, a rod 10 µm longer than it reads, the laser 1 mrad off the
/// rail): the budget's linear stand-geometry row against a physics episode
/// with only that source on, whose readings carry the nominal stand.
#[test]
fn stand_geometry_row_matches_a_physics_episode() {
    let scene = scene("ur5e-scara-6m.toml", &[]);
    let budget = linear_budget(&scene).unwrap();
    let row = budget[0]
        .rows
        .iter()
        .find(|r| r.source == Source::StandGeometry)
        .expect("a stand geometry row");
    assert!(row.systematic && row.tran_mm > 0.1, "{row:?}");
    let only = basecal::study::budget::only_source(&scene, Source::StandGeometry);
    let episode = basecal::twin::run_episode(&only, only.seed, &mut basecal::twin::NoObserver).unwrap();
    let mut readings =
        basecal::readings::Readings::from_file(&episode.readings, &only.path, std::path::Path::new(".")).unwrap();
    // The weights of the budget (a systematic error's effect depends on them).
    readings.sigma = fast_sigma(&scene);
    let solution = solve(&readings, Method::Ml, &SolveOptions::default()).unwrap();
    let e_tran_mm = solution.transforms[0].error.unwrap().tran_m * 1e3;
    eprintln!(
        "stand geometry: linear {:.4} mm, physics {e_tran_mm:.4} mm",
        row.tran_mm
    );
    assert!(
        (e_tran_mm - row.tran_mm).abs() < 0.02 + 0.05 * row.tran_mm,
        "linear {} mm, physics {e_tran_mm} mm",
        row.tran_mm
    );
    // The same episode on the stand as drawn is exact to the physics floor.
    let perfect = basecal::study::budget::all_sources_off(&scene);
    let episode = basecal::twin::run_episode(&perfect, perfect.seed, &mut basecal::twin::NoObserver).unwrap();
    let readings =
        basecal::readings::Readings::from_file(&episode.readings, &perfect.path, std::path::Path::new(".")).unwrap();
    let floor_mm = solve(&readings, Method::Ml, &SolveOptions::default())
        .unwrap()
        .transforms[0]
        .error
        .unwrap()
        .tran_m
        * 1e3;
    assert!(floor_mm < 0.01, "physics floor {floor_mm} mm");
}

/// One stand dimension built off nominal, every other source off: the
/// physics episode (rapier builds the stand as built; the readings carry the
/// nominal stand) moves the answer as the budget's linear stand row and
/// `design`'s sensitivity say, and the needles still seat to the floor.
fn a_stand_error_moves_the_answer_as_predicted(
    dimension: &str,
    amount: f64,
    build: impl Fn(&mut basecal::scene::Scene),
) {
    let base = scene("ur5e-scara-6m.toml", &[]);
    let mut only = basecal::study::budget::all_sources_off(&base);
    build(&mut only);
    let budget = linear_budget(&only).unwrap();
    let row = budget[0]
        .rows
        .iter()
        .find(|r| r.source == Source::StandGeometry)
        .expect("a stand geometry row");
    let sensitivity = basecal::study::budget::stand_sensitivities(&base)
        .unwrap()
        .into_iter()
        .find(|s| s.dimension == dimension)
        .expect("a sensitivity row");
    let episode = basecal::twin::run_episode(&only, only.seed, &mut basecal::twin::NoObserver).unwrap();
    let worst_seating = episode.contacts.iter().map(|c| c.seating_error_m()).fold(0.0, f64::max);
    let mut readings =
        basecal::readings::Readings::from_file(&episode.readings, &only.path, std::path::Path::new(".")).unwrap();
    readings.sigma = fast_sigma(&base);
    let solution = solve(&readings, Method::Ml, &SolveOptions::default()).unwrap();
    let e_tran_mm = solution.transforms[0].error.unwrap().tran_m * 1e3;
    let predicted_mm = sensitivity.tran_per_unit * amount * 1e3;
    eprintln!(
        "{dimension} {amount}: linear row {:.4} mm, sensitivity × error {predicted_mm:.4} mm, physics {e_tran_mm:.4} mm, worst seating {:.2} µm",
        row.tran_mm,
        worst_seating * 1e6
    );
    assert!(row.tran_mm > 0.5, "{row:?}");
    assert!(
        (row.tran_mm - predicted_mm).abs() < 0.05 * predicted_mm,
        "{row:?} against {predicted_mm}"
    );
    assert!(
        (e_tran_mm - row.tran_mm).abs() < 0.02 + 0.05 * row.tran_mm,
        "linear {} mm, physics {e_tran_mm} mm",
        row.tran_mm
    );
    assert!(worst_seating < 5e-6, "seating {worst_seating} m");
}

/// A pivot built 0.2 mrad off vertical (about y); the readings assume a
/// vertical one.
#[test]
fn a_tilted_pivot_moves_the_answer_as_predicted() {
    a_stand_error_moves_the_answer_as_predicted("pivot_tilt_rad[1]", 2e-4, |scene| {
        scene.pivot_tilt_rad = [0.0, 2e-4];
    });
}

/// A rail bowed 0.2 mm sideways at mid-travel (the table offset and turned
/// in yaw along it); the readings assume a straight rail.
#[test]
fn a_bowed_rail_moves_the_answer_as_predicted() {
    a_stand_error_moves_the_answer_as_predicted("rail_bow_m[0]", 2e-4, |scene| {
        scene.rail_bow_m = [2e-4, 0.0];
    });
}

/// A rail bowed 0.2 mm upwards at mid-travel (the table raised and pitched
/// along it).
#[test]
fn a_vertically_bowed_rail_moves_the_answer_as_predicted() {
    a_stand_error_moves_the_answer_as_predicted("rail_bow_m[1]", 2e-4, |scene| {
        scene.rail_bow_m = [0.0, 2e-4];
    });
}

/// `budget --format json` (basecal/budget@1) carries every source's row as
/// data: the random rows' root sum of squares is `ml`'s own prediction, as
/// in the text table.
#[test]
fn budget_json_rows_add_up_to_the_ml_prediction() {
    let output = basecal(&["budget", "scenes/ur5e-scara-6m.toml", "--format", "json"]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["format"], "basecal/budget@1");
    let budget = &report["budgets"][0];
    assert_eq!(budget["robot"], "scara");
    let rows = budget["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 7);
    assert!(
        rows.iter()
            .any(|r| r["source"] == "robot_model" && r["systematic"] == true)
    );
    let random_rss = rows
        .iter()
        .filter(|r| r["systematic"] == false)
        .map(|r| r["tran_mm"].as_f64().unwrap().powi(2))
        .sum::<f64>()
        .sqrt();
    let predicted = budget["ml_predicted_tran_mm"].as_f64().unwrap();
    assert!(
        (random_rss - predicted).abs() < 1e-3 * predicted,
        "{random_rss} against {predicted}"
    );
}
