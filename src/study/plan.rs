//! `basecal plan`: chooses the contacts of a calibration episode.
//!
//! Candidate pool, per robot: stand poses on a grid within the scene's
//! travel (rail slide every [`SLIDE_STEP_M`] at least [`SLIDE_INSET_M`]
//! from the end stops, rod angle every [`ROD_ANGLE_STEP_DEG`],
//! [`ROD_LENGTHS`] rod lengths; the slide cup at every slide), each posed
//! with the nominal model's IK from the robot's home joints and kept only if
//! it passes every `basecal design` check of a
//! contact ([`super::design::check_contact`]: reach with joint margins,
//! distance from singularity, arm–stand clearance). Seat points beyond the
//! chain's reach are dropped before the IK; the slide step doubles until a
//! robot has at most [`MAX_POOL_PER_ROBOT`] poses in reach.
//!
//! Selection, per robot: the N contacts that maximise `log det` of the
//! information matrix of the robot's parameters (its `robot_from_stand`
//! pose and, with `--calibrate`, the kinematic parameters the whole pool
//! identifies), built from the scaled, whitened identification Jacobian of
//! [`crate::solve::kinematics::identification_jacobian`] (each contact's
//! three rows are independent, so the information of a plan is a sum).
//! Greedy from an empty plan (a ridge of [`RIDGE`] keeps the matrix
//! invertible before the plan has full rank), then Fedorov exchange: each
//! chosen contact is swapped for the pool candidate that raises `log det`
//! most, while any swap does, for at most [`MAX_EXCHANGE_PASSES`] passes.
//! Deterministic; the seed drives only the random comparison plans. The
//! plan in file order is then checked as `basecal design` checks a scene
//! (each robot's IK from its previous contact, and the stand moves between
//! the contacts rehearsed in physics with the arms at home,
//! [`crate::twin::rehearse_stand_moves`]): a contact whose stand move makes
//! an arm overlap the stand is first swapped with a later one of its robot
//! ([`MAX_ORDER_REHEARSALS`]); the contacts that still fail are dropped from
//! the pool and the selection redone, at most [`MAX_REPAIRS`] times.
//!
//! Prediction: `ml`'s own covariance at the plan's exact fast readings
//! (the nominal robots, [`super::fast::FastModel`]) → RMS `e_tran` and
//! `e_rot` of every `reference_from_robot`, next to the mean over
//! [`RANDOM_PLANS`] seeded random plans of the same size from the same pool.

use crate::problem::{Problem, problem};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{DMatrix, Matrix3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::budget::{located, predicted_rms};
use super::design::check_contact;
use super::fast::{FAST_LABEL, FastModel};
use super::overrides::{Override, load_scene_with};
use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::readings::{Contact, Measurement, Readings};
use crate::robot::{Chain, JointKind};
use crate::scene::{PlanRanges, PlannedContact, Scene};
use crate::solve::kinematics::{Calibration, identification_jacobian};
use crate::solve::{Method, SolveOptions, observations, solve_calibrated};
use crate::stand::CupReading;

/// The most contacts per robot a plan may have.
pub const MAX_CONTACTS: usize = 200;
/// The most grid poses within reach per robot (the slide step doubles until they fit).
pub const MAX_POOL_PER_ROBOT: usize = 3000;
/// Random plans the chosen plan is compared with.
pub const RANDOM_PLANS: usize = 20;
/// Most passes of the exchange refinement over the chosen contacts.
pub const MAX_EXCHANGE_PASSES: usize = 20;
/// Rail grid step before any thinning, m.
pub const SLIDE_STEP_M: f64 = 0.05;
/// Rod angle grid step, degrees.
pub const ROD_ANGLE_STEP_DEG: f64 = 20.0;
/// Rod lengths on the grid, evenly spaced [`ROD_LENGTH_INSET_M`] inside the range.
pub const ROD_LENGTHS: usize = 5;
/// The grid's rod lengths stay this far inside the rod's range, m.
pub const ROD_LENGTH_INSET_M: f64 = 0.01;
/// The grid's slides stay this far inside the rail travel, m: the stand
/// drives its physical slide to where the laser reads the planned one, which
/// a laser off the rail's line puts a few µm further out (`basecal run`
/// refuses a slide past the end stop).
pub const SLIDE_INSET_M: f64 = 0.01;
/// Ridge added to the (unit-scaled) information matrix: `log det` stays
/// finite before a plan has full rank, so the greedy start first adds rank.
pub const RIDGE: f64 = 1e-8;
/// Times the slide step may double to bound the pool.
const MAX_THINNING: usize = 12;
/// Rounds of dropping candidates that fail `design` in the plan's order.
pub const MAX_REPAIRS: usize = 10;
/// Most stand-move rehearsals one reordering of the plan may take.
pub const MAX_ORDER_REHEARSALS: usize = 60;
/// A `log det` gain below this does not count as an improvement.
const MIN_GAIN: f64 = 1e-9;

/// What `basecal plan` is asked.
#[derive(Debug, Clone)]
pub struct PlanSpec {
    /// The scene file.
    pub scene_path: PathBuf,
    /// `--set` changes.
    pub overrides: Vec<Override>,
    /// Contacts per robot: one count for every robot, or one per robot in scene order.
    pub contacts: Vec<usize>,
    /// `--calibrate`: the kinematic parameters `ml` fits besides each pose.
    pub calibration: Option<Calibration>,
    /// Seed of the random comparison plans (default: the scene's).
    pub seed: Option<u64>,
}

/// `--contacts`: one count for every robot, or one per robot in scene order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ContactCounts(pub Vec<usize>);

impl ContactCounts {
    /// Parses `N` or `N1,N2,...`, each in `[1, MAX_CONTACTS]`.
    pub fn parse(text: &str) -> std::result::Result<ContactCounts, Problem> {
        let counts = text
            .split(',')
            .map(|part| {
                let part = part.trim();
                let n: usize = part
                    .parse()
                    .map_err(|_| format!("'{}' is not a count", crate::names::text_escape(part)))?;
                if (1..=MAX_CONTACTS).contains(&n) {
                    Ok(n)
                } else {
                    Err(problem!("{n} is outside [1, {MAX_CONTACTS}]"))
                }
            })
            .collect::<std::result::Result<Vec<usize>, Problem>>()?;
        Ok(ContactCounts(counts))
    }
}

/// A kinematic parameter held at 0, and why.
pub type HeldParameter = (String, String);

/// Where `basecal plan` writes.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlanOutputs<'a> {
    /// The plan's `[[contacts]]` (none: after the report on stdout).
    pub plan: Option<&'a Path>,
    /// The first random comparison plan's `[[contacts]]`.
    pub random: Option<&'a Path>,
    /// Replace existing files.
    pub overwrite: bool,
}

