//! What a calibration is worth where the robots work: per robot, how far the
//! solved model (base transform, and with `--calibrate` the identified joint
//! corrections) puts the needle tip, in the reference robot's frame, from
//! where the true (as-built) robot puts it, over random joint configurations
//! within the limits. Parameters the contacts cannot separate from the base
//! (the SCARA's `joint_1` zero against the base yaw) move the base transform
//! but not this error. Physics episodes of the scene, one per seed.
//!
//! `cargo run --release --example tool_prediction -- scenes/ur5e-scara-6m-kincal.toml 5`

use std::path::Path;

use basecal::pose::Pose;
use basecal::readings::Readings;
use basecal::robot::{Chain, KinematicCorrection};
use basecal::solve::kinematics::Calibration;
use basecal::solve::{Method, SolveOptions, solve_calibrated};
use basecal::twin::{NoObserver, run_episode};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random configurations per robot.
const CONFIGURATIONS: usize = 1000;

/// RMS and largest distance between the solved and the true tip, m.
fn tip_errors(
    model: &Chain,
    estimated: (&Pose, &KinematicCorrection),
    truth: (&Pose, &KinematicCorrection),
    rng: &mut ChaCha8Rng,
) -> Result<(f64, f64), String> {
    let solved = model.corrected(estimated.1);
    let physical = model.corrected(truth.1);
    let (mut sum, mut max) = (0.0, 0.0f64);
    for _ in 0..CONFIGURATIONS {
        let q: Vec<f64> = model
            .joints
            .iter()
            .map(|joint| {
                let (low, high) = (
                    joint.lower.max(-std::f64::consts::PI),
                    joint.upper.min(std::f64::consts::PI),
                );
                rng.random_range(low..=high)
            })
            .collect();
        let a = estimated.0 * solved.forward(&q).map_err(|e| e.to_string())?.translation.vector;
        let b = truth.0 * physical.forward(&q).map_err(|e| e.to_string())?.translation.vector;
        let d = (a - b).norm();
        sum += d * d;
        max = max.max(d);
    }
    Ok(((sum / CONFIGURATIONS as f64).sqrt(), max))
}

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let scene_path = args
        .next()
        .unwrap_or_else(|| "scenes/ur5e-scara-6m-kincal.toml".to_string());
    let seeds: u64 = args
        .next()
        .map_or(Ok(5), |s| s.parse().map_err(|e| format!("{s}: {e}")))?;
    if !(1..=1000).contains(&seeds) {
        return Err(format!("seeds: {seeds} is outside [1, 1000]"));
    }
    let scene = basecal::scene::load_scene(Path::new(&scene_path)).map_err(|e| e.to_string())?;
    println!("| seed | calibration | robot | base e_tran mm | tip RMS mm | tip max mm |");
    println!("|---|---|---|---|---|---|");
    for seed in scene.seed..scene.seed.saturating_add(seeds) {
        let episode = run_episode(&scene, seed, &mut NoObserver).map_err(|e| e.to_string())?;
        let readings =
            Readings::from_file(&episode.readings, &scene.path, Path::new(".")).map_err(|e| e.to_string())?;
        for calibration in [None, Some(Calibration::Offsets), Some(Calibration::OffsetsAndLengths)] {
            let solution = solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), calibration)
                .map_err(|e| e.to_string())?;
            let correction_of = |robot: &str, dof: usize| {
                solution
                    .kinematics
                    .iter()
                    .find(|k| k.robot == robot)
                    .map_or_else(|| KinematicCorrection::zeros(dof), |k| k.correction.clone())
            };
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for (name, model) in &readings.robots {
                let Some(model) = model else { continue };
                let dof = model.chain.dof();
                let (estimated_pose, true_pose, base_error_mm) = if *name == readings.reference {
                    (Pose::identity(), Pose::identity(), "-".to_string())
                } else {
                    let transform = solution
                        .transforms
                        .iter()
                        .find(|t| t.robot == *name)
                        .ok_or("no transform")?;
                    let truth = readings
                        .truth
                        .get(name)
                        .ok_or_else(|| format!("the readings carry no truth for {name}"))?;
                    let error = transform
                        .error
                        .map_or("-".to_string(), |e| format!("{:.3}", e.tran_m * 1e3));
                    (transform.reference_from_robot, *truth, error)
                };
                let true_correction = readings
                    .kinematics_truth
                    .get(name)
                    .cloned()
                    .unwrap_or_else(|| KinematicCorrection::zeros(dof));
                let (rms, max) = tip_errors(
                    &model.chain,
                    (&estimated_pose, &correction_of(name, dof)),
                    (&true_pose, &true_correction),
                    &mut rng,
                )?;
                println!(
                    "| {seed} | {} | {name} | {base_error_mm} | {:.3} | {:.3} |",
                    calibration.map_or("none", |c| c.name()),
                    rms * 1e3,
                    max * 1e3
                );
            }
        }
    }
    Ok(())
}
