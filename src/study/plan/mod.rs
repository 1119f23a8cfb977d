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
mod order;
mod pool;
mod predict;
mod report;
mod select;
mod text;

use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::DMatrix;

use self::order::repair_in_order;
use self::pool::candidate_readings;
pub use self::pool::{candidate_pool, reach_bound_m};
pub use self::predict::predict;
use self::predict::random_plans;
pub use self::report::{
    ContactRecord, HeldRecord, KinematicFigures, MeanCalibrationFigures, PLAN_FORMAT, PlanFiles, PlanReport,
    PredictedErrors, RandomPlansRecord, RobotAccuracy, RobotCalibrationRecord, SelectionRecord,
};
use self::select::select_robot;
use self::text::random_toml;
pub use self::text::{contacts_toml, plan_toml, run_text, to_text};
use super::budget::located;
use super::fast::FastModel;
use super::overrides::{Override, load_scene_with};
use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::scene::{PlanRanges, PlannedContact, Scene};
use crate::solve::kinematics::Calibration;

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
pub(super) type Pool = (Vec<DMatrix<f64>>, Vec<bool>);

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
