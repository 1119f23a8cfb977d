//! A compliant stand (`stand.as_built.rod` or `rod_bending_stiffness_n_m2`,
//! `pivot_tilt_stiffness_n_m_per_rad`, `table_tilt_stiffness_n_m_per_rad`).
//! Invariants: a static end load on the locked rod moves the rapier body
//! that holds its cup by beam theory's `P·L³/(3·EI)` and tilts it by
//! `P·L²/(2·EI)`, within 2 %, at three rod lengths; in a press episode the
//! needle's own push (the physics' contact forces) bends the rod by beam
//! theory at the press force, the needle seats where the bent rod put the
//! cup, and the readings carry the error that makes.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::world::TwinWorld;
use basecal::twin::{NoObserver, run_episode};

/// A shipped scene with `--set` overrides.
fn load(scene: &str, texts: &[String]) -> basecal::scene::Scene {
    let overrides: Vec<Override> = texts.iter().map(|t| Override::parse(t).unwrap()).collect();
    load_scene_with(Path::new(scene), &overrides, PlanRanges::Check).unwrap()
}

fn scene_with(texts: &[String]) -> basecal::scene::Scene {
    load("scenes/paper-exp1.toml", texts)
}

/// Moves the stand to `[slide, angle, length]` and locks it.
fn lock_stand_at(world: &mut TwinWorld, targets: [f64; 3]) {
    world.set_step(1e-3, 1);
    world.command_stand(targets, false);
    for _ in 0..20_000 {
        world.step();
        let at = world.stand_coordinates();
        let near = at.iter().zip(&targets).all(|(a, b)| (a - b).abs() < 1e-6);
        if near && world.stand_speed() < 1e-7 {
            break;
        }
    }
    world.command_stand(targets, true);
}

#[test]
fn an_end_load_bends_the_rod_as_beam_theory_says() {
    let bending_n_m2 = 664.0;
    let scene = scene_with(&[format!("stand.as_built.rod_bending_stiffness_n_m2={bending_n_m2}")]);
    let load_n = 20.0;
    println!("| L m | deflection mm | P·L³/(3EI) mm | tilt mrad | P·L²/(2EI) mrad |");
    println!("|---|---|---|---|---|");
    for rod_length_m in [0.6, 1.2, 2.0] {
        let mut world = TwinWorld::build(&scene).unwrap();
        lock_stand_at(&mut world, [0.0, 0.3, rod_length_m]);
        let length_m = world.compliant_rod_length_m().expect("a compliant rod, locked");
        let before = world.rod_cup_holder_pose().unwrap();
        world.load_rod_cup(nalgebra::Vector3::new(0.0, 0.0, -load_n));
        for _ in 0..3000 {
            world.step();
        }
        let after = world.rod_cup_holder_pose().unwrap();
        let deflection_m = (before.translation.vector - after.translation.vector).norm();
        let tilt_rad = before.rotation.angle_to(&after.rotation);
        let beam_deflection_m = load_n * length_m.powi(3) / (3.0 * bending_n_m2);
        let beam_tilt_rad = load_n * length_m.powi(2) / (2.0 * bending_n_m2);
        println!(
            "| {length_m:.3} | {:.4} | {:.4} | {:.3} | {:.3} |",
            deflection_m * 1e3,
            beam_deflection_m * 1e3,
            tilt_rad * 1e3,
            beam_tilt_rad * 1e3
        );
        assert!(
            (deflection_m / beam_deflection_m - 1.0).abs() < 0.02,
            "{deflection_m} {beam_deflection_m}"
        );
        assert!(
            (tilt_rad / beam_tilt_rad - 1.0).abs() < 0.02,
            "{tilt_rad} {beam_tilt_rad}"
        );
    }
}

fn ur5e_scara_with(texts: &[String]) -> basecal::scene::Scene {
    load("scenes/ur5e-scara-6m.toml", texts)
}

/// `ur5e-scara-6m` with `texts` run in physics and solved by the rigid
/// method: the episode and its e_tran against the truth, m.
fn rigid_fit(texts: &[String]) -> (basecal::twin::Episode, f64) {
    use basecal::readings::Readings;
    use basecal::solve::{Method, SolveOptions, solve};
    let scene = ur5e_scara_with(texts);
    let episode = run_episode(&scene, scene.seed, &mut NoObserver).unwrap();
    let readings = Readings::from_file(&episode.readings, &scene.path, Path::new(".")).unwrap();
    let solution = solve(&readings, Method::Rigid, &SolveOptions::default()).unwrap();
    let e_tran_m = solution.transforms[0].error.unwrap().tran_m;
    (episode, e_tran_m)
}

const TUBE_25_BY_2_ALUMINIUM: &str =
    "stand.as_built.rod = { young_modulus_pa = 69e9, outer_diameter_m = 0.025, wall_m = 0.002 }";

