//! Issue 21's convergence grid: each shipped scene as shipped and with one
//! key changed (press force 5 and 50 N, friction 0 and 1, lateral
//! stiffness ×0.5 and ×10 of 2000 N/m, cone half angle 55 and 65°,
//! teaching error 2.5 mm), each episode as the scene steps it and with
//! `simulation.convergence_check`, against the same episode at 8 substeps
//! of 0.25 ms with a 1 ms free-motion step and the stand locked within 1e-7
//! of its goals (the converged reference). Per variant and stepping: whether
//! every contact settled, the largest difference of a true joint (µrad, or
//! µm for a prismatic joint) and of the seating error vector (tip minus
//! seat, µm) at a reading; the most contact substeps and Gauss-Seidel
//! iterations the settle raised itself to; the check's finest step and its
//! last change; and how far the stand locked from where the reference's
//! did (the stand moves at the
//! free-motion step, so its lock, which the readings record, differs by
//! fractions of a µm, and a cup moved that much turns a nearly straight
//! arm's joints by µrad); and the reference's balls that rest more than
//! `HELD_OFF_SEAT_M` from their seat points (friction holds them there,
//! and where depends on the path in: `Episode::seating_notes`). Markdown,
//! one table per scene; the episodes run in parallel (rayon).
//!
//! `cargo run --release --example convergence_grid [-- SCENE.toml ...]`
//! (default: the four shipped scenes), from the repository root.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{Episode, HELD_OFF_SEAT_M, NoObserver, largest_joint_difference, run_episode};
use rayon::prelude::*;

/// One key changed per variant; `None` is the scene as shipped.
const VARIANTS: [Option<&str>; 10] = [
    None,
    Some("simulation.press_force_n=5"),
    Some("simulation.press_force_n=50"),
    Some("stand.cup.friction=0"),
    Some("stand.cup.friction=1"),
    Some("robots.*.press.lateral_stiffness_n_per_m=1000"),
    Some("robots.*.press.lateral_stiffness_n_per_m=20000"),
    Some("stand.cup.half_angle_deg=55"),
    Some("stand.cup.half_angle_deg=65"),
    Some("teaching_error_m=0.0025"),
];

/// The converged reference: 8 substeps of 0.25 ms near the cups, a 1 ms
/// free-motion step, the stand locked within 1e-7 of its goals (as the
/// convergence check locks it).
const REFERENCE: [&str; 5] = [
    "simulation.solver_iterations=8",
    "simulation.max_solver_iterations=8",
    "simulation.dt_s=0.00025",
    "simulation.free_motion_dt_s=0.001",
    "simulation.stand_lock_tolerance=1e-7",
];

/// How an episode is stepped: as the scene says, with the convergence
/// check, or at the reference's steps.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stepping {
    Scene,
    Checked,
    Reference,
}

fn episode(scene: &str, variant: Option<&str>, stepping: Stepping) -> Result<Episode, String> {
    let mut texts: Vec<&str> = variant.into_iter().collect();
    match stepping {
        Stepping::Scene => {}
        Stepping::Checked => texts.push("simulation.convergence_check=true"),
        Stepping::Reference => texts.extend(REFERENCE),
    }
    let overrides = texts
        .iter()
        .map(|text| Override::parse(text))
        .collect::<Result<Vec<_>, _>>()?;
    let scene = load_scene_with(Path::new(scene), &overrides, PlanRanges::Check).map_err(|e| format!("{e:#}"))?;
    run_episode(&scene, scene.seed, &mut NoObserver).map_err(|e| format!("{e:#}"))
}

/// Between two episodes' readings, the largest differences of a true
/// joint (rad or m), of the seating error vector (tip minus seat, m), and
/// of the stand's lock (its slide or rod length, m, and its rod angle, rad).
fn largest_differences(episode: &Episode, reference: &Episode) -> (f64, f64, f64, f64) {
    episode.contacts.iter().zip(&reference.contacts).fold(
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64),
        |(joint, seating, stand_m, stand_rad), (a, b)| {
            let joint_now = largest_joint_difference(&a.joints_true, &b.joints_true);
            let seating_now = ((a.tip_world_m - a.seat_world_m) - (b.tip_world_m - b.seat_world_m)).norm();
            let stand = |i: usize| (a.stand_true[i] - b.stand_true[i]).abs();
            (
                joint.max(joint_now),
                seating.max(seating_now),
                stand_m.max(stand(0)).max(stand(2)),
                stand_rad.max(stand(1)),
            )
        },
    )
}