/// A candidate contact that passes every design check.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The robot and the stand pose.
    pub planned: PlannedContact,
    /// The nominal IK's joints with the needle on the seat point (from home), rad or m.
    pub seat_joints: Vec<f64>,
}

/// One robot's pool and selection.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSelection {
    /// The robot's name.
    pub robot: String,
    /// Grid poses whose seat point is within the chain's reach.
    pub in_reach: usize,
    /// Rail step of the grid after thinning, m.
    pub slide_step_m: f64,
    /// Candidates passing every design check.
    pub candidates: Vec<Candidate>,
    /// Columns of the information matrix (pose and identified parameters).
    pub columns: usize,
    /// Kinematic parameters the whole pool does not identify (name, reason).
    pub held: Vec<HeldParameter>,
    /// The chosen candidates (indices into `candidates`).
    pub chosen: Vec<usize>,
    /// `log det` of the chosen plan's information matrix (unit-scaled columns, with the ridge).
    pub log_det: f64,
    /// Mean `log det` of the random plans.
    pub random_log_det: f64,
    /// Swaps made by the exchange refinement.
    pub exchanges: usize,
    /// Exchange passes run.
    pub passes: usize,
}

/// A robot's calibration as `ml --calibrate` makes it from a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationFigures {
    /// The robot.
    pub robot: String,
    /// Kinematic parameters identified.
    pub identified: usize,
    /// Kinematic parameters held at 0.
    pub held: usize,
    /// Condition number of the scaled identification Jacobian.
    pub condition_number: f64,
}

/// `ml`'s predicted accuracy of a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Accuracy {
    /// Per located robot: (name, RMS `e_tran` mm, RMS `e_rot` mrad).
    pub located: Vec<(String, f64, f64)>,
    /// With `--calibrate`: per robot.
    pub calibration: Vec<CalibrationFigures>,
}

/// The random plans' accuracy.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomAccuracy {
    /// Per located robot: (name, mean RMS `e_tran` mm, mean RMS `e_rot` mrad) over the solved plans.
    pub located: Vec<(String, f64, f64)>,
    /// With `--calibrate`: per robot the mean identified and held counts and the mean condition number.
    pub calibration: Vec<(String, f64, f64, f64)>,
    /// Random plans solved.
    pub solved: usize,
    /// Random plans `ml` could not solve.
    pub failed: usize,
    /// The first failure.
    pub first_failure: Option<String>,
}

