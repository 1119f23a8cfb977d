//! Monte Carlo sweeps: N trials per case (one case per combination of the
//! `--vary` values), in physics episodes or in fast mode, in parallel, one
//! row per trial, and a summary per case.
//!
//! Trial `k` of every case uses the seed [`trial_seed`]`(scene seed, k)`:
//! results depend on neither `--jobs` nor `--shard`, and the cases see the
//! same draws (common random numbers, so differences between cases are the
//! varied value's, not the dice's). Shard `K/N` runs the trials whose index
//! in the case-major list is `K−1 (mod N)`; [`merge`] puts shards back
//! together and checks that none is missing or repeated.

mod merge;
pub mod summary;
mod table;

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

pub use merge::{merge, read_resumed};
pub use summary::{KinematicCheck, MlCheck, plot_svg};
pub use table::{Column, KinematicRow, MethodErrors, Mode, Shard, Status, SweepTable, TrialRow};

use super::fast::{FastModel, Robots};
use super::overrides::{Override, Vary, load_scene_with, scene_sha256};
use crate::error::{Error, Result};
use crate::readings::Readings;
use crate::scene::{PlanRanges, Scene};
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, Solution, SolveOptions, solve_calibrated};
use crate::twin::{NoObserver, run_episode};

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    /// The scene file.
    pub scene_path: PathBuf,
    /// `--set` changes applied to every case.
    pub overrides: Vec<Override>,
    /// `--vary` keys; the cases are every combination of their values.
    pub varies: Vec<Vary>,
    /// Trials per case.
    pub trials: usize,
    /// Physics or fast.
    pub mode: Mode,
    /// Methods solved in each trial.
    pub methods: Vec<Method>,
    /// `--calibrate`: `ml` also fits each robot's kinematic parameters (the
    /// other methods solve as without it); fast readings then come from the
    /// as-built robots.
    pub calibration: Option<Calibration>,
    /// Only this part of the trials.
    pub shard: Option<Shard>,
    /// Worker threads.
    pub jobs: usize,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
}

/// One combination of varied values, with its validated scene.
#[derive(Debug, Clone)]
pub struct Case {
    /// Index in case-major order (the last `--vary` changes fastest).
    pub index: usize,
    /// The value of every varied key, as typed.
    pub values: Vec<String>,
    /// The scene with `--set` and these values applied.
    pub scene: Scene,
    /// Solver weights to use instead of the scene's (physics trials; the budget pins them).
    pub solver_sigma: Option<crate::readings::Sigma>,
    /// The SHA-256 of the case's effective scene (after `--set` and these
    /// values, and the robot files it names; `overrides::scene_sha256`):
    /// the rows' `scene_sha256` (empty for the budget's cases, which are
    /// never written).
    pub scene_sha256: String,
}

/// Most trials per case.
pub const MAX_TRIALS: usize = 1_000_000;
/// Most cases (combinations of `--vary` values) in one sweep.
pub const MAX_CASES: usize = 10_000;
/// Most worker threads.
pub const MAX_JOBS: usize = 256;
/// Most trials in one sweep, over all its cases (and all its shards: `merge`
/// holds them all). A trial's row takes about [`ROW_BYTES`] of memory while
/// the sweep runs (the row, its CSV line, the summary's copies), so about
/// 1.5 GB at this limit.
pub const MAX_SWEEP_TRIALS: usize = 1_000_000;
/// Memory per trial row while a sweep runs, bytes (measured: the peak
/// resident size of a fast sweep of paper-exp1 with `--out`, 10 000 against
/// 40 000 trials).
pub const ROW_BYTES: usize = 1_500;

