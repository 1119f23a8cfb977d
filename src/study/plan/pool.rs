//! The candidate pool of `basecal plan`: stand poses on a grid within the
//! travel and the robot's reach, each kept if it passes every `design`
//! check of a contact, and their information rows.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::{
    Candidate, HeldParameter, MAX_POOL_PER_ROBOT, MAX_THINNING, ROD_ANGLE_STEP_DEG, ROD_LENGTH_INSET_M, ROD_LENGTHS,
    SLIDE_INSET_M, SLIDE_STEP_M,
};
use crate::error::Result;
use crate::readings::{Contact, Measurement, Readings};
use crate::robot::{Chain, JointKind};
use crate::scene::{PlannedContact, Scene};
use crate::solve::kinematics::{Calibration, identification_jacobian};
use crate::solve::{SolveOptions, observations};
use crate::stand::CupReading;
use crate::study::design::check_contact;
use crate::study::fast::FastModel;

/// An upper bound of the distance from the base to the tip, m: the sum of
/// the segments' origin offsets and the prismatic joints' largest travel.
pub fn reach_bound_m(chain: &Chain) -> f64 {
    let offsets: f64 = chain
        .segments
        .iter()
        .map(|s| s.parent_from_joint.translation.vector.norm())
        .sum();
    let travel: f64 = chain
        .joints
        .iter()
        .filter(|j| j.kind == JointKind::Prismatic)
        .map(|j| j.lower.abs().max(j.upper.abs()))
        .filter(|t| t.is_finite())
        .sum();
    offsets + travel
}

/// Multiples of `step` within `range` (its midpoint if none), rounded to 1e-6.
fn grid(range: [f64; 2], step: f64) -> Vec<f64> {
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let first = (range[0] / step - 1e-9).ceil() as i64;
    let last = (range[1] / step + 1e-9).floor() as i64;
    if last < first || last - first > 100_000 {
        return vec![round((range[0] + range[1]) / 2.0)];
    }
    (first..=last).map(|k| round(k as f64 * step)).collect()
}

/// The rod lengths of the grid, rounded to 1e-6 m.
fn rod_lengths(range: [f64; 2]) -> Vec<f64> {
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let (lo, hi) = (range[0] + ROD_LENGTH_INSET_M, range[1] - ROD_LENGTH_INSET_M);
    if hi <= lo {
        return vec![round((range[0] + range[1]) / 2.0)];
    }
    (0..ROD_LENGTHS)
        .map(|i| round(lo + (hi - lo) * i as f64 / (ROD_LENGTHS - 1) as f64))
        .collect()
}

/// Grid poses of `robot` whose seat point is within its reach, for a rail step.
fn grid_in_reach(scene: &Scene, robot: usize, slide_step_m: f64) -> Vec<PlannedContact> {
    let reach = reach_bound_m(&scene.robots[robot].nominal.chain) + scene.simulation.approach_height_m;
    let angles_deg = grid(
        [
            scene.rod_angle_range_rad[0].to_degrees(),
            scene.rod_angle_range_rad[1].to_degrees(),
        ],
        ROD_ANGLE_STEP_DEG,
    );
    let lengths = rod_lengths(scene.rod_length_range_m);
    let mut poses = Vec::new();
    let travel = [
        scene.rail_travel_m[0] + SLIDE_INSET_M,
        scene.rail_travel_m[1] - SLIDE_INSET_M,
    ];
    for slide_m in grid(travel, slide_step_m) {
        poses.push(CupReading::Slide { slide_m });
        for &angle_deg in &angles_deg {
            for &rod_length_m in &lengths {
                poses.push(CupReading::Rod {
                    slide_m,
                    rod_angle_rad: angle_deg.to_radians(),
                    rod_length_m,
                });
            }
        }
    }
    // The untilted needle, and ± design.plan_needle_tilt_deg about x and y.
    let t = scene.design.plan_needle_tilt_deg.to_radians();
    // Only an arm of 6 or more axes can hold a tilted needle (`needle_joints`).
    let tilts: Vec<[f64; 2]> = if t > 0.0 && scene.robots[robot].nominal.chain.dof() >= 6 {
        vec![[0.0, 0.0], [t, 0.0], [-t, 0.0], [0.0, t], [0.0, -t]]
    } else {
        vec![[0.0, 0.0]]
    };
    poses
        .into_iter()
        .filter(|reading| scene.seat_in_base(robot, reading).0.norm() <= reach)
        .flat_map(|reading| {
            tilts.iter().map(move |&needle_tilt_rad| PlannedContact {
                robot,
                reading,
                needle_tilt_rad,
            })
        })
        .collect()
}