/// A plan: the selections, the planned contacts and their predicted accuracy.
#[derive(Debug)]
pub struct Plan {
    /// The scene with the plan as its contacts.
    pub scene: Scene,
    /// Per robot, in scene order.
    pub selections: Vec<RobotSelection>,
    /// The plan's prediction.
    pub accuracy: Accuracy,
    /// The prediction of the scene's own contacts (posed as `--fast` poses
    /// them), or why there is none.
    pub current: std::result::Result<Accuracy, crate::Error>,
    /// The random plans' mean prediction.
    pub random: RandomAccuracy,
    /// The first random plan's contacts, in file order.
    pub first_random: Vec<PlannedContact>,
    /// The seed of the random plans.
    pub seed: u64,
    /// The calibration the plan is made for.
    pub calibration: Option<Calibration>,
    /// Contacts whose IK from the previous contact (as `run`, `design` and
    /// `--fast` pose them) lands on other joints than the pool's IK from home.
    pub other_branch: usize,
}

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
fn information_rows(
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

/// `log det` of a symmetric positive definite matrix (`None` otherwise).
fn log_det(matrix: &DMatrix<f64>) -> Option<f64> {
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
fn information(rows: &[DMatrix<f64>], plan: &[usize], columns: usize) -> DMatrix<f64> {
    let mut m = DMatrix::identity(columns, columns) * RIDGE;
    for &i in plan {
        m += rows[i].transpose() * &rows[i];
    }
    m
}

/// The D-optimal choice of `n` of the rows' candidates (not in `excluded`):
/// (chosen indices, log det, swaps, passes).
fn select(rows: &[DMatrix<f64>], n: usize, excluded: &[bool]) -> (Vec<usize>, f64, usize, usize) {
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

/// The plan's file order: robot by robot, the slide cup first, then by
/// slide, rod angle and rod length.
fn file_order(a: &PlannedContact, b: &PlannedContact) -> std::cmp::Ordering {
    let cup = |c: &PlannedContact| match c.reading {
        CupReading::Slide { .. } => 0,
        CupReading::Rod { .. } => 1,
    };
    // The sort key: the slide cup has no rod coordinates (0 sorts them equal).
    let key = |c: &PlannedContact| match c.reading {
        CupReading::Slide { slide_m } => [slide_m, 0.0, 0.0],
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => [slide_m, rod_angle_rad, rod_length_m],
    };
    let (ca, cb) = (key(a), key(b));
    (a.robot, cup(a))
        .cmp(&(b.robot, cup(b)))
        .then(ca[0].total_cmp(&cb[0]))
        .then(ca[1].total_cmp(&cb[1]))
        .then(ca[2].total_cmp(&cb[2]))
}

/// Exact readings of candidates: the stand poses and the pool's joints
/// (nominal IK from home, as the twin poses each contact).
fn candidate_readings(scene: &Scene, candidates: &[&Candidate]) -> Result<Readings> {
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

/// Reorders `contacts` (each with its pool joints) so that no stand move
/// between them makes an arm overlap the stand: the first contact whose move
/// does is swapped with a later contact of the same robot, the first swap
/// that moves the first overlap later is kept, and so on, within
/// [`MAX_ORDER_REHEARSALS`] rehearsals. Where no swap helps the order stays,
/// and the repair rounds replace the contact.
fn order_for_stand_moves(
    scene: &Scene,
    contacts: &mut [(PlannedContact, &[f64])],
    progress: &ProgressBar,
    round: usize,
) -> Result<()> {
    let mut trial = scene.clone();
    let mut first_overlap = |contacts: &[(PlannedContact, &[f64])]| -> Result<Option<usize>> {
        trial.contacts = contacts.iter().map(|(c, _)| *c).collect();
        Ok(crate::twin::rehearse_stand_moves(&trial)?.first().map(|o| o.contact))
    };
    let mut rehearsals = 1;
    let Some(mut first) = first_overlap(contacts)? else {
        return Ok(());
    };
    'search: loop {
        for later in first + 1..contacts.len() {
            if contacts[later].0.robot != contacts[first].0.robot {
                continue;
            }
            if rehearsals >= MAX_ORDER_REHEARSALS {
                return Ok(());
            }
            contacts.swap(first, later);
            rehearsals += 1;
            progress.set_message(format!(
                "ordering the stand moves of {} contacts: rehearsal {rehearsals} of at most {MAX_ORDER_REHEARSALS} \
                 (pass {} of at most {})",
                contacts.len(),
                round + 1,
                MAX_REPAIRS + 1
            ));
            match first_overlap(contacts)? {
                None => return Ok(()),
                Some(next) if next > first => {
                    first = next;
                    continue 'search;
                }
                Some(_) => contacts.swap(first, later),
            }
        }
        return Ok(());
    }
}

/// Indices of the contacts that fail a design check when posed in plan
/// order (each robot's IK from its previous contact, as `design` does) or
/// whose stand move makes an arm overlap the stand (rehearsed), and
/// how many land on other joints than `expected` (the pool's IK from home).
fn failures_in_order(scene: &Scene, expected: &[&[f64]]) -> Result<(Vec<(usize, String)>, usize)> {
    let mut last: Vec<Vec<f64>> = scene.robots.iter().map(|r| r.home_joints.clone()).collect();
    let mut failed = Vec::new();
    let mut other_branch = 0;
    for (index, planned) in scene.contacts.iter().enumerate() {
        let mut found = check_contact(scene, planned, "plan", &last[planned.robot])?;
        if found.seat_joints.is_none() {
            found = check_contact(scene, planned, "plan", &scene.robots[planned.robot].home_joints)?;
        }
        if !found.passed() || !found.reachable {
            let reason = found
                .checks
                .iter()
                .find(|c| c.verdict == super::design::Verdict::Fail)
                .map_or_else(|| "not reachable".to_string(), |c| c.detail.clone());
            failed.push((index, reason));
        }
        if let Some(q) = found.seat_joints {
            let apart = q
                .iter()
                .zip(expected[index])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if apart > 1e-3 {
                other_branch += 1;
            }
            last[planned.robot] = q;
        }
    }
    // The stand moves between the contacts, as the twin makes them.
    for overlap in crate::twin::rehearse_stand_moves(scene)? {
        if !failed.iter().any(|(index, _)| *index == overlap.contact) {
            failed.push((overlap.contact, format!("its stand move: {}", overlap.message)));
        }
    }
    failed.sort_by_key(|(index, _)| *index);
    Ok((failed, other_branch))
}

/// Plans the contacts of a scene (see the module doc).
pub fn plan(scene: &Scene, counts: &[usize], calibration: Option<Calibration>, seed: u64) -> Result<Plan> {
    plan_with_progress(scene, counts, calibration, seed, &ProgressBar::hidden())
}

/// A spinner on stderr (drawn on a terminal only) with the elapsed time and
/// the step [`plan_with_progress`] is at: a plan of many contacts takes
/// minutes (docs/studies.md gives measured times).
pub fn plan_spinner() -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} {elapsed} plan: {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(250));
    bar
}

/// A robot's information rows (one per candidate) and the candidates
/// excluded from its selection (they failed in plan order).
type Pool = (Vec<DMatrix<f64>>, Vec<bool>);

/// [`plan`], saying on `progress` which step it is at.
pub fn plan_with_progress(
    scene: &Scene,
    counts: &[usize],
    calibration: Option<Calibration>,
    seed: u64,
    progress: &ProgressBar,
) -> Result<Plan> {
    let path = &scene.path;
    let counts = contact_counts(scene, counts)?;
    let mut selections = Vec::with_capacity(scene.robots.len());
    let mut all_rows = Vec::with_capacity(scene.robots.len());
    for (robot, &n) in counts.iter().enumerate() {
        let (selection, pool) = select_robot(scene, robot, n, calibration, progress)?;
        selections.push(selection);
        all_rows.push(pool);
    }
    let (planned_scene, other_branch) = repair_in_order(scene, &counts, &mut selections, &mut all_rows, progress)?;
    let chosen: Vec<&Candidate> = selections
        .iter()
        .flat_map(|s| s.chosen.iter().map(|&i| &s.candidates[i]))
        .collect();
    let accuracy = predict(&candidate_readings(scene, &chosen)?, calibration).map_err(|e| located(path, e))?;
    // The scene's own contacts, posed as `--fast` poses them (each from the previous contact).
    let current = FastModel::new(scene).and_then(|model| predict(&model.exact_readings(scene), calibration));
    progress.set_message(format!("predicting the plan and {RANDOM_PLANS} random plans"));
    let (random, first_random) = random_plans(scene, &counts, &mut selections, &all_rows, &accuracy, calibration, seed);
    Ok(Plan {
        scene: planned_scene,
        selections,
        accuracy,
        current,
        random,
        first_random,
        seed,
        calibration,
        other_branch,
    })
}

/// The contacts per robot `--contacts` asks for: one count for every robot,
/// or one per robot in scene order, each in [1, [`MAX_CONTACTS`]].
fn contact_counts(scene: &Scene, counts: &[usize]) -> Result<Vec<usize>> {
    let path = &scene.path;
    let counts: Vec<usize> = match counts {
        [one] => vec![*one; scene.robots.len()],
        many if many.len() == scene.robots.len() => many.to_vec(),
        many => {
            return Err(Error::invalid(
                path,
                "--contacts",
                format!(
                    "{} counts given for {} robots: give one count, or one per robot in scene order",
                    many.len(),
                    scene.robots.len()
                ),
            ));
        }
    };
    if let Some(n) = counts.iter().find(|n| !(1..=MAX_CONTACTS).contains(*n)) {
        return Err(Error::invalid(
            path,
            "--contacts",
            format!("{n} is outside [1, {MAX_CONTACTS}]"),
        ));
    }
    Ok(counts)
}

/// One robot's pool (the candidates passing the design checks) and the `n`
/// of them chosen (greedy, then Fedorov exchange), with its information rows.
fn select_robot(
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

/// The plan in file order must pass `design` as `design` poses it: orders
/// the chosen contacts for the stand moves, checks them in plan order, and
/// replaces the failing ones (excluded, selected again), at most
/// [`MAX_REPAIRS`] times. Returns the scene with the plan as its contacts
/// and how many land on another IK branch than the pool's.
fn repair_in_order(
    scene: &Scene,
    counts: &[usize],
    selections: &mut [RobotSelection],
    all_rows: &mut [Pool],
    progress: &ProgressBar,
) -> Result<(Scene, usize)> {
    let path = &scene.path;
    let mut planned_scene = scene.clone();
    let mut other_branch = 0;
    for round in 0..=MAX_REPAIRS {
        let mut contacts: Vec<(PlannedContact, &[f64])> = selections
            .iter()
            .flat_map(|s| {
                s.chosen
                    .iter()
                    .map(|&i| (s.candidates[i].planned, &s.candidates[i].seat_joints[..]))
            })
            .collect();
        contacts.sort_by(|a, b| file_order(&a.0, &b.0));
        progress.set_message(format!(
            "rehearsing the stand moves of {} contacts (pass {} of at most {})",
            contacts.len(),
            round + 1,
            MAX_REPAIRS + 1
        ));
        order_for_stand_moves(scene, &mut contacts, progress, round)?;
        progress.set_message(format!(
            "checking {} contacts in plan order (pass {} of at most {})",
            contacts.len(),
            round + 1,
            MAX_REPAIRS + 1
        ));
        planned_scene.contacts = contacts.iter().map(|(c, _)| *c).collect();
        let expected: Vec<&[f64]> = contacts.iter().map(|(_, q)| *q).collect();
        let (failed, branch) = failures_in_order(&planned_scene, &expected)?;
        other_branch = branch;
        if failed.is_empty() {
            break;
        }
        if round == MAX_REPAIRS {
            return Err(Error::invalid(
                path,
                "contacts",
                format!(
                    "{} planned contacts still fail a design check when posed one after another \
                     (after {MAX_REPAIRS} rounds of replacing them); the first: contact {} ({}), {}",
                    failed.len(),
                    failed[0].0,
                    scene.robots[planned_scene.contacts[failed[0].0].robot].name,
                    failed[0].1
                ),
            ));
        }
        for (index, _) in failed {
            let contact = planned_scene.contacts[index];
            let selection = &mut selections[contact.robot];
            if let Some(i) = selection.candidates.iter().position(|c| c.planned == contact) {
                all_rows[contact.robot].1[i] = true;
            }
        }
        for (robot, selection) in selections.iter_mut().enumerate() {
            let (rows, excluded) = &all_rows[robot];
            let (chosen, log_det, exchanges, passes) = select(rows, counts[robot], excluded);
            if chosen.len() < counts[robot] {
                return Err(Error::invalid(
                    path,
                    "--contacts",
                    format!(
                        "robot '{}' has too few candidates left that pass the design checks in plan order",
                        selection.robot
                    ),
                ));
            }
            selection.chosen = chosen;
            selection.log_det = log_det;
            selection.exchanges += exchanges;
            selection.passes += passes;
        }
    }
    Ok((planned_scene, other_branch))
}

/// [`RANDOM_PLANS`] random plans of the same size from the same pools
/// (seeded by `seed`): their mean predicted accuracy (each selection's
/// `random_log_det` set) and the first one's contacts in file order.
fn random_plans(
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

/// A number as TOML writes it: rounded to 1e-6, shortest form that reads back the same.
fn toml_number(value: f64) -> String {
    rounded(value).to_string()
}

/// The contacts as scene `[[contacts]]` tables (rod angles in degrees).
pub fn contacts_toml(scene: &Scene, contacts: &[PlannedContact]) -> String {
    let mut out = String::new();
    for contact in contacts {
        let name = toml::Value::String(scene.robots[contact.robot].name.clone());
        let _ = writeln!(out, "\n[[contacts]]\nrobot = {name}");
        match contact.reading {
            CupReading::Slide { slide_m } => {
                let _ = writeln!(out, "cup = \"slide\"\nslide_m = {}", toml_number(slide_m));
            }
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => {
                let _ = writeln!(
                    out,
                    "cup = \"rod\"\nslide_m = {}\nrod_angle_deg = {}\nrod_length_m = {}",
                    toml_number(slide_m),
                    toml_number(rod_angle_rad.to_degrees()),
                    toml_number(rod_length_m)
                );
            }
        }
        if contact.needle_tilt_rad != [0.0; 2] {
            let [x, y] = contact.needle_tilt_rad;
            let _ = writeln!(
                out,
                "needle_tilt_deg = [{}, {}]",
                toml_number(x.to_degrees()),
                toml_number(y.to_degrees())
            );
        }
    }
    out
}

/// The plan file: a comment naming how it was made, then the contacts.
pub fn plan_toml(plan: &Plan) -> String {
    let counts: Vec<String> = plan
        .selections
        .iter()
        .map(|s| format!("{} {}", s.chosen.len(), s.robot))
        .collect();
    let mut out = format!(
        "# Contacts planned by `basecal plan` for {} ({}): {}, D-optimal for {}.\n\
         # Replace a scene's [[contacts]] with these tables.\n",
        crate::names::text_escape(&plan.scene.name),
        crate::names::path_text(&plan.scene.path),
        counts.join(" + "),
        match plan.calibration {
            Some(c) => format!("ml --calibrate {}", c.name()),
            None => "ml".to_string(),
        }
    );
    out.push_str(&contacts_toml(&plan.scene, &plan.scene.contacts));
    out
}

/// The plan's report.
pub fn to_text(plan: &Plan) -> String {
    let method = match plan.calibration {
        Some(c) => format!("ml --calibrate {}", c.name()),
        None => "ml".to_string(),
    };
    let mut out = format!(
        "contact plan of {} ({}), D-optimal for {method}; prediction: {method}'s covariance at exact readings, {FAST_LABEL}\n\n",
        crate::names::text_escape(&plan.scene.name),
        crate::names::path_text(&plan.scene.path)
    );
    let _ = writeln!(
        out,
        "candidate pool (the rail on a grid, rod angle every {ROD_ANGLE_STEP_DEG}°, {ROD_LENGTHS} rod lengths; \
         IK from home; every design check of a contact passed):\n\
         | robot | rail step m | poses in reach | pass design | information columns | held by the whole pool |\n\
         |---|---:|---:|---:|---:|---:|"
    );
    for s in &plan.selections {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            s.robot,
            s.slide_step_m,
            s.in_reach,
            s.candidates.len(),
            s.columns,
            s.held.len()
        );
    }
    let _ = writeln!(
        out,
        "\nselection (greedy, then Fedorov exchange; log det of the unit-scaled information matrix):\n\
         | robot | contacts | log det plan | log det random (mean of {RANDOM_PLANS}) | swaps | exchange passes |\n\
         |---|---:|---:|---:|---:|---:|"
    );
    for s in &plan.selections {
        let _ = writeln!(
            out,
            "| {} | {} | {:.2} | {:.2} | {} | {} |",
            s.robot,
            s.chosen.len(),
            s.log_det,
            s.random_log_det,
            s.exchanges,
            s.passes
        );
    }
    let random = &plan.random;
    let _ = writeln!(
        out,
        "\npredicted accuracy (RMS of reference_from_robot's error; random: mean over {} of {RANDOM_PLANS} seeded plans, seed {}):\n\
         | robot | e_tran mm plan | e_tran mm random | e_tran mm scene's contacts | e_rot mrad plan | e_rot mrad random | e_rot mrad scene's contacts |\n\
         |---|---:|---:|---:|---:|---:|---:|",
        random.solved, plan.seed
    );
    for ((name, tran, rot), (_, random_tran, random_rot)) in plan.accuracy.located.iter().zip(&random.located) {
        let current = plan
            .current
            .as_ref()
            .ok()
            .and_then(|c| c.located.iter().find(|(n, _, _)| n == name));
        let (current_tran, current_rot) = current.map_or(("–".to_string(), "–".to_string()), |(_, t, r)| {
            (format!("{t:.4}"), format!("{r:.5}"))
        });
        let _ = writeln!(
            out,
            "| {name} in {}'s frame | {tran:.4} | {random_tran:.4} | {current_tran} | {rot:.5} | {random_rot:.5} | {current_rot} |",
            plan.scene.robots[plan.scene.reference].name
        );
    }
    if let Err(message) = &plan.current {
        let _ = writeln!(out, "the scene's own contacts: not predicted: {message}");
    }
    if !plan.accuracy.calibration.is_empty() {
        let _ = writeln!(
            out,
            "\ncalibration (identified / held kinematic parameters, condition number of the scaled identification Jacobian):\n\
             | robot | identified plan | held plan | condition plan | identified random | held random | condition random | identified / condition scene's contacts |\n\
             |---|---:|---:|---:|---:|---:|---:|---:|"
        );
        for (c, (_, identified, held, condition)) in plan.accuracy.calibration.iter().zip(&random.calibration) {
            let current = plan
                .current
                .as_ref()
                .ok()
                .and_then(|a| a.calibration.iter().find(|k| k.robot == c.robot))
                .map_or("–".to_string(), |k| {
                    format!("{} / {:.1}", k.identified, k.condition_number)
                });
            let _ = writeln!(
                out,
                "| {} | {} | {} | {:.1} | {identified:.1} | {held:.1} | {condition:.1} | {current} |",
                c.robot, c.identified, c.held, c.condition_number
            );
        }
    }
    if random.failed > 0 {
        let _ = writeln!(
            out,
            "\n{} of {RANDOM_PLANS} random plans could not be solved (not in the means), e.g. {}",
            random.failed,
            random.first_failure.as_deref().unwrap_or("")
        );
    }
    if plan.other_branch > 0 {
        let _ = writeln!(
            out,
            "\nnote: {} planned contacts posed from the previous contact land on other joints than from home \
             (their information differs from the pool's)",
            plan.other_branch
        );
    }
    out
}

/// What `basecal plan` did: the plan and the files it wrote.
#[derive(Debug)]
pub struct PlanRun {
    /// The plan.
    pub plan: Plan,
    /// The plan's `[[contacts]]` file, if `--out` was given.
    pub plan_file: Option<PathBuf>,
    /// The first random plan's `[[contacts]]` file, if `--random-out` was given.
    pub random_file: Option<PathBuf>,
}

/// Plans (see [`plan`]) and writes the contacts to `outputs.plan` and the
/// first random plan to `outputs.random` (never over an input; an existing
/// file only with `overwrite`).
pub fn plan_run(spec: &PlanSpec, outputs: &PlanOutputs) -> Result<PlanRun> {
    let scene = load_scene_with(&spec.scene_path, &spec.overrides, PlanRanges::Accept)?;
    let overwrite = outputs.overwrite;
    let files: Vec<&Path> = [outputs.plan, outputs.random].into_iter().flatten().collect();
    let mut inputs = scene.input_files();
    inputs.push(spec.scene_path.as_path());
    crate::output::check(&inputs, &files, overwrite)?;
    let progress = plan_spinner();
    let planned = plan_with_progress(
        &scene,
        &spec.contacts,
        spec.calibration,
        spec.seed.unwrap_or(scene.seed),
        &progress,
    );
    progress.finish_and_clear();
    let plan = planned?;
    if let Some(out) = outputs.plan {
        write_atomic(out, plan_toml(&plan).as_bytes(), overwrite)?;
    }
    if let Some(random) = outputs.random {
        write_atomic(random, random_toml(&plan).as_bytes(), overwrite)?;
    }
    Ok(PlanRun {
        plan,
        plan_file: outputs.plan.map(Path::to_path_buf),
        random_file: outputs.random.map(Path::to_path_buf),
    })
}

/// The first random comparison plan's file.
fn random_toml(plan: &Plan) -> String {
    format!(
        "# The first random comparison plan of `basecal plan` (seed {}) for {}.\n{}",
        plan.seed,
        crate::names::text_escape(&plan.scene.name),
        contacts_toml(&plan.scene, &plan.first_random)
    )
}

/// The readable report of a run of `basecal plan`: without a plan file the
/// report is followed by the contacts' TOML.
pub fn run_text(run: &PlanRun) -> String {
    let plan = &run.plan;
    let mut text = to_text(plan);
    match &run.plan_file {
        Some(out) => {
            let _ = writeln!(
                text,
                "\nwrote {} contacts to {}",
                plan.scene.contacts.len(),
                crate::names::path_text(out)
            );
        }
        None => {
            text.push('\n');
            text.push_str(&plan_toml(plan));
        }
    }
    if let Some(random) = &run.random_file {
        let _ = writeln!(
            text,
            "wrote the first random plan to {}",
            crate::names::path_text(random)
        );
    }
    text
}

/// The format tag of [`PlanReport`]'s JSON.
pub const PLAN_FORMAT: &str = "basecal/plan@1";

/// A number as the plan's TOML writes it (rounded to 1e-6, no `-0`).
fn rounded(value: f64) -> f64 {
    let rounded = (value * 1e6).round() / 1e6;
    if rounded == 0.0 { 0.0 } else { rounded }
}

/// One planned contact with the fields of a scene's `[[contacts]]` table
/// (rounded to 1e-6, as the TOML writes them).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ContactRecord {
    /// The robot's name.
    pub robot: String,
    /// `slide` or `rod`.
    pub cup: &'static str,
    /// The rail position, m.
    pub slide_m: f64,
    /// The rod angle, degrees (rod cup only; absent for the slide cup).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rod_angle_deg: Option<f64>,
    /// The rod length, m (rod cup only; absent for the slide cup).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rod_length_m: Option<f64>,
    /// The needle's tilt `[about x, about y]` of the stand frame, degrees.
    pub needle_tilt_deg: [f64; 2],
}

impl ContactRecord {
    /// The record of a planned contact of `scene`.
    pub fn of(scene: &Scene, contact: &PlannedContact) -> ContactRecord {
        let (slide_m, rod_angle_deg, rod_length_m) = match contact.reading {
            CupReading::Slide { slide_m } => (slide_m, None, None),
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => (
                slide_m,
                Some(rounded(rod_angle_rad.to_degrees())),
                Some(rounded(rod_length_m)),
            ),
        };
        let [x, y] = contact.needle_tilt_rad;
        ContactRecord {
            robot: scene.robots[contact.robot].name.clone(),
            cup: contact.reading.cup_name(),
            slide_m: rounded(slide_m),
            rod_angle_deg,
            rod_length_m,
            needle_tilt_deg: [rounded(x.to_degrees()), rounded(y.to_degrees())],
        }
    }
}

/// One robot's pool and selection in the report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SelectionRecord {
    /// The robot's name.
    pub robot: String,
    /// Contacts chosen.
    pub contacts: usize,
    /// Grid poses whose seat point is within the chain's reach.
    pub poses_in_reach: usize,
    /// Rail step of the grid after thinning, m.
    pub slide_step_m: f64,
    /// Candidates passing every design check (the pool).
    pub candidates: usize,
    /// Columns of the information matrix (pose and identified parameters).
    pub information_columns: usize,
    /// Kinematic parameters the whole pool does not identify, with the reason.
    pub held: Vec<HeldRecord>,
    /// `log det` of the plan's unit-scaled information matrix (with the ridge).
    pub log_det: f64,
    /// Mean `log det` of the random plans (`null` when one is singular).
    pub random_log_det: Option<f64>,
    /// Swaps made by the exchange refinement.
    pub exchanges: usize,
    /// Exchange passes run.
    pub exchange_passes: usize,
}