/// Refuses `cases × trials` above [`MAX_SWEEP_TRIALS`], before anything is
/// allocated; `flags` names what made the count (`--trials`, `--vary`).
pub fn check_total_trials(path: &Path, cases: usize, trials: usize, flags: &str) -> Result<()> {
    let total = cases.checked_mul(trials);
    if total.is_none_or(|total| total > MAX_SWEEP_TRIALS) {
        let total = total.map_or_else(|| "more than 2^64".to_string(), |t| t.to_string());
        return Err(Error::invalid(
            path,
            flags,
            format!(
                "{trials} trials × {cases} cases = {total} trials; at most {MAX_SWEEP_TRIALS} in one sweep \
                 (a trial's row takes about {} kB of memory: {:.1} GB at the limit); \
                 fewer trials or values, or several sweeps",
                ROW_BYTES as f64 / 1e3,
                (MAX_SWEEP_TRIALS * ROW_BYTES) as f64 / 1e9
            ),
        ));
    }
    Ok(())
}

/// The cases of a sweep, each scene validated (errors name the `--set`/`--vary` value).
pub fn cases(spec: &SweepSpec) -> Result<Vec<Case>> {
    let count = spec
        .varies
        .iter()
        .try_fold(1usize, |n, vary| n.checked_mul(vary.values.len()))
        .unwrap_or(usize::MAX);
    if count > MAX_CASES {
        return Err(Error::invalid(
            &spec.scene_path,
            "--vary",
            format!("{count} combinations of values; at most {MAX_CASES}"),
        ));
    }
    check_total_trials(&spec.scene_path, count, spec.trials, "--trials × --vary")?;
    if let Some(key) = duplicate_key(spec) {
        return Err(Error::invalid(&spec.scene_path, "--vary", key));
    }
    let mut combinations: Vec<Vec<Override>> = vec![Vec::new()];
    for vary in &spec.varies {
        combinations = combinations
            .into_iter()
            .flat_map(|prefix| {
                vary.values.iter().map(move |value| {
                    let mut next = prefix.clone();
                    next.push(value.clone());
                    next
                })
            })
            .collect();
    }
    combinations
        .into_iter()
        .enumerate()
        .map(|(index, values)| {
            let mut all = spec.overrides.clone();
            all.extend(values.iter().cloned());
            let scene = load_scene_with(&spec.scene_path, &all, PlanRanges::Check)?;
            let scene_sha256 = scene_sha256(&spec.scene_path, &all, &scene)?;
            Ok(Case {
                index,
                values: values.iter().map(|v| v.raw.clone()).collect(),
                scene,
                solver_sigma: None,
                scene_sha256,
            })
        })
        .collect()
}

/// A key given twice (in two `--vary` flags, or in `--vary` and `--set`),
/// as the message saying so.
fn duplicate_key(spec: &SweepSpec) -> Option<String> {
    for (i, vary) in spec.varies.iter().enumerate() {
        if spec.varies[..i].iter().any(|other| other.key == vary.key) {
            return Some(format!(
                "the key '{}' is in two --vary flags (one value would hide the other); give its values in one --vary",
                vary.key
            ));
        }
        if spec.overrides.iter().any(|set| set.key == vary.key) {
            return Some(format!(
                "the key '{}' is in --vary and in --set{} (--vary would hide it); give it in one of them",
                vary.key,
                if vary.key == "seed" { " (or --seed)" } else { "" }
            ));
        }
    }
    None
}

/// SplitMix64: a well-mixed 64-bit hash step.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of trial `trial` of a sweep of a scene seeded `scene_seed`.
pub fn trial_seed(scene_seed: u64, trial: usize) -> u64 {
    splitmix64(splitmix64(scene_seed) ^ trial as u64)
}

/// What one trial produced before it becomes a row.
struct TrialOutcome {
    solutions: Vec<Result<Solution>>,
    /// With `--calibrate`: the calibrated `ml`'s parameters against the truth.
    kinematics: Option<KinematicRow>,
    seating_m: Vec<f64>,
}

fn largest(solution: &Solution, f: impl Fn(&crate::solve::TransformEstimate) -> Option<f64>) -> Option<f64> {
    solution
        .transforms
        .iter()
        .map(f)
        .try_fold(f64::NEG_INFINITY, |acc, v| v.map(|v| acc.max(v)))
}

/// One word of [`set_words`]/[`vary_words`]: as is, or shell-quoted where
/// it is empty or holds white space, quotes or a backslash (so the words
/// split back unambiguously).
fn word(text: &str) -> String {
    if text.is_empty() || text.contains(|c: char| c.is_whitespace() || matches!(c, '\'' | '"' | '\\')) {
        crate::names::shell_quote(text)
    } else {
        text.to_string()
    }
}

