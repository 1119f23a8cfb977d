//! What a calibration is worth where the robots work: per robot, how far the
//! solved model (base transform, and with `--calibrate` the identified joint
//! corrections) puts the needle tip, in the reference robot's frame, from
//! where the true (as-built) robot puts it, over random joint configurations
//! within the limits. Parameters the contacts cannot separate from the base
//! (the SCARA's `joint_1` zero against the base yaw) move the base transform
//! but not this error. The reference robot's own base moves (the UR5e's
//! `shoulder_pan_joint` zero turns its whole model frame) do move it, by
//! their angle times the 6 m to the SCARA, so the error is given twice: in
//! the reference's as-built base frame, and in the frame its model implies
//! (`solve::gauge`), which is the frame its controller works in. Physics
//! episodes of the scene, one per seed.
//!
//! `cargo run --release --example tool_prediction -- scenes/ur5e-scara-6m-kincal.toml 5`

use std::path::Path;

use basecal::pose::Pose;
use basecal::readings::Readings;
use basecal::robot::{Chain, KinematicCorrection};
use basecal::solve::kinematics::Calibration;
use basecal::solve::{Method, SolveOptions, gauge, solve_calibrated};
use basecal::twin::{NoObserver, run_episode};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random configurations per robot.
const CONFIGURATIONS: usize = 1000;

/// RMS and largest distance between the solved and the true tip, m: in the
/// reference's as-built frame, then with the true tip taken to the
/// reference's model frame by `model_from_as_built`.
fn tip_errors(
    model: &Chain,
    estimated: (&Pose, &KinematicCorrection),
    truth: (&Pose, &KinematicCorrection),
    model_from_as_built: &Pose,
    rng: &mut ChaCha8Rng,
) -> Result<[(f64, f64); 2], String> {
    let solved = model.corrected(estimated.1);
    let physical = model.corrected(truth.1);
    let (mut sum, mut max) = ([0.0; 2], [0.0f64; 2]);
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
        // Compose the poses (a pose times a bare vector would only turn it).
        let a = (estimated.0 * solved.forward(&q).map_err(|e| e.to_string())?)
            .translation
            .vector;
        let b = (truth.0 * physical.forward(&q).map_err(|e| e.to_string())?)
            .translation
            .vector;
        let b_model = model_from_as_built * nalgebra::Point3::from(b);
        for (i, d) in [(a - b).norm(), (a - b_model.coords).norm()].into_iter().enumerate() {
            sum[i] += d * d;
            max[i] = max[i].max(d);
        }
    }
    let rms = |i: usize| (sum[i] / CONFIGURATIONS as f64).sqrt();
    Ok([(rms(0), max[0]), (rms(1), max[1])])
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
    println!(
        "| seed | calibration | robot | base e_tran mm | base e_tran mm, model frames | tip RMS mm | tip max mm | tip RMS mm, reference model frame | tip max mm, reference model frame |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for seed in scene.seed..scene.seed.saturating_add(seeds) {
        let episode = run_episode(&scene, seed, &mut NoObserver).map_err(|e| e.to_string())?;
        let readings =
            Readings::from_file(&episode.readings, &scene.path, Path::new(".")).map_err(|e| e.to_string())?;
        // Where the reference's model frame lies in its as-built base frame.
        let reference_move = readings
            .robots
            .get(&readings.reference)
            .and_then(Option::as_ref)
            .zip(readings.kinematics_truth.get(&readings.reference))
            .and_then(|(model, as_built)| gauge::base_move(&model.chain, as_built))
            .map_or_else(Pose::identity, |m| m.as_built_from_model);
        let model_from_as_built = reference_move.inverse();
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
                let (estimated_pose, true_pose, base_error_mm, model_error_mm) = if *name == readings.reference {
                    (Pose::identity(), Pose::identity(), "-".to_string(), "-".to_string())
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
                    let model_error = transform
                        .error_model_frames
                        .as_ref()
                        .map_or("-".to_string(), |e| format!("{:.3}", e.error.tran_m * 1e3));
                    (transform.reference_from_robot, *truth, error, model_error)
                };
                let true_correction = readings
                    .kinematics_truth
                    .get(name)
                    .cloned()
                    .unwrap_or_else(|| KinematicCorrection::zeros(dof));
                let [(rms, max), (rms_model, max_model)] = tip_errors(
                    &model.chain,
                    (&estimated_pose, &correction_of(name, dof)),
                    (&true_pose, &true_correction),
                    &model_from_as_built,
                    &mut rng,
                )?;
                println!(
                    "| {seed} | {} | {name} | {base_error_mm} | {model_error_mm} | {:.3} | {:.3} | {:.3} | {:.3} |",
                    calibration.map_or("none", |c| c.name()),
                    rms * 1e3,
                    max * 1e3,
                    rms_model * 1e3,
                    max_model * 1e3
                );
            }
        }
    }
    Ok(())
}