/// A kinematic parameter held at 0 and why.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct HeldRecord {
    /// The parameter (`<joint>.zero_rad`, `<joint>.origin_x_m`, ...).
    pub parameter: String,
    /// Why it is held.
    pub reason: String,
}

/// `ml`'s predicted RMS errors (1σ) of one `reference_from_robot`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PredictedErrors {
    /// `sqrt(σx² + σy² + σz²)`, mm.
    pub e_tran_mm: f64,
    /// `sqrt(σroll² + σpitch² + σyaw²)`, mrad.
    pub e_rot_mrad: f64,
}

/// One located robot's predicted accuracy: the plan, the random plans, the scene's contacts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotAccuracy {
    /// The robot located.
    pub robot: String,
    /// The reference robot.
    pub reference: String,
    /// The plan's prediction.
    pub plan: PredictedErrors,
    /// The mean over the solved random plans (`null` when none was solved).
    pub random: Option<PredictedErrors>,
    /// The scene's own contacts (`null` when not predicted; see `scene_contacts_error`).
    pub scene_contacts: Option<PredictedErrors>,
}

/// One robot's calibration figures from one set of contacts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct KinematicFigures {
    /// Kinematic parameters identified.
    pub identified: usize,
    /// Kinematic parameters held at 0.
    pub held: usize,
    /// Condition number of the scaled identification Jacobian.
    pub condition_number: f64,
}

