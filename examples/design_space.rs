//! Random stand designs across issue 21's ranges, several keys at once
//! (where `convergence_grid` changes one at a time): press force 5-50 N,
//! friction 0-1, lateral stiffness 1000-20 000 N/m, cone half angle
//! 45-65° and teaching error 0.5-2.5 mm, each drawn from a few values by a
//! seeded generator, one episode each at the scene's own stepping. Prints
//! one line per design (settled, simulated time, the largest seating
//! error; or the episode's error) and the count that did not settle.
//!
//! `cargo run --release --no-default-features --example design_space --
//! SCENE.toml [DESIGNS [SEED]]` (default 30 designs, seed 1), from the
//! repository root.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{NoObserver, run_episode};
use rand::SeedableRng;
use rand::prelude::IndexedRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Each key and the values a design draws from.
const KEYS: [(&str, &[&str]); 5] = [
    ("simulation.press_force_n", &["5", "10", "20", "30", "50"]),
    ("stand.cup.friction", &["0", "0.05", "0.15", "0.3", "0.5", "0.8", "1"]),
    (
        "robots.*.press.lateral_stiffness_n_per_m",
        &["1000", "2000", "5000", "10000", "20000"],
    ),
    ("stand.cup.half_angle_deg", &["45", "50", "55", "60", "65"]),
    ("teaching_error_m", &["0.0005", "0.001", "0.002", "0.0025"]),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene_path = args.first().ok_or("usage: design_space SCENE.toml [DESIGNS [SEED]]")?;
    let designs: usize = args.get(1).map_or(Ok(30), |a| a.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(1), |a| a.parse())?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let drawn: Vec<Vec<String>> = (0..designs)
        .map(|_| {
            KEYS.iter()
                .map(|(key, values)| format!("{key}={}", values.choose(&mut rng).unwrap_or(&"")))
                .collect()
        })
        .collect();
    let lines: Vec<(bool, String)> = drawn
        .par_iter()
        .enumerate()
        .map(|(index, texts)| {
            let outcome = (|| -> Result<String, Box<dyn std::error::Error>> {
                let overrides = texts
                    .iter()
                    .map(|t| Override::parse(t))
                    .collect::<Result<Vec<_>, _>>()?;
                let scene = load_scene_with(Path::new(scene_path), &overrides, PlanRanges::Check)?;
                let episode = run_episode(&scene, scene.seed, &mut NoObserver)?;
                let worst_m = episode.contacts.iter().map(|c| c.seating_error_m()).fold(0.0, f64::max);
                Ok(format!(
                    "settled, {:.2} s simulated, seating error up to {:.1} µm",
                    episode.sim_time_s,
                    worst_m * 1e6
                ))
            })();
            match outcome {
                Ok(text) => (true, format!("{index}: {}: {text}", texts.join(" "))),
                Err(error) => (false, format!("{index}: {}: NOT SETTLED: {error}", texts.join(" "))),
            }
        })
        .collect();
    for (_, line) in &lines {
        println!("{line}");
    }
    let failed = lines.iter().filter(|(ok, _)| !ok).count();
    println!("{scene_path}: {failed} of {designs} designs did not settle (seed {seed})");
    Ok(())
}