/// On `ur5e-scara-6m` with a weightless 25 × 2 mm aluminium rod, at press
/// 5 and 20 N: every episode settles; at each rod-cup contact the cup sits
/// `P·L³/(3·EI)` (within 2 %) below where the rigid rod holds it, and the
/// needle within 0.1 µm of that seat; the slide cup does not move.
#[test]
fn a_press_bends_the_rod_by_beam_theory_and_the_needle_follows() {
    let bending_n_m2 = {
        let scene = ur5e_scara_with(&[TUBE_25_BY_2_ALUMINIUM.to_string()]);
        scene.stand_compliance.rod.unwrap().bending_n_m2
    };
    assert!((bending_n_m2 / 664.0 - 1.0).abs() < 0.01, "{bending_n_m2}");
    println!("| press N | contact | L m | cup moved down µm | P·L³/(3EI) µm | seating µm |");
    println!("|---|---|---|---|---|---|");
    for force_n in [5.0, 20.0] {
        let scene = ur5e_scara_with(&[
            TUBE_25_BY_2_ALUMINIUM.to_string(),
            format!("simulation.press_force_n={force_n}"),
        ]);
        let episode = run_episode(&scene, scene.seed, &mut NoObserver).unwrap();
        assert_eq!(episode.contacts.len(), scene.contacts.len());
        for outcome in &episode.contacts {
            let contact = &scene.contacts[outcome.index];
            // Where the rigid stand holds the cup at the stand's true coordinates.
            let at_true = contact.reading.at_coordinates(outcome.stand_true);
            let rigid_seat = scene.physical_seat_point_in(&scene.world_from_stand, &at_true);
            let moved = outcome.seat_world_m - rigid_seat;
            let seating_m = outcome.seating_error_m();
            assert!(seating_m < 1e-7, "contact {}: seating {seating_m} m", outcome.index);
            match contact.reading {
                basecal::stand::CupReading::Slide { .. } => {
                    assert!(moved.norm() < 1e-12, "contact {}: {moved}", outcome.index)
                }
                basecal::stand::CupReading::Rod { rod_length_m, .. } => {
                    let rise = scene.stand_as_built.rod_cup_rise_m;
                    let length_m = (rod_length_m * rod_length_m + rise * rise).sqrt();
                    let beam_m = force_n * length_m.powi(3) / (3.0 * bending_n_m2);
                    println!(
                        "| {force_n} | {} | {length_m:.4} | {:.2} | {:.2} | {:.4} |",
                        outcome.index,
                        -moved.z * 1e6,
                        beam_m * 1e6,
                        seating_m * 1e6
                    );
                    assert!(
                        (-moved.z / beam_m - 1.0).abs() < 0.02,
                        "contact {}: {moved} against {beam_m}",
                        outcome.index
                    );
                }
            }
        }
    }
}

/// The compliant stand's error reaches the solution: the rigid fit's error
/// grows with the press (the readings never see the bending), and a
/// stiffer rod shrinks it.
#[test]
fn the_bent_rod_moves_the_solution_with_the_press() {
    let e_tran_m = |texts: &[String]| rigid_fit(texts).1;
    let rigid = e_tran_m(&[]);
    let soft_5 = e_tran_m(&[TUBE_25_BY_2_ALUMINIUM.to_string(), "simulation.press_force_n=5".into()]);
    let soft_50 = e_tran_m(&[TUBE_25_BY_2_ALUMINIUM.to_string(), "simulation.press_force_n=50".into()]);
    let stiff_50 = e_tran_m(&[
        "stand.as_built.rod_bending_stiffness_n_m2=66400".into(),
        "simulation.press_force_n=50".into(),
    ]);
    println!(
        "e_tran mm: rigid {:.3}, Al tube 5 N {:.3}, 50 N {:.3}, EI x100 at 50 N {:.3}",
        rigid * 1e3,
        soft_5 * 1e3,
        soft_50 * 1e3,
        stiff_50 * 1e3
    );
    assert!(soft_50 > 3.0 * soft_5, "{soft_5} {soft_50}");
    assert!(soft_50 > 5.0 * rigid, "{rigid} {soft_50}");
    assert!(
        (stiff_50 - rigid).abs() < 0.2 * (soft_50 - rigid),
        "{rigid} {stiff_50} {soft_50}"
    );
}