impl From<&CalibrationFigures> for KinematicFigures {
    fn from(c: &CalibrationFigures) -> KinematicFigures {
        KinematicFigures {
            identified: c.identified,
            held: c.held,
            condition_number: c.condition_number,
        }
    }
}

/// The random plans' mean calibration figures of one robot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeanCalibrationFigures {
    /// Mean count of identified kinematic parameters.
    pub identified: f64,
    /// Mean count of held ones.
    pub held: f64,
    /// Mean condition number.
    pub condition_number: f64,
}

/// With `--calibrate`: one robot's calibration as `ml` makes it from each set of contacts.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobotCalibrationRecord {
    /// The robot.
    pub robot: String,
    /// From the plan.
    pub plan: KinematicFigures,
    /// Means over the solved random plans (`null` when none was solved).
    pub random: Option<MeanCalibrationFigures>,
    /// From the scene's own contacts (`null` when not predicted).
    pub scene_contacts: Option<KinematicFigures>,
}

/// The random comparison plans.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RandomPlansRecord {
    /// Plans drawn.
    pub plans: usize,
    /// Their seed.
    pub seed: u64,
    /// Plans `ml` solved (the means are over these).
    pub solved: usize,
    /// Plans `ml` could not solve.
    pub failed: usize,
    /// The first failure (`null` when none failed).
    pub first_failure: Option<String>,
}