/// One table cell: the joint and seating differences against the
/// reference, or why there are none.
fn cell(episode: &Result<Episode, String>, reference: &Result<Episode, String>) -> String {
    match (episode, reference) {
        (Ok(episode), Ok(reference)) => {
            let (joint, seating, _, _) = largest_differences(episode, reference);
            format!("{:.3} µrad, {:.3} µm", joint * 1e6, seating * 1e6)
        }
        (Err(error), _) => format!("not settled: {}", error.replace('|', "/")),
        (Ok(_), Err(error)) => format!("(reference failed: {})", error.replace('|', "/")),
    }
}

/// The reference's balls held off their seat points: how many, and how far
/// (µm), or nothing if none is.
fn held_off_seat(reference: &Result<Episode, String>) -> String {
    let Ok(reference) = reference else {
        return String::new();
    };
    let held: Vec<f64> = reference
        .contacts
        .iter()
        .map(|c| c.seating_error_m() * 1e6)
        .filter(|&seating_um| seating_um > HELD_OFF_SEAT_M * 1e6)
        .collect();
    if held.is_empty() {
        return "0".to_string();
    }
    let (lo, hi) = held.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    format!("{} ({lo:.1}-{hi:.1} µm)", held.len())
}

fn main() {
    let arguments: Vec<String> = std::env::args().skip(1).collect();
    let scenes: Vec<String> = if arguments.is_empty() {
        [
            "scenes/paper-exp1.toml",
            "scenes/paper-exp2.toml",
            "scenes/ur5e-scara-6m.toml",
            "scenes/ur5e-scara-6m-kincal.toml",
        ]
        .map(String::from)
        .to_vec()
    } else {
        arguments
    };
    let steppings = [Stepping::Scene, Stepping::Checked, Stepping::Reference];
    let jobs: Vec<(usize, usize, Stepping)> = (0..scenes.len())
        .flat_map(|s| (0..VARIANTS.len()).flat_map(move |v| steppings.map(|stepping| (s, v, stepping))))
        .collect();
    let episodes: Vec<Result<Episode, String>> = jobs
        .par_iter()
        .map(|&(s, v, stepping)| episode(&scenes[s], VARIANTS[v], stepping))
        .collect();
    for (s, scene) in scenes.iter().enumerate() {
        println!("\n**{scene}**\n");
        println!(
            "| variant | as the scene steps: joint, seating error | most substeps, Gauss-Seidel iterations | with the convergence check | \
             finest step ms | check's last change µrad, µm | the stand's lock, scene against reference µm, µrad | \
             reference's balls held off their seats |"
        );
        println!("|---|---|---|---|---|---|---|---|");
        for (v, variant) in VARIANTS.iter().enumerate() {
            let of = |stepping: Stepping| {
                let index = jobs
                    .iter()
                    .position(|&job| job == (s, v, stepping))
                    .unwrap_or(usize::MAX);
                &episodes[index]
            };
            let name = variant.map_or("(as shipped)".to_string(), |text| format!("`{text}`"));
            let (scene_stepped, checked, reference) =
                (of(Stepping::Scene), of(Stepping::Checked), of(Stepping::Reference));
            let substeps = scene_stepped.as_ref().map_or(String::new(), |e| {
                let most =
                    |of: fn(&basecal::twin::ContactOutcome) -> usize| e.contacts.iter().map(of).max().unwrap_or(0);
                format!("{}, {}", most(|c| c.solver_substeps), most(|c| c.solver_pgs_iterations))
            });
            let (finest, change) = checked.as_ref().map_or((String::new(), String::new()), |e| {
                let finest = e.contacts.iter().map(|c| c.contact_dt_s).fold(f64::INFINITY, f64::min);
                let (joint, tip) = e
                    .contacts
                    .iter()
                    .filter_map(|c| c.convergence_change)
                    .fold((0.0_f64, 0.0_f64), |(j, t), (a, b)| (j.max(a), t.max(b)));
                (
                    format!("{:.3}", finest * 1e3),
                    format!("{:.3}, {:.3}", joint * 1e6, tip * 1e6),
                )
            });
            let stand = match (scene_stepped, reference) {
                (Ok(a), Ok(b)) => {
                    let (_, _, metres, radians) = largest_differences(a, b);
                    format!("{:.3}, {:.3}", metres * 1e6, radians * 1e6)
                }
                _ => String::new(),
            };
            println!(
                "| {name} | {} | {substeps} | {} | {finest} | {change} | {stand} | {} |",
                cell(scene_stepped, reference),
                cell(checked, reference),
                held_off_seat(reference)
            );
        }
    }
}