/// `--set` changes as words (`seed=5 'name=a b'`).
pub fn set_words(overrides: &[Override]) -> String {
    let words: Vec<String> = overrides.iter().map(|o| word(&o.to_string())).collect();
    words.join(" ")
}

/// `--vary` flags as words (`stand.cup.friction=0.1,0.3`).
pub fn vary_words(varies: &[Vary]) -> String {
    let words: Vec<String> = varies
        .iter()
        .map(|v| {
            let values: Vec<&str> = v.values.iter().map(|o| o.raw.as_str()).collect();
            word(&format!("{}={}", v.key, values.join(",")))
        })
        .collect();
    words.join(" ")
}

/// What every row of one sweep shares.
struct SweepIdentity {
    cases: usize,
    shard: Shard,
    set: String,
    vary: String,
}

fn row_of(
    case: &Case,
    spec: &SweepSpec,
    identity: &SweepIdentity,
    trial: usize,
    seed: u64,
    outcome: Result<TrialOutcome>,
    wall_s: f64,
) -> TrialRow {
    let mut row = TrialRow {
        mode: spec.mode,
        scene: case.scene.name.clone(),
        case: case.index,
        trial,
        trials_per_case: spec.trials,
        cases: identity.cases,
        shard: identity.shard,
        sweep_seed: case.scene.seed,
        set: identity.set.clone(),
        vary: identity.vary.clone(),
        scene_sha256: case.scene_sha256.clone(),
        seed,
        values: case.values.clone(),
        wall_s,
        ..TrialRow::blank(spec.methods.len(), 0)
    };
    let outcome = match outcome {
        Ok(outcome) => outcome,
        Err(error) => {
            row.status = Status::Failed(error.to_string());
            return row;
        }
    };
    row.kinematics = outcome.kinematics;
    if !outcome.seating_m.is_empty() {
        row.seating_mean_mm = Some(outcome.seating_m.iter().sum::<f64>() / outcome.seating_m.len() as f64 * 1e3);
        row.seating_max_mm = Some(outcome.seating_m.iter().copied().fold(0.0, f64::max) * 1e3);
    }
    let mut problems = Vec::new();
    for (slot, (method, solution)) in spec.methods.iter().zip(&outcome.solutions).enumerate() {
        match solution {
            Ok(solution) => {
                let tran = largest(solution, |t| t.error.map(|e| e.tran_m * 1e3));
                let rot = largest(solution, |t| t.error.map(|e| e.rot_rad * 1e3));
                if let (Some(e_tran_mm), Some(e_rot_mrad)) = (tran, rot) {
                    row.methods[slot] = Some(MethodErrors { e_tran_mm, e_rot_mrad });
                }
                let model_tran = largest(solution, |t| {
                    t.error_model_frames.as_ref().map(|e| e.error.tran_m * 1e3)
                });
                let model_rot = largest(solution, |t| {
                    t.error_model_frames.as_ref().map(|e| e.error.rot_rad * 1e3)
                });
                if let (Some(e_tran_mm), Some(e_rot_mrad)) = (model_tran, model_rot) {
                    row.model_frames[slot] = Some(MethodErrors { e_tran_mm, e_rot_mrad });
                }
                if *method == Method::Ml {
                    row.ml_pred_tran_mm = largest(solution, |t| t.std.map(|s| s.predicted_rms().0 * 1e3));
                    row.ml_pred_rot_mrad = largest(solution, |t| t.std.map(|s| s.predicted_rms().1 * 1e3));
                    row.ml_chi2_per_dof = solution.chi2_per_dof;
                }
            }
            Err(error) => problems.push(format!("{}: {error}", method.name())),
        }
    }
    if !problems.is_empty() {
        row.status = Status::Unsolved(problems.join("; "));
    }
    row
}