/// The files `basecal plan` wrote (`null`: not asked for).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct PlanFiles {
    /// `--out`: the plan's `[[contacts]]`.
    pub plan: Option<String>,
    /// `--random-out`: the first random plan's `[[contacts]]`.
    pub random: Option<String>,
}

/// A plan as data (`basecal plan --format json`, `basecal/plan@1`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlanReport {
    /// [`PLAN_FORMAT`].
    pub format: &'static str,
    /// The scene's name.
    pub scene: String,
    /// The scene file.
    pub scene_path: String,
    /// The reference robot.
    pub reference: String,
    /// `ml`, or `ml --calibrate <mode>`: what the plan is D-optimal for.
    pub method: String,
    /// `--calibrate` (`null` without it).
    pub calibration: Option<&'static str>,
    /// The planned contacts in file order: the scene's `[[contacts]]`.
    pub contacts: Vec<ContactRecord>,
    /// Per robot, in scene order: the pool and the selection.
    pub selections: Vec<SelectionRecord>,
    /// Per located robot: the predicted accuracy.
    pub accuracy: Vec<RobotAccuracy>,
    /// Why the scene's own contacts have no prediction (`null` when they have).
    pub scene_contacts_error: Option<String>,
    /// With `--calibrate`, per robot; empty otherwise.
    pub calibration_figures: Vec<RobotCalibrationRecord>,
    /// The random comparison plans.
    pub random_plans: RandomPlansRecord,
    /// Planned contacts that, posed from the previous contact, land on other joints than from home.
    pub other_branch: usize,
    /// The files written.
    pub written: PlanFiles,
}