/// The budget's stand-compliance row: the robots touch the rod cup where
/// the press bends the rod (weightless here, so the row is linear in
/// P/EI); rigid scenes have no such row.
#[test]
fn the_budget_has_a_compliance_row_linear_in_press_over_stiffness() {
    use basecal::study::budget::{Source, linear_budget};
    let row = |texts: &[String]| {
        let scene = scene_with(texts);
        let budgets = linear_budget(&scene).unwrap();
        budgets[0]
            .rows
            .iter()
            .find(|r| r.source == Source::StandCompliance)
            .map(|r| (r.tran_mm, r.rot_mrad))
    };
    assert_eq!(row(&[]), None);
    let soft = row(&["stand.as_built.rod_bending_stiffness_n_m2=2e4".to_string()]).unwrap();
    let stiff = row(&["stand.as_built.rod_bending_stiffness_n_m2=2e5".to_string()]).unwrap();
    let pressed = row(&[
        "stand.as_built.rod_bending_stiffness_n_m2=2e5".to_string(),
        "simulation.press_force_n=200".to_string(),
    ])
    .unwrap();
    println!("compliance row (mm, mrad): EI 2e4 {soft:?}, 2e5 {stiff:?}, 2e5 at 10x the press {pressed:?}");
    assert!(soft.0 > 0.0 && soft.1 > 0.0);
    for (a, b) in [
        (soft.0, stiff.0 * 10.0),
        (soft.1, stiff.1 * 10.0),
        (pressed.0, soft.0),
        (pressed.1, soft.1),
    ] {
        assert!((a / b - 1.0).abs() < 0.02, "{a} {b}");
    }
}

/// The reading procedure (`press.read_force_n`): seated at 50 N, the press
/// holds the seated tip across the axis and relaxes to 2 N before the
/// reading; the wrist sensor reads 2 N within 2 %, the rod bends 25× less,
/// and the fit on the 25 × 2 mm aluminium rod comes back near the rigid
/// stand's.
#[test]
fn reading_at_a_hold_force_beats_the_rods_compliance() {
    let run = rigid_fit;
    let (_, rigid_m) = run(&[]);
    let pressed = [TUBE_25_BY_2_ALUMINIUM.to_string(), "simulation.press_force_n=50".into()];
    let (_, at_press_m) = run(&pressed);
    let mut relaxed_texts = pressed.to_vec();
    relaxed_texts.push("robots.*.press.read_force_n=2".into());
    let (relaxed, relaxed_m) = run(&relaxed_texts);
    for outcome in &relaxed.contacts {
        assert!(
            (outcome.contact_force_n / 2.0 - 1.0).abs() < 0.02,
            "{}",
            outcome.contact_force_n
        );
        assert!(outcome.seating_error_m() < 1e-7, "{}", outcome.seating_error_m());
    }
    println!(
        "e_tran mm: rigid {:.3}; Al rod at 50 N {:.3}, read at 2 N {:.3}",
        rigid_m * 1e3,
        at_press_m * 1e3,
        relaxed_m * 1e3
    );
    assert!(relaxed_m < 0.2 * at_press_m, "{relaxed_m} {at_press_m}");
    assert!(relaxed_m < 1.5 * rigid_m, "{relaxed_m} {rigid_m}");
}

/// A table that tilts on its carriage moves the slide cup too, by the
/// tilt the press's moment about the carriage makes (`M/k`) times the
/// lever; the sensors never see it.
#[test]
fn a_tilting_table_moves_the_slide_cup_by_its_moment() {
    let stiffness_n_m_per_rad = 2e4;
    let scene = ur5e_scara_with(&[format!(
        "stand.as_built.table_tilt_stiffness_n_m_per_rad={stiffness_n_m_per_rad}"
    )]);
    let force_n = scene.simulation.press_force_n;
    let episode = run_episode(&scene, scene.seed, &mut NoObserver).unwrap();
    let outcome = episode.contacts.iter().find(|c| c.index == 0).unwrap();
    let contact = &scene.contacts[0];
    assert_eq!(contact.reading.cup_name(), "slide");
    let at_true = contact.reading.at_coordinates(outcome.stand_true);
    let rigid_seat = scene.physical_seat_point_in(&scene.world_from_stand, &at_true);
    // The carriage is on the rail at the slide; the press pushes down (−z
    // of the levelled stand) at the seat.
    let carriage = scene
        .world_from_stand
        .transform_point(&nalgebra::Point3::new(outcome.stand_true[0], 0.0, 0.0));
    let lever = rigid_seat - carriage.coords;
    let push = nalgebra::Vector3::new(0.0, 0.0, -force_n);
    let moment = lever.cross(&push);
    let tilt = (moment - nalgebra::Vector3::z() * moment.z) / stiffness_n_m_per_rad;
    let expected = tilt.cross(&lever);
    let moved = outcome.seat_world_m - rigid_seat;
    println!("slide cup moved {moved:?} m, expected {expected:?} m");
    assert!(expected.norm() > 1e-6, "{expected}");
    assert!((moved - expected).norm() < 0.03 * expected.norm(), "{moved} {expected}");
}