/// Solves with every method (`ml` with the calibration, if any); with a
/// calibration also the calibrated parameters' errors.
fn solve_all(
    readings: &Readings,
    methods: &[Method],
    calibration: Option<Calibration>,
) -> (Vec<Result<Solution>>, Option<KinematicRow>) {
    let solutions: Vec<Result<Solution>> = methods
        .iter()
        .map(|method| {
            let calibration = calibration.filter(|_| *method == Method::Ml);
            solve_calibrated(readings, *method, &SolveOptions::default(), calibration)
        })
        .collect();
    let kinematics = calibration.and_then(|_| {
        let slot = methods.iter().position(|m| *m == Method::Ml)?;
        KinematicRow::of(solutions[slot].as_ref().ok()?, readings)
    });
    (solutions, kinematics)
}

fn physics_trial(case: &Case, seed: u64, methods: &[Method], calibration: Option<Calibration>) -> Result<TrialOutcome> {
    let scene = &case.scene;
    let mut episode = run_episode(scene, seed, &mut NoObserver)?;
    if let Some(sigma) = case.solver_sigma {
        episode.readings.sigma = sigma.to_entry();
    }
    let readings = Readings::from_file(&episode.readings, &scene.path, Path::new("."))?;
    let (solutions, kinematics) = solve_all(&readings, methods, calibration);
    Ok(TrialOutcome {
        solutions,
        kinematics,
        seating_m: episode.contacts.iter().map(|c| c.seating_error_m()).collect(),
    })
}

fn fast_trial(
    scene: &Scene,
    model: &FastModel,
    scratch: &mut Readings,
    seed: u64,
    methods: &[Method],
    calibration: Option<Calibration>,
) -> Result<TrialOutcome> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let seating_m = model.fill(scene, &mut rng, scratch)?;
    let (solutions, kinematics) = solve_all(scratch, methods, calibration);
    Ok(TrialOutcome {
        solutions,
        kinematics,
        seating_m,
    })
}

/// Runs a sweep (or its shard); returns the table and the wall time, s.
pub fn run_sweep(spec: &SweepSpec) -> Result<(SweepTable, f64)> {
    let cases = cases(spec)?;
    let vary_keys = spec.varies.iter().map(|v| v.key.clone()).collect();
    run_cases(spec, &cases, vary_keys)
}

/// Runs given cases (the trial count, mode, methods, shard and jobs of `spec`).
pub fn run_cases(spec: &SweepSpec, cases: &[Case], vary_keys: Vec<String>) -> Result<(SweepTable, f64)> {
    run_cases_resumed(spec, cases, vary_keys, Vec::new(), &|_| Ok(()))
}

/// A sweep's table with no rows yet: its columns (the `--vary` keys,
/// methods and `--calibrate` of `spec`), for [`SweepTable::partial_header`].
pub fn empty_table(spec: &SweepSpec) -> SweepTable {
    SweepTable {
        vary_keys: spec.varies.iter().map(|v| v.key.clone()).collect(),
        methods: spec.methods.clone(),
        calibration: spec.calibration,
        rows: Vec::new(),
    }
}

/// `--trials` and `--jobs` within their bounds, and the sweep's trials in all.
fn check_sweep_limits(spec: &SweepSpec, cases: usize) -> Result<()> {
    if !(1..=MAX_TRIALS).contains(&spec.trials) {
        return Err(Error::invalid(
            &spec.scene_path,
            "--trials",
            format!("{} is outside [1, {MAX_TRIALS}]", spec.trials),
        ));
    }
    check_total_trials(&spec.scene_path, cases, spec.trials, "--trials")?;
    if !(1..=MAX_JOBS).contains(&spec.jobs) {
        return Err(Error::invalid(
            &spec.scene_path,
            "--jobs",
            format!("{} is outside [1, {MAX_JOBS}]", spec.jobs),
        ));
    }
    Ok(())
}

/// The fast model of every case for `--fast` (as built with `--calibrate`,
/// nominal without); none for physics.
fn fast_models(spec: &SweepSpec, cases: &[Case]) -> Result<Vec<FastModel>> {
    Ok(match spec.mode {
        Mode::Fast => cases
            .iter()
            .map(|case| {
                let robots = if spec.calibration.is_some() {
                    Robots::AsBuilt
                } else {
                    Robots::Nominal
                };
                FastModel::with_robots(&case.scene, robots)
            })
            .collect::<Result<Vec<_>>>()?,
        Mode::Physics => Vec::new(),
    })
}

