//! Seating error and contact force of every shipped scene's episode against
//! the contact solver's iterations (1, 2, 4, 8) and the time step (1 ms,
//! 0.5 ms), as a Markdown table; the last columns compare each contact's
//! seated tip with the converged one (8 iterations, 0.5 ms).
//!
//! `cargo run --release --example seating_convergence`, from the repository root.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{Episode, NoObserver, run_episode};

fn episode(scene: &str, iterations: usize, dt_s: f64) -> anyhow::Result<Episode> {
    let overrides = [
        Override::parse(&format!("simulation.solver_iterations={iterations}")).map_err(anyhow::Error::msg)?,
        Override::parse(&format!("simulation.dt_s={dt_s}")).map_err(anyhow::Error::msg)?,
    ];
    let scene = load_scene_with(Path::new(scene), &overrides, PlanRanges::Check)?;
    Ok(run_episode(&scene, scene.seed, &mut NoObserver)?)
}

fn main() -> anyhow::Result<()> {
    let scenes = [
        "scenes/paper-exp1.toml",
        "scenes/paper-exp2.toml",
        "scenes/ur5e-scara-6m.toml",
    ];
    let settings = [
        (1, 1e-3),
        (2, 1e-3),
        (4, 1e-3),
        (8, 1e-3),
        (1, 5e-4),
        (2, 5e-4),
        (4, 5e-4),
        (8, 5e-4),
    ];
    println!(
        "| scene | iterations | dt ms | max seating µm | mean force N | max tip change vs converged µm | max joint change vs converged µrad |"
    );
    println!("|---|---|---|---|---|---|---|");
    for scene in scenes {
        let converged = episode(scene, 8, 5e-4)?;
        for (iterations, dt_s) in settings {
            let name = Path::new(scene)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            match episode(scene, iterations, dt_s) {
                Ok(run) => {
                    let seating = run.contacts.iter().map(|c| c.seating_error_m()).fold(0.0, f64::max);
                    let force = run.contacts.iter().map(|c| c.contact_force_n).sum::<f64>() / run.contacts.len() as f64;
                    let tip_change = run
                        .contacts
                        .iter()
                        .zip(&converged.contacts)
                        .map(|(a, b)| (a.tip_world_m - b.tip_world_m).norm())
                        .fold(0.0, f64::max);
                    let joint_change = run
                        .contacts
                        .iter()
                        .zip(&converged.contacts)
                        .flat_map(|(a, b)| a.joints_true.iter().zip(&b.joints_true).map(|(x, y)| (x - y).abs()))
                        .fold(0.0, f64::max);
                    println!(
                        "| {name} | {iterations} | {} | {:.2} | {force:.2} | {:.2} | {:.2} |",
                        dt_s * 1e3,
                        seating * 1e6,
                        tip_change * 1e6,
                        joint_change * 1e6
                    );
                }
                Err(error) => println!("| {name} | {iterations} | {} | failed: {error} | | | |", dt_s * 1e3),
            }
        }
    }
    Ok(())
}