/// Every candidate of `robot` passing the design checks, the grid poses
/// within reach, and the rail step used.
pub fn candidate_pool(scene: &Scene, robot: usize) -> Result<(Vec<Candidate>, usize, f64)> {
    let mut step = SLIDE_STEP_M;
    let mut poses = grid_in_reach(scene, robot, step);
    for _ in 0..MAX_THINNING {
        if poses.len() <= MAX_POOL_PER_ROBOT {
            break;
        }
        step *= 2.0;
        poses = grid_in_reach(scene, robot, step);
    }
    poses.truncate(MAX_POOL_PER_ROBOT);
    let in_reach = poses.len();
    let home = &scene.robots[robot].home_joints;
    let checked: Vec<Result<Option<Candidate>>> = poses
        .par_iter()
        .map(|planned| {
            let found = check_contact(scene, planned, "candidate", home)?;
            Ok(match (found.passed() && found.reachable, found.seat_joints) {
                (true, Some(seat_joints)) => Some(Candidate {
                    planned: *planned,
                    seat_joints,
                }),
                _ => None,
            })
        })
        .collect();
    let mut candidates = Vec::new();
    for c in checked {
        candidates.extend(c?);
    }
    Ok((candidates, in_reach, step))
}

/// Each candidate's three whitened rows over the pose and the parameters
/// the whole pool identifies, columns scaled to a mean square of 1 per
/// contact; with the number of columns and the held parameters.
pub(super) fn information_rows(
    scene: &Scene,
    robot: usize,
    candidates: &[Candidate],
    calibration: Option<Calibration>,
) -> Result<(Vec<DMatrix<f64>>, Vec<HeldParameter>)> {
    let readings = candidate_readings(scene, &candidates.iter().collect::<Vec<_>>())?;
    let name = scene.robots[robot].name.clone();
    let nominal = observations(&readings, &name)?;
    let jacobian = identification_jacobian(&readings, &name, &nominal, &SolveOptions::default(), calibration)?;
    let mut columns: Vec<usize> = (0..jacobian.n_pose).collect();
    columns.extend(jacobian.identified.iter().map(|k| jacobian.n_pose + k));
    let scale = (candidates.len() as f64).sqrt();
    let rows = (0..candidates.len())
        .map(|i| {
            DMatrix::from_fn(3, columns.len(), |r, c| {
                jacobian.scaled[(3 * i + r, columns[c])] * scale
            })
        })
        .collect();
    Ok((rows, jacobian.held))
}

/// Exact readings of candidates: the stand poses and the pool's joints
/// (nominal IK from home, as the twin poses each contact).
pub(super) fn candidate_readings(scene: &Scene, candidates: &[&Candidate]) -> Result<Readings> {
    let mut empty = scene.clone();
    empty.contacts.clear();
    let mut readings = FastModel::new(&empty)?.template();
    readings.contacts = candidates
        .iter()
        .map(|c| Contact {
            robot: scene.robots[c.planned.robot].name.clone(),
            reading: c.planned.reading,
            measurement: Measurement::Joints(c.seat_joints.clone()),
        })
        .collect();
    Ok(readings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_stay_within_their_ranges() {
        assert_eq!(grid([-0.1, 0.1], 0.05), vec![-0.1, -0.05, 0.0, 0.05, 0.1]);
        assert_eq!(grid([0.01, 0.02], 0.05), vec![0.015]);
        let angles = grid([-170.0, 170.0], 20.0);
        assert_eq!(angles.first(), Some(&-160.0));
        assert_eq!(angles.len(), 17);
        assert_eq!(rod_lengths([0.2, 0.8]), vec![0.21, 0.355, 0.5, 0.645, 0.79]);
    }
}