/// The (case, trial) pairs this run makes: those of its shard, less `done`.
fn work_left(spec: &SweepSpec, cases: usize, done: &[TrialRow]) -> Vec<(usize, usize)> {
    let present: std::collections::HashSet<(usize, usize)> = done.iter().map(|r| (r.case, r.trial)).collect();
    (0..cases)
        .flat_map(|case| (0..spec.trials).map(move |trial| (case, trial)))
        .enumerate()
        .filter(|(job, _)| spec.shard.is_none_or(|s| job % s.count == s.index - 1))
        .map(|(_, pair)| pair)
        .filter(|pair| !present.contains(pair))
        .collect()
}

/// The trials' progress bar (hidden without `--progress`).
fn trial_bar(spec: &SweepSpec, trials: usize) -> ProgressBar {
    let bar = if spec.progress {
        ProgressBar::new(trials as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} trials  {per_sec}  eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Runs given cases as [`run_cases`] does, but not the trials of `done`
/// (rows of this sweep read back from a partial results file, checked by
/// [`read_resumed`]), and hands each new row to `on_row` as its trial
/// finishes, from the worker threads, in the order they finish (the first
/// error stops the sweep). The table holds `done` and the new rows, sorted
/// by case and trial as an uninterrupted run's; the wall time is the new
/// trials'.
pub fn run_cases_resumed(
    spec: &SweepSpec,
    cases: &[Case],
    vary_keys: Vec<String>,
    done: Vec<TrialRow>,
    on_row: &(dyn Fn(&TrialRow) -> Result<()> + Sync),
) -> Result<(SweepTable, f64)> {
    check_sweep_limits(spec, cases.len())?;
    let fast_models = fast_models(spec, cases)?;
    let work = work_left(spec, cases.len(), &done);
    let bar = trial_bar(spec, work.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(spec.jobs)
        .build()
        .map_err(|e| {
            Error::invalid(
                &spec.scene_path,
                "--jobs",
                format!("cannot start {} threads: {e}", spec.jobs),
            )
        })?;
    let identity = SweepIdentity {
        cases: cases.len(),
        shard: spec.shard.unwrap_or(Shard { index: 1, count: 1 }),
        set: set_words(&spec.overrides),
        vary: vary_words(&spec.varies),
    };
    let started = Instant::now();
    let new_rows: Result<Vec<TrialRow>> = pool.install(|| {
        work.par_iter()
            .map_init(
                || fast_models.iter().map(FastModel::template).collect::<Vec<_>>(),
                |scratch, &(case_index, trial)| {
                    let case = &cases[case_index];
                    let seed = trial_seed(case.scene.seed, trial);
                    let trial_started = Instant::now();
                    let outcome = match spec.mode {
                        Mode::Physics => physics_trial(case, seed, &spec.methods, spec.calibration),
                        Mode::Fast => fast_trial(
                            &case.scene,
                            &fast_models[case_index],
                            &mut scratch[case_index],
                            seed,
                            &spec.methods,
                            spec.calibration,
                        ),
                    };
                    let row = row_of(
                        case,
                        spec,
                        &identity,
                        trial,
                        seed,
                        outcome,
                        trial_started.elapsed().as_secs_f64(),
                    );
                    on_row(&row)?;
                    bar.inc(1);
                    Ok(row)
                },
            )
            .collect()
    });
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let mut rows = done;
    rows.extend(new_rows?);
    rows.sort_by_key(|r| (r.case, r.trial));
    Ok((
        SweepTable {
            vary_keys,
            methods: spec.methods.clone(),
            calibration: spec.calibration,
            rows,
        },
        wall_s,
    ))
}

/// The number of trials a sweep (or its shard) runs over `cases` cases.
pub fn trials_in_shard(spec: &SweepSpec, cases: usize) -> usize {
    let total = cases * spec.trials;
    match spec.shard {
        Some(s) => total / s.count + usize::from(total % s.count >= s.index),
        None => total,
    }
}
