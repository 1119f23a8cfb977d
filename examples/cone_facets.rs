//! How many facets the cone cups need: the ball-in-cone cases of
//! `tests/behaviour/ball_in_cone.rs` where the ball rests off the axis
//! (friction, a stiff lateral spring; paper-exp1's arm6, first contact)
//! for each facet count given, and each case's offset against the
//! finest count.
//!
//! `cargo run --release --example cone_facets -- 16 24 48 96`

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{NoObserver, run_episode};

/// (half angle °, μ, k N/m, F N, e0 mm): the cases that rest off the axis.
const CASES: [(f64, f64, f64, f64, f64); 6] = [
    (45.0, 0.05, 20000.0, 5.0, 2.0),
    (45.0, 0.3, 20000.0, 5.0, 2.0),
    (45.0, 0.05, 20000.0, 20.0, 2.0),
    (45.0, 0.3, 20000.0, 20.0, 2.0),
    (70.0, 0.5, 2000.0, 20.0, 1.0),
    (70.0, 1.0, 20000.0, 5.0, 2.0),
];

/// The ball's rest offset from the cup axis, m, with `segments` facets.
fn rest_offset_m(case: (f64, f64, f64, f64, f64), segments: usize) -> Result<f64, String> {
    let (half_angle, friction, stiffness, force, e0_mm) = case;
    let overrides = [
        format!("stand.cup.half_angle_deg={half_angle}"),
        format!("stand.cup.friction={friction}"),
        format!("robots.*.press.lateral_stiffness_n_per_m={stiffness}"),
        format!("simulation.press_force_n={force}"),
        format!("teaching_error_m={}", e0_mm * 1e-3),
        format!("stand.cup.segments={segments}"),
        "simulation.watchdog_s=30".to_string(),
        // Overdamped across the axis, as in the test: the ball slides in
        // without overshoot, so the counts compare geometry, not dynamics.
        "robots.arm6.press.lateral_damping_n_s_per_m=3000".to_string(),
    ]
    .iter()
    .map(|text| Override::parse(text))
    .collect::<Result<Vec<_>, _>>()?;
    let mut scene = load_scene_with(Path::new("scenes/paper-exp1.toml"), &overrides, PlanRanges::Check)
        .map_err(|e| e.to_string())?;
    // Only the first contact is looked at.
    scene.contacts.truncate(1);
    let episode = run_episode(&scene, scene.seed, &mut NoObserver).map_err(|e| e.to_string())?;
    let contact = episode.contacts.first().ok_or("no contact")?;
    let axis = scene.world_from_stand.rotation * nalgebra::Vector3::z();
    let offset = contact.tip_world_m - contact.seat_world_m;
    Ok((offset - axis * axis.dot(&offset)).norm())
}

fn main() -> Result<(), String> {
    let mut counts: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse::<usize>().map_err(|e| format!("{a}: {e}")))
        .collect::<Result<_, _>>()?;
    if counts.is_empty() {
        counts = vec![16, 24, 48, 96];
    }
    let finest = counts.iter().copied().max().unwrap_or(96);
    println!(
        "| half angle ° | μ | k N/m | F N | e0 mm | {} | largest change vs {finest} µm |",
        counts
            .iter()
            .map(|n| format!("{n} facets mm"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!("|---|---|---|---|---|{}---|", "---|".repeat(counts.len()));
    for case in CASES {
        let offsets = counts
            .iter()
            .map(|&n| rest_offset_m(case, n))
            .collect::<Result<Vec<_>, _>>()?;
        let reference = counts
            .iter()
            .zip(&offsets)
            .find(|(n, _)| **n == finest)
            .map_or(0.0, |(_, o)| *o);
        let worst = offsets.iter().map(|o| (o - reference).abs()).fold(0.0, f64::max);
        let (half_angle, friction, stiffness, force, e0_mm) = case;
        println!(
            "| {half_angle} | {friction} | {stiffness} | {force} | {e0_mm} | {} | {:.1} |",
            offsets
                .iter()
                .map(|o| format!("{:.4}", o * 1e3))
                .collect::<Vec<_>>()
                .join(" | "),
            worst * 1e6
        );
    }
    Ok(())
}
