//! `ml`'s predicted accuracy of a plan, and of the random comparison plans.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::order::file_order;
use super::pool::candidate_readings;
use super::select::{information, log_det};
use super::{Accuracy, CalibrationFigures, Candidate, Pool, RANDOM_PLANS, RandomAccuracy, RobotSelection};
use crate::error::Result;
use crate::readings::Readings;
use crate::scene::{PlannedContact, Scene};
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, SolveOptions, solve_calibrated};
use crate::study::budget::predicted_rms;

/// `ml`'s prediction from exact readings.
pub fn predict(readings: &Readings, calibration: Option<Calibration>) -> Result<Accuracy> {
    let solution = solve_calibrated(readings, Method::Ml, &SolveOptions::default(), calibration)?;
    Ok(Accuracy {
        located: solution
            .transforms
            .iter()
            .map(|t| {
                let (tran, rot) = predicted_rms(t);
                (t.robot.clone(), tran, rot)
            })
            .collect(),
        calibration: solution
            .kinematics
            .iter()
            .map(|k| CalibrationFigures {
                robot: k.robot.clone(),
                identified: k.parameters.iter().filter(|p| p.identified).count(),
                held: k.parameters.iter().filter(|p| !p.identified).count(),
                condition_number: k.condition_number,
            })
            .collect(),
    })
}

/// [`RANDOM_PLANS`] random plans of the same size from the same pools
/// (seeded by `seed`): their mean predicted accuracy (each selection's
/// `random_log_det` set) and the first one's contacts in file order.
pub(super) fn random_plans(
    scene: &Scene,
    counts: &[usize],
    selections: &mut [RobotSelection],
    all_rows: &[Pool],
    accuracy: &Accuracy,
    calibration: Option<Calibration>,
    seed: u64,
) -> (RandomAccuracy, Vec<PlannedContact>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut random_log_det = vec![0.0; selections.len()];
    let mut sums: Vec<(String, f64, f64)> = accuracy.located.iter().map(|(n, _, _)| (n.clone(), 0.0, 0.0)).collect();
    let mut calibration_sums: Vec<(String, f64, f64, f64)> = accuracy
        .calibration
        .iter()
        .map(|c| (c.robot.clone(), 0.0, 0.0, 0.0))
        .collect();
    let (mut solved, mut failed, mut first_failure) = (0, 0, None);
    let mut first_random = Vec::new();
    for _ in 0..RANDOM_PLANS {
        let mut contacts: Vec<&Candidate> = Vec::new();
        for (robot, selection) in selections.iter().enumerate() {
            let draw = rand::seq::index::sample(&mut rng, selection.candidates.len(), counts[robot]).into_vec();
            let n_columns = selection.columns;
            random_log_det[robot] += log_det(&information(&all_rows[robot].0, &draw, n_columns)).unwrap_or(f64::NAN);
            contacts.extend(draw.iter().map(|&i| &selection.candidates[i]));
        }
        if first_random.is_empty() {
            first_random = contacts.iter().map(|c| c.planned).collect();
            first_random.sort_by(file_order);
        }
        match candidate_readings(scene, &contacts).and_then(|r| predict(&r, calibration)) {
            Ok(random) => {
                solved += 1;
                for (sum, (_, tran, rot)) in sums.iter_mut().zip(&random.located) {
                    sum.1 += tran;
                    sum.2 += rot;
                }
                for (sum, c) in calibration_sums.iter_mut().zip(&random.calibration) {
                    sum.1 += c.identified as f64;
                    sum.2 += c.held as f64;
                    sum.3 += c.condition_number;
                }
            }
            Err(error) => {
                failed += 1;
                first_failure.get_or_insert_with(|| error.to_string());
            }
        }
    }
    for (selection, sum) in selections.iter_mut().zip(random_log_det) {
        selection.random_log_det = sum / RANDOM_PLANS as f64;
    }
    let mean = |v: f64| v / solved.max(1) as f64;
    let random = RandomAccuracy {
        located: sums.into_iter().map(|(n, t, r)| (n, mean(t), mean(r))).collect(),
        calibration: calibration_sums
            .into_iter()
            .map(|(n, i, h, c)| (n, mean(i), mean(h), mean(c)))
            .collect(),
        solved,
        failed,
        first_failure,
    };
    (random, first_random)
}
