//! Issue 21's convergence grid: each shipped scene as shipped and with one
//! key changed (press force 5 and 50 N, friction 0 and 1, lateral
//! stiffness ×0.5 and ×10 of 2000 N/m, cone half angle 55 and 65°,
//! teaching error 2.5 mm), each episode against the same episode at 8
//! substeps of 0.25 ms (the converged reference). Per variant: whether every
//! contact settled, the largest difference of a true joint (µrad, or µm for
//! a prismatic joint) and of the true tip (µm) at a reading, and the most
//! contact substeps the settle raised itself to. Markdown, one table per
//! scene; the episodes run in parallel (rayon).
//!
//! `cargo run --release --example convergence_grid [-- SCENE.toml ...]`
//! (default: the four shipped scenes), from the repository root.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{Episode, NoObserver, run_episode};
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

/// The converged reference: 8 substeps of 0.25 ms near the cups.
const REFERENCE: [&str; 4] = [
    "simulation.solver_iterations=8",
    "simulation.max_solver_iterations=8",
    "simulation.dt_s=0.00025",
    "simulation.free_motion_dt_s=0.001",
];

fn episode(scene: &str, variant: Option<&str>, reference: bool) -> Result<Episode, String> {
    let mut texts: Vec<&str> = variant.into_iter().collect();
    if reference {
        texts.extend(REFERENCE);
    }
    let overrides = texts
        .iter()
        .map(|text| Override::parse(text))
        .collect::<Result<Vec<_>, _>>()?;
    let scene = load_scene_with(Path::new(scene), &overrides, PlanRanges::Check).map_err(|e| format!("{e:#}"))?;
    run_episode(&scene, scene.seed, &mut NoObserver).map_err(|e| format!("{e:#}"))
}

/// The largest joint and tip differences between two episodes' readings.
fn largest_differences(episode: &Episode, reference: &Episode) -> (f64, f64) {
    episode
        .contacts
        .iter()
        .zip(&reference.contacts)
        .fold((0.0_f64, 0.0_f64), |(joint, tip), (a, b)| {
            let joint_now = a
                .joints_true
                .iter()
                .zip(&b.joints_true)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            (joint.max(joint_now), tip.max((a.tip_world_m - b.tip_world_m).norm()))
        })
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
    let jobs: Vec<(usize, usize, bool)> = (0..scenes.len())
        .flat_map(|s| (0..VARIANTS.len()).flat_map(move |v| [(s, v, false), (s, v, true)]))
        .collect();
    let episodes: Vec<Result<Episode, String>> = jobs
        .par_iter()
        .map(|&(s, v, reference)| episode(&scenes[s], VARIANTS[v], reference))
        .collect();
    for (s, scene) in scenes.iter().enumerate() {
        println!("\n**{scene}**\n");
        println!("| variant | settled | largest joint difference µrad | largest tip difference µm | most substeps |");
        println!("|---|---|---|---|---|");
        for (v, variant) in VARIANTS.iter().enumerate() {
            let index = |reference: bool| {
                jobs.iter()
                    .position(|&job| job == (s, v, reference))
                    .unwrap_or(usize::MAX)
            };
            let name = variant.map_or("(as shipped)".to_string(), |text| format!("`{text}`"));
            match (&episodes[index(false)], &episodes[index(true)]) {
                (Ok(episode), Ok(reference)) => {
                    let (joint, tip) = largest_differences(episode, reference);
                    let substeps = episode.contacts.iter().map(|c| c.solver_substeps).max().unwrap_or(0);
                    println!("| {name} | yes | {:.3} | {:.3} | {substeps} |", joint * 1e6, tip * 1e6);
                }
                (Err(error), _) => println!("| {name} | no: {} | | | |", error.replace('|', "/")),
                (Ok(_), Err(error)) => {
                    println!("| {name} | yes (reference failed: {}) | | | |", error.replace('|', "/"))
                }
            }
        }
    }
}