impl PlanReport {
    /// The report of a run of `basecal plan`.
    pub fn of(run: &PlanRun) -> PlanReport {
        let plan = &run.plan;
        let scene = &plan.scene;
        let random = &plan.random;
        let solved = random.solved > 0;
        let current = plan.current.as_ref().ok();
        let errors = |tran: f64, rot: f64| PredictedErrors {
            e_tran_mm: tran,
            e_rot_mrad: rot,
        };
        let accuracy = plan
            .accuracy
            .located
            .iter()
            .map(|(name, tran, rot)| RobotAccuracy {
                robot: name.clone(),
                reference: scene.robots[scene.reference].name.clone(),
                plan: errors(*tran, *rot),
                random: random
                    .located
                    .iter()
                    .find(|(n, _, _)| n == name)
                    .filter(|_| solved)
                    .map(|(_, t, r)| errors(*t, *r)),
                scene_contacts: current
                    .and_then(|c| c.located.iter().find(|(n, _, _)| n == name))
                    .map(|(_, t, r)| errors(*t, *r)),
            })
            .collect();
        let calibration_figures = plan
            .accuracy
            .calibration
            .iter()
            .map(|c| RobotCalibrationRecord {
                robot: c.robot.clone(),
                plan: c.into(),
                random: random
                    .calibration
                    .iter()
                    .find(|(n, _, _, _)| *n == c.robot)
                    .filter(|_| solved)
                    .map(|(_, identified, held, condition_number)| MeanCalibrationFigures {
                        identified: *identified,
                        held: *held,
                        condition_number: *condition_number,
                    }),
                scene_contacts: current
                    .and_then(|a| a.calibration.iter().find(|k| k.robot == c.robot))
                    .map(KinematicFigures::from),
            })
            .collect();
        let selections = plan
            .selections
            .iter()
            .map(|s| SelectionRecord {
                robot: s.robot.clone(),
                contacts: s.chosen.len(),
                poses_in_reach: s.in_reach,
                slide_step_m: s.slide_step_m,
                candidates: s.candidates.len(),
                information_columns: s.columns,
                held: s
                    .held
                    .iter()
                    .map(|(parameter, reason)| HeldRecord {
                        parameter: parameter.clone(),
                        reason: reason.clone(),
                    })
                    .collect(),
                log_det: s.log_det,
                random_log_det: Some(s.random_log_det).filter(|v| v.is_finite()),
                exchanges: s.exchanges,
                exchange_passes: s.passes,
            })
            .collect();
        let file = |p: &Option<PathBuf>| p.as_ref().map(|p| p.display().to_string());
        PlanReport {
            format: PLAN_FORMAT,
            scene: scene.name.clone(),
            scene_path: scene.path.display().to_string(),
            reference: scene.robots[scene.reference].name.clone(),
            method: match plan.calibration {
                Some(c) => format!("ml --calibrate {}", c.name()),
                None => "ml".to_string(),
            },
            calibration: plan.calibration.map(|c| c.name()),
            contacts: scene.contacts.iter().map(|c| ContactRecord::of(scene, c)).collect(),
            selections,
            accuracy,
            scene_contacts_error: plan.current.as_ref().err().map(ToString::to_string),
            calibration_figures,
            random_plans: RandomPlansRecord {
                plans: RANDOM_PLANS,
                seed: plan.seed,
                solved: random.solved,
                failed: random.failed,
                first_failure: random.first_failure.clone(),
            },
            other_branch: plan.other_branch,
            written: PlanFiles {
                plan: file(&run.plan_file),
                random: file(&run.random_file),
            },
        }
    }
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

    #[test]
    fn toml_numbers_read_back() {
        assert_eq!(toml_number(0.35), "0.35");
        assert_eq!(toml_number(-160.0), "-160");
        assert_eq!(toml_number(-0.0), "0");
        assert_eq!(toml_number((-160f64).to_radians().to_degrees()), "-160");
    }
}
