//! The selection of `basecal plan`: the D-optimal choice of N of a robot's
//! candidates (greedy from empty, then Fedorov exchange).

use indicatif::ProgressBar;
use nalgebra::{DMatrix, Matrix3};

use super::pool::{candidate_pool, information_rows};
use super::{MAX_EXCHANGE_PASSES, MIN_GAIN, Pool, RIDGE, RobotSelection};
use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::solve::kinematics::Calibration;

/// `log det` of a symmetric positive definite matrix (`None` otherwise).
pub(super) fn log_det(matrix: &DMatrix<f64>) -> Option<f64> {
    let cholesky = matrix.clone().cholesky()?;
    let l = cholesky.l_dirty();
    Some((0..matrix.nrows()).map(|i| 2.0 * l[(i, i)].ln()).sum())
}

/// `log det(I₃ + J·M⁻¹·Jᵀ)`: the gain of adding rows `J` to `M` (determinant lemma).
fn gain(rows: &DMatrix<f64>, inverse: &DMatrix<f64>) -> f64 {
    let inner = rows * inverse * rows.transpose();
    let m = Matrix3::identity() + Matrix3::from_fn(|r, c| inner[(r, c)]);
    m.determinant().max(f64::MIN_POSITIVE).ln()
}

/// The information matrix of a plan (with the ridge).
pub(super) fn information(rows: &[DMatrix<f64>], plan: &[usize], columns: usize) -> DMatrix<f64> {
    let mut m = DMatrix::identity(columns, columns) * RIDGE;
    for &i in plan {
        m += rows[i].transpose() * &rows[i];
    }
    m
}

/// The D-optimal choice of `n` of the rows' candidates (not in `excluded`):
/// (chosen indices, log det, swaps, passes).
pub(super) fn select(rows: &[DMatrix<f64>], n: usize, excluded: &[bool]) -> (Vec<usize>, f64, usize, usize) {
    let columns = rows.first().map_or(0, |r| r.ncols());
    let mut chosen: Vec<usize> = Vec::with_capacity(n);
    let mut taken = excluded.to_vec();
    let mut m = information(rows, &[], columns);
    // Greedy start.
    for _ in 0..n {
        let Some(inverse) = m.clone().cholesky().map(|c| c.inverse()) else {
            break;
        };
        let best = (0..rows.len())
            .filter(|i| !taken[*i])
            .map(|i| (i, gain(&rows[i], &inverse)))
            .fold(None, |best: Option<(usize, f64)>, (i, g)| match best {
                Some((_, b)) if b >= g => best,
                _ => Some((i, g)),
            });
        let Some((i, _)) = best else { break };
        taken[i] = true;
        chosen.push(i);
        m += rows[i].transpose() * &rows[i];
    }
    // Fedorov exchange.
    let mut current = log_det(&m).unwrap_or(f64::NEG_INFINITY);
    let mut swaps = 0;
    let mut passes = 0;
    for _ in 0..MAX_EXCHANGE_PASSES {
        passes += 1;
        let mut improved = false;
        for slot in chosen.iter_mut() {
            let out = *slot;
            let without = &m - rows[out].transpose() * &rows[out];
            let (Some(base), Some(inverse)) = (log_det(&without), without.clone().cholesky().map(|c| c.inverse()))
            else {
                continue;
            };
            let best = (0..rows.len())
                .filter(|i| !taken[*i])
                .map(|i| (i, base + gain(&rows[i], &inverse)))
                .fold(None, |best: Option<(usize, f64)>, (i, g)| match best {
                    Some((_, b)) if b >= g => best,
                    _ => Some((i, g)),
                });
            if let Some((i, value)) = best
                && value > current + MIN_GAIN
            {
                taken[out] = excluded[out];
                taken[i] = true;
                *slot = i;
                m = without + rows[i].transpose() * &rows[i];
                current = value;
                swaps += 1;
                improved = true;
            }
        }
        if !improved {
            break;
        }
    }
    (chosen, current, swaps, passes)
}

/// One robot's pool (the candidates passing the design checks) and the `n`
/// of them chosen (greedy, then Fedorov exchange), with its information rows.
pub(super) fn select_robot(
    scene: &Scene,
    robot: usize,
    n: usize,
    calibration: Option<Calibration>,
    progress: &ProgressBar,
) -> Result<(RobotSelection, Pool)> {
    let path = &scene.path;
    let name = &scene.robots[robot].name;
    progress.set_message(format!("checking the candidate contacts of {name} (design checks, IK)"));
    let (candidates, in_reach, slide_step_m) = candidate_pool(scene, robot)?;
    progress.set_message(format!(
        "choosing {n} of {name}'s {} candidates (greedy, Fedorov exchange)",
        candidates.len()
    ));
    if candidates.is_empty() {
        return Err(Error::invalid(
            path,
            format!("robots.{name}"),
            format!("no candidate contact passes the design checks ({in_reach} stand poses within the robot's reach)"),
        ));
    }
    if candidates.len() < n {
        return Err(Error::invalid(
            path,
            "--contacts",
            format!(
                "robot '{name}' has {} candidate contacts passing the design checks, fewer than the {n} asked for",
                candidates.len()
            ),
        ));
    }
    let (rows, held) = information_rows(scene, robot, &candidates, calibration).map_err(|e| {
        Error::invalid(
            path,
            format!("robots.{name}"),
            format!("the candidates' information: {e}"),
        )
    })?;
    let excluded = vec![false; candidates.len()];
    let (chosen, log_det, exchanges, passes) = select(&rows, n, &excluded);
    let selection = RobotSelection {
        robot: name.clone(),
        in_reach,
        slide_step_m,
        columns: rows.first().map_or(0, |r| r.ncols()),
        held,
        chosen,
        log_det,
        random_log_det: f64::NAN,
        exchanges,
        passes,
        candidates,
    };
    Ok((selection, (rows, excluded)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exchange_finds_the_best_pair() {
        // Greedy takes the longest row (1.5, 1.5) first; only the exchange
        // reaches the orthogonal pair.
        let row = |a: f64, b: f64| DMatrix::from_row_slice(3, 2, &[a, b, 0.0, 0.0, 0.0, 0.0]);
        let rows = vec![row(1.5, 1.5), row(2.0, 0.0), row(0.0, 2.0)];
        let (mut chosen, _, _, _) = select(&rows, 2, &[false; 3]);
        chosen.sort_unstable();
        assert_eq!(chosen, vec![1, 2]);
    }
}
