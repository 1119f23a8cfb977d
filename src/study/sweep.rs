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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::fast::{FAST_LABEL, FastModel, Robots};
use super::overrides::{Override, Vary, load_scene_with, scene_sha256};
use super::plot::box_stats;
use crate::error::{Error, Result};
use crate::readings::Readings;
use crate::scene::{PlanRanges, Scene};
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, Solution, SolveOptions, solve_calibrated};
use crate::twin::{NoObserver, run_episode};

/// Physics episodes or fast (not simulated) readings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every trial is a rapier episode of the scene.
    Physics,
    /// Readings from the stand model and nominal FK (see [`super::fast`]).
    Fast,
}

impl Mode {
    /// The label in the `mode` column and in every summary.
    pub fn label(&self) -> &'static str {
        match self {
            Mode::Physics => "physics",
            Mode::Fast => FAST_LABEL,
        }
    }

    fn from_label(label: &str) -> Option<Mode> {
        [Mode::Physics, Mode::Fast].into_iter().find(|m| m.label() == label)
    }
}

/// `--shard K/N`: the K-th (1-based) of N interleaved parts of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, from 1 to `count`.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(text: &str) -> std::result::Result<Shard, String> {
        let parsed = text
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?)));
        match parsed {
            Some((index, count)) if count >= 1 && (1..=count).contains(&index) => Ok(Shard { index, count }),
            _ => Err(format!("'{text}' is not K/N with 1 ≤ K ≤ N (e.g. 2/3)")),
        }
    }
}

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

/// One method's errors in one trial, in the CSV's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MethodErrors {
    /// `e_tran`, mm (the largest over the located robots).
    pub e_tran_mm: f64,
    /// `e_rot` (the paper's metric), mrad (the largest over the located robots).
    pub e_rot_mrad: f64,
}

/// `ml --calibrate`'s identified parameters against `truth.kinematics` in one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicRow {
    /// Largest |error| of an identified revolute zero offset over the robots, rad.
    pub zero_rad_max: Option<f64>,
    /// Largest |error| of an identified origin translation (or prismatic zero), m.
    pub origin_m_max: Option<f64>,
    /// RMS over the identified parameters of every robot of error/σ.
    pub z_rms: Option<f64>,
    /// How many parameters that RMS is over.
    pub identified: usize,
}

impl KinematicRow {
    /// The row of a calibrated `ml` solution, or `None` when no robot's truth is known.
    pub fn of(solution: &Solution, readings: &Readings) -> Option<KinematicRow> {
        let mut row = KinematicRow {
            zero_rad_max: None,
            origin_m_max: None,
            z_rms: None,
            identified: 0,
        };
        let mut sum = 0.0;
        let mut any = false;
        for calibration in &solution.kinematics {
            let Some(error) = calibration.error else { continue };
            any = true;
            let max = |a: Option<f64>, b: Option<f64>| match (a, b) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            row.zero_rad_max = max(row.zero_rad_max, error.zero_rad_max);
            row.origin_m_max = max(row.origin_m_max, error.origin_m_max);
            let (Some(model), Some(truth)) = (
                readings.robots.get(&calibration.robot).and_then(Option::as_ref),
                readings.kinematics_truth.get(&calibration.robot),
            ) else {
                continue;
            };
            let all = crate::solve::kinematics::parameters(&model.chain, calibration.mode);
            for (parameter, estimate) in all.iter().zip(&calibration.parameters) {
                if let (true, Some(std)) = (estimate.identified, estimate.std)
                    && std > 0.0
                {
                    sum += ((estimate.value - parameter.value_in(truth)) / std).powi(2);
                    row.identified += 1;
                }
            }
        }
        if row.identified > 0 {
            row.z_rms = Some((sum / row.identified as f64).sqrt());
        }
        any.then_some(row)
    }
}

/// One trial: a row of the results file.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRow {
    /// `physics` or `fast (not simulated)`.
    pub mode: String,
    /// Scene name.
    pub scene: String,
    /// Case index.
    pub case: usize,
    /// Trial index within the case.
    pub trial: usize,
    /// Trials per case in the whole sweep.
    pub trials_per_case: usize,
    /// Cases in the whole sweep.
    pub cases: usize,
    /// The shard the trial ran in (`1/1` unsharded, and after a merge).
    pub shard: Shard,
    /// The seed of the case's scene (after `--set`/`--seed`/`--vary`): the
    /// trial's seed is [`trial_seed`]`(sweep_seed, trial)`.
    pub sweep_seed: u64,
    /// The sweep's `--set` changes (with `--seed` as `seed=S`), as shell words.
    pub set: String,
    /// The sweep's `--vary` flags, as shell words.
    pub vary: String,
    /// The SHA-256 of the case's effective scene ([`Case::scene_sha256`]).
    pub scene_sha256: String,
    /// The trial's seed.
    pub seed: u64,
    /// The varied values as typed, one per `--vary` key.
    pub values: Vec<String>,
    /// Per method of the table (None: the method failed; see `status`).
    pub methods: Vec<Option<MethodErrors>>,
    /// Per method, the errors against the truth between the robots' model
    /// bases (None where the readings carry no as-built base move).
    pub model_frames: Vec<Option<MethodErrors>>,
    /// `ml`'s predicted RMS `e_tran` `sqrt(σx² + σy² + σz²)`, mm.
    pub ml_pred_tran_mm: Option<f64>,
    /// `ml`'s predicted RMS `e_rot` `sqrt(σroll² + σpitch² + σyaw²)`, mrad.
    pub ml_pred_rot_mrad: Option<f64>,
    /// `ml`'s χ²/dof.
    pub ml_chi2_per_dof: Option<f64>,
    /// With `--calibrate`: `ml`'s identified parameters against the truth.
    pub kinematics: Option<KinematicRow>,
    /// Mean seating error over the contacts, mm.
    pub seating_mean_mm: Option<f64>,
    /// Largest seating error, mm.
    pub seating_max_mm: Option<f64>,
    /// `ok`, or what failed.
    pub status: String,
    /// Wall time of the trial, s (the one column that differs between runs).
    pub wall_s: f64,
}

/// A sweep's rows and their columns.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepTable {
    /// The `--vary` keys, in column order.
    pub vary_keys: Vec<String>,
    /// The methods, in column order.
    pub methods: Vec<Method>,
    /// `--calibrate` of the sweep (adds the kinematic columns).
    pub calibration: Option<Calibration>,
    /// The rows, sorted by case and trial.
    pub rows: Vec<TrialRow>,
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
        mode: spec.mode.label().to_string(),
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
        methods: vec![None; spec.methods.len()],
        model_frames: vec![None; spec.methods.len()],
        ml_pred_tran_mm: None,
        ml_pred_rot_mrad: None,
        ml_chi2_per_dof: None,
        kinematics: None,
        seating_mean_mm: None,
        seating_max_mm: None,
        status: "ok".to_string(),
        wall_s,
    };
    let outcome = match outcome {
        Ok(outcome) => outcome,
        Err(error) => {
            row.status = format!("failed: {error}");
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
        row.status = format!("ok; {}", problems.join("; "));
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
    if !(1..=MAX_TRIALS).contains(&spec.trials) {
        return Err(Error::invalid(
            &spec.scene_path,
            "--trials",
            format!("{} is outside [1, {MAX_TRIALS}]", spec.trials),
        ));
    }
    check_total_trials(&spec.scene_path, cases.len(), spec.trials, "--trials")?;
    if !(1..=MAX_JOBS).contains(&spec.jobs) {
        return Err(Error::invalid(
            &spec.scene_path,
            "--jobs",
            format!("{} is outside [1, {MAX_JOBS}]", spec.jobs),
        ));
    }
    let fast_models = match spec.mode {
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
    };
    let present: std::collections::HashSet<(usize, usize)> = done.iter().map(|r| (r.case, r.trial)).collect();
    let work: Vec<(usize, usize)> = (0..cases.len())
        .flat_map(|case| (0..spec.trials).map(move |trial| (case, trial)))
        .enumerate()
        .filter(|(job, _)| spec.shard.is_none_or(|s| job % s.count == s.index - 1))
        .map(|(_, pair)| pair)
        .filter(|pair| !present.contains(pair))
        .collect();
    let bar = if spec.progress {
        ProgressBar::new(work.len() as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} trials  {per_sec}  eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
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

const LEADING: [&str; 11] = [
    "mode",
    "scene",
    "case",
    "trial",
    "trials_per_case",
    "cases",
    "shard",
    "sweep_seed",
    "set",
    "vary",
    "scene_sha256",
];

/// The leading columns of results files written before `scene_sha256` was
/// added (then `seed`; refused with a clear message).
const PRE_DIGEST_LEADING: [&str; 11] = [
    "mode",
    "scene",
    "case",
    "trial",
    "trials_per_case",
    "cases",
    "shard",
    "sweep_seed",
    "set",
    "vary",
    "seed",
];

/// The leading columns of results files written before `cases`, `shard`,
/// `sweep_seed`, `set` and `vary` were added (refused with a clear message).
const OLD_LEADING: [&str; 6] = ["mode", "scene", "case", "trial", "trials_per_case", "seed"];

/// Whether a spreadsheet would evaluate a cell: it starts with `= + - @`,
/// tab or carriage return (OWASP's list) and is not a plain number.
fn evaluated(cell: &str) -> bool {
    cell.starts_with(['=', '+', '-', '@', '\t', '\r']) && cell.parse::<f64>().is_err()
}

/// A cell as the CSV holds it: a cell a spreadsheet would evaluate, or one
/// starting with `'`, gets a leading `'` (shown as text, never run);
/// [`cell_text`] takes it off again.
fn csv_cell(cell: &str) -> String {
    if cell.starts_with('\'') || evaluated(cell) {
        format!("'{cell}")
    } else {
        cell.to_string()
    }
}

/// A CSV cell's text: [`csv_cell`] undone.
fn cell_text(cell: &str) -> &str {
    cell.strip_prefix('\'').unwrap_or(cell)
}
const TRAILING: [&str; 7] = [
    "ml_pred_tran_mm",
    "ml_pred_rot_mrad",
    "ml_chi2_per_dof",
    "seating_mean_mm",
    "seating_max_mm",
    "status",
    "wall_s",
];

/// The columns `--calibrate` adds after the methods' (the mode, then `ml`'s
/// identified parameters against the truth).
const KINEMATIC: [&str; 5] = [
    "calibrate",
    "ml_zero_rad_max",
    "ml_origin_m_max",
    "ml_param_z_rms",
    "ml_params_identified",
];

/// Suffixes of the per-method columns of the errors between the robots' model
/// bases (`ml_e_tran_model_mm`), written when some row has them.
const MODEL_TRAN_SUFFIX: &str = "_e_tran_model_mm";
const MODEL_ROT_SUFFIX: &str = "_e_rot_model_mrad";

fn number(value: Option<f64>) -> String {
    value.map(|v| v.to_string()).unwrap_or_default()
}

impl SweepTable {
    /// The header line's columns.
    pub fn columns(&self) -> Vec<String> {
        self.columns_with(self.has_model_frames())
    }

    /// The columns, with or without those of the errors between the robots' model bases.
    fn columns_with(&self, model_frames: bool) -> Vec<String> {
        let mut columns: Vec<String> = LEADING.iter().map(|s| s.to_string()).collect();
        columns.push("seed".to_string());
        columns.extend(self.vary_keys.iter().cloned());
        for method in &self.methods {
            columns.push(format!("{}_e_tran_mm", method.name()));
            columns.push(format!("{}_e_rot_mrad", method.name()));
        }
        if model_frames {
            for method in &self.methods {
                columns.push(format!("{}{MODEL_TRAN_SUFFIX}", method.name()));
                columns.push(format!("{}{MODEL_ROT_SUFFIX}", method.name()));
            }
        }
        if self.calibration.is_some() {
            columns.extend(KINEMATIC.iter().map(|s| s.to_string()));
        }
        columns.extend(TRAILING.iter().map(|s| s.to_string()));
        columns
    }

    /// A row's fields as written (before [`csv_cell`]).
    fn record(&self, row: &TrialRow, model_frames: bool) -> Vec<String> {
        let mut fields = vec![
            row.mode.clone(),
            row.scene.clone(),
            row.case.to_string(),
            row.trial.to_string(),
            row.trials_per_case.to_string(),
            row.cases.to_string(),
            format!("{}/{}", row.shard.index, row.shard.count),
            row.sweep_seed.to_string(),
            row.set.clone(),
            row.vary.clone(),
            row.scene_sha256.clone(),
            row.seed.to_string(),
        ];
        fields.extend(row.values.iter().cloned());
        let model_frames = if model_frames { row.model_frames.as_slice() } else { &[] };
        for errors in row.methods.iter().chain(model_frames) {
            fields.push(number(errors.map(|e| e.e_tran_mm)));
            fields.push(number(errors.map(|e| e.e_rot_mrad)));
        }
        if let Some(calibration) = self.calibration {
            let k = row.kinematics;
            fields.extend([
                calibration.name().to_string(),
                number(k.and_then(|k| k.zero_rad_max)),
                number(k.and_then(|k| k.origin_m_max)),
                number(k.and_then(|k| k.z_rms)),
                k.map(|k| k.identified.to_string()).unwrap_or_default(),
            ]);
        }
        fields.extend([
            number(row.ml_pred_tran_mm),
            number(row.ml_pred_rot_mrad),
            number(row.ml_chi2_per_dof),
            number(row.seating_mean_mm),
            number(row.seating_max_mm),
            row.status.clone(),
            row.wall_s.to_string(),
        ]);
        fields
    }

    /// CSV lines (RFC 4180, by the `csv` crate), each ending in `\n`.
    fn csv_lines(records: impl IntoIterator<Item = Vec<String>>) -> String {
        let mut writer = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(Vec::new());
        for fields in records {
            // Writing to memory cannot fail; a failure would leave the file short, never wrong.
            let _ = writer.write_record(fields.iter().map(|f| csv_cell(f)));
        }
        writer
            .into_inner()
            .map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
            .unwrap_or_default()
    }

    /// The results file (RFC 4180, written by the `csv` crate): a header and
    /// one row per trial.
    pub fn to_csv(&self) -> String {
        let model_frames = self.has_model_frames();
        Self::csv_lines(
            std::iter::once(self.columns_with(model_frames))
                .chain(self.rows.iter().map(|row| self.record(row, model_frames))),
        )
    }

    /// The header line of a partial results file (`--out FILE` while the
    /// sweep runs: `FILE.partial`). It has the columns of the errors between
    /// the robots' model bases whatever the rows hold (which rows will have
    /// them is known only at the end; [`Self::to_csv`] writes them only when
    /// some row has them).
    pub fn partial_header(&self) -> String {
        Self::csv_lines([self.columns_with(true)])
    }

    /// One row of a partial results file, as [`Self::partial_header`]'s
    /// columns, ending in `\n`.
    pub fn partial_line(&self, row: &TrialRow) -> String {
        Self::csv_lines([self.record(row, true)])
    }

    /// Reads a results file written by [`Self::to_csv`] (with the `csv`
    /// crate); errors name the file, line and column.
    pub fn from_csv(text: &str, path: &Path) -> Result<SweepTable> {
        let at = |line: usize, message: String| Error::invalid(path, format!("line {line}"), message);
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(text.as_bytes());
        let mut records = reader.records().map(|record| {
            record
                .map(|r| {
                    let line = r.position().map_or(0, |p| p.line() as usize);
                    (
                        line,
                        r.iter().map(|c| cell_text(c).to_string()).collect::<Vec<String>>(),
                    )
                })
                .map_err(|e| {
                    let line = e.position().map_or(0, |p| p.line() as usize);
                    at(line, format!("not CSV: {e}"))
                })
        });
        let Some(header) = records.next() else {
            return Err(at(1, "empty file: not a basecal sweep results file".to_string()));
        };
        let (_, columns) = header?;
        if columns.len() > PRE_DIGEST_LEADING.len() && columns[..PRE_DIGEST_LEADING.len()] == PRE_DIGEST_LEADING {
            return Err(at(
                1,
                "written by an older basecal (no scene_sha256 column, which merge and sweep --resume check): \
                 run the sweep's shards again"
                    .to_string(),
            ));
        }
        if columns.len() > OLD_LEADING.len() && columns[..OLD_LEADING.len()] == OLD_LEADING {
            return Err(at(
                1,
                "written by an older basecal (no cases, shard, sweep_seed, set and vary columns, which merge checks): \
                 run the sweep's shards again"
                    .to_string(),
            ));
        }
        let not_ours = || {
            at(
                1,
                "the header is not a basecal sweep header (mode,scene,case,trial,...)".to_string(),
            )
        };
        if columns.len() < LEADING.len() + 1 + TRAILING.len()
            || columns[..LEADING.len()] != LEADING
            || columns[columns.len() - TRAILING.len()..] != TRAILING
        {
            return Err(not_ours());
        }
        let first_method = columns
            .iter()
            .position(|c| c.ends_with("_e_tran_mm"))
            .ok_or_else(not_ours)?;
        let vary_keys = columns[LEADING.len() + 1..first_method].to_vec();
        let t = columns.len() - TRAILING.len();
        let calibrated = t >= first_method + KINEMATIC.len() && columns[t - KINEMATIC.len()..t] == KINEMATIC;
        let errors_end = if calibrated { t - KINEMATIC.len() } else { t };
        let methods_end = columns[first_method..errors_end]
            .iter()
            .position(|c| c.ends_with(MODEL_TRAN_SUFFIX))
            .map_or(errors_end, |p| first_method + p);
        let mut methods = Vec::new();
        let mut calibration = None;
        for pair in columns[first_method..methods_end].chunks(2) {
            let name = pair[0].trim_end_matches("_e_tran_mm");
            let method = Method::ALL
                .into_iter()
                .find(|m| m.name() == name)
                .filter(|m| pair.get(1).is_some_and(|c| *c == format!("{}_e_rot_mrad", m.name())))
                .ok_or_else(|| at(1, format!("unexpected columns {pair:?}")))?;
            methods.push(method);
        }
        let with_model_frames = methods_end < errors_end;
        if with_model_frames {
            let expected: Vec<String> = methods
                .iter()
                .flat_map(|m| {
                    [
                        format!("{}{MODEL_TRAN_SUFFIX}", m.name()),
                        format!("{}{MODEL_ROT_SUFFIX}", m.name()),
                    ]
                })
                .collect();
            if columns[methods_end..errors_end] != expected[..] {
                return Err(at(
                    1,
                    format!(
                        "model-frame columns {:?}: expected {expected:?}, one pair per method",
                        &columns[methods_end..errors_end]
                    ),
                ));
            }
        }
        let mut rows = Vec::new();
        for record in records {
            let (line_number, fields) = record?;
            if fields.len() != columns.len() {
                return Err(at(
                    line_number,
                    format!("{} fields, the header has {}", fields.len(), columns.len()),
                ));
            }
            let field = |i: usize| fields[i].as_str();
            let parse_err = |i: usize| at(line_number, format!("{}: '{}' is not a number", columns[i], fields[i]));
            let integer = |i: usize| field(i).parse::<usize>().map_err(|_| parse_err(i));
            let optional = |i: usize| -> Result<Option<f64>> {
                if field(i).is_empty() {
                    Ok(None)
                } else {
                    match field(i).parse::<f64>() {
                        Ok(value) if value.is_finite() => Ok(Some(value)),
                        Ok(_) => Err(at(
                            line_number,
                            format!("{}: '{}' is not a finite number", columns[i], fields[i]),
                        )),
                        Err(_) => Err(parse_err(i)),
                    }
                }
            };
            if Mode::from_label(field(0)).is_none() {
                return Err(at(
                    line_number,
                    format!("mode: '{}' is not physics or {FAST_LABEL}", field(0)),
                ));
            }
            let pair_at = |i: usize| -> Result<Option<MethodErrors>> {
                Ok(match (optional(i)?, optional(i + 1)?) {
                    (Some(e_tran_mm), Some(e_rot_mrad)) => Some(MethodErrors { e_tran_mm, e_rot_mrad }),
                    _ => None,
                })
            };
            let mut row_methods = Vec::with_capacity(methods.len());
            let mut row_model_frames = Vec::with_capacity(methods.len());
            for m in 0..methods.len() {
                row_methods.push(pair_at(first_method + 2 * m)?);
                row_model_frames.push(if with_model_frames {
                    pair_at(methods_end + 2 * m)?
                } else {
                    None
                });
            }
            let kinematics = if calibrated {
                let k = errors_end;
                let mode = Calibration::parse(field(k)).map_err(|e| at(line_number, format!("calibrate: {e}")))?;
                if calibration.is_some_and(|c| c != mode) {
                    return Err(at(
                        line_number,
                        format!("calibrate: '{}' differs from the rows above", field(k)),
                    ));
                }
                calibration = Some(mode);
                let identified = if field(k + 4).is_empty() {
                    None
                } else {
                    Some(integer(k + 4)?)
                };
                identified
                    .map(|identified| -> Result<KinematicRow> {
                        Ok(KinematicRow {
                            zero_rad_max: optional(k + 1)?,
                            origin_m_max: optional(k + 2)?,
                            z_rms: optional(k + 3)?,
                            identified,
                        })
                    })
                    .transpose()?
            } else {
                None
            };
            let (case, trial, trials_per_case, cases) = (integer(2)?, integer(3)?, integer(4)?, integer(5)?);
            if !(1..=MAX_TRIALS).contains(&trials_per_case) {
                return Err(at(
                    line_number,
                    format!("trials_per_case: {trials_per_case} is outside [1, {MAX_TRIALS}]"),
                ));
            }
            if trial >= trials_per_case {
                return Err(at(
                    line_number,
                    format!("trial: {trial} is not below trials_per_case {trials_per_case}"),
                ));
            }
            if case >= MAX_CASES {
                return Err(at(line_number, format!("case: {case} is not below {MAX_CASES}")));
            }
            if case >= cases {
                return Err(at(line_number, format!("case: {case} is not below cases {cases}")));
            }
            if cases.checked_mul(trials_per_case).is_none_or(|n| n > MAX_SWEEP_TRIALS) {
                return Err(at(
                    line_number,
                    format!("cases × trials_per_case: {cases} × {trials_per_case} is above {MAX_SWEEP_TRIALS}"),
                ));
            }
            let shard: Shard = field(6).parse().map_err(|e| at(line_number, format!("shard: {e}")))?;
            // Both below the caps, so the product fits.
            let job = case * trials_per_case + trial;
            if job % shard.count != shard.index - 1 {
                return Err(at(
                    line_number,
                    format!(
                        "shard: case {case} trial {trial} is in shard {} of {}, not {}: the row was edited",
                        job % shard.count + 1,
                        shard.count,
                        shard.index
                    ),
                ));
            }
            let sweep_seed = field(7).parse::<u64>().map_err(|_| parse_err(7))?;
            let digest = field(10);
            if digest.len() != 64 || !digest.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)) {
                return Err(at(
                    line_number,
                    format!("scene_sha256: '{digest}' is not 64 lowercase hex digits"),
                ));
            }
            let seed = field(LEADING.len())
                .parse::<u64>()
                .map_err(|_| parse_err(LEADING.len()))?;
            let expected_seed = trial_seed(sweep_seed, trial);
            if seed != expected_seed {
                return Err(at(
                    line_number,
                    format!(
                        "seed: {seed} is not trial {trial}'s seed in a sweep seeded {sweep_seed} ({expected_seed}): \
                         the row was edited"
                    ),
                ));
            }
            rows.push(TrialRow {
                mode: field(0).to_string(),
                scene: field(1).to_string(),
                case,
                trial,
                trials_per_case,
                cases,
                shard,
                sweep_seed,
                set: field(8).to_string(),
                vary: field(9).to_string(),
                scene_sha256: digest.to_string(),
                seed,
                values: fields[LEADING.len() + 1..first_method].to_vec(),
                methods: row_methods,
                model_frames: row_model_frames,
                ml_pred_tran_mm: optional(t)?,
                ml_pred_rot_mrad: optional(t + 1)?,
                ml_chi2_per_dof: optional(t + 2)?,
                kinematics,
                seating_mean_mm: optional(t + 3)?,
                seating_max_mm: optional(t + 4)?,
                status: field(t + 5).to_string(),
                wall_s: optional(t + 6)?.unwrap_or(0.0),
            });
        }
        if calibrated && calibration.is_none() {
            return Err(at(1, "calibrate columns but no rows".to_string()));
        }
        Ok(SweepTable {
            vary_keys,
            methods,
            calibration,
            rows,
        })
    }

    /// Whether some row has errors between the robots' model bases (then the
    /// results file has their columns).
    pub fn has_model_frames(&self) -> bool {
        self.rows.iter().any(|r| r.model_frames.iter().any(Option::is_some))
    }

    /// The rows of one case.
    pub fn case_rows(&self, case: usize) -> impl Iterator<Item = &TrialRow> {
        self.rows.iter().filter(move |r| r.case == case)
    }

    /// The case indices present, in order.
    pub fn case_indices(&self) -> Vec<usize> {
        let mut cases: Vec<usize> = self.rows.iter().map(|r| r.case).collect();
        cases.dedup();
        cases.sort_unstable();
        cases.dedup();
        cases
    }

    /// A case's label: `key=value ...` of its first row.
    pub fn case_label(&self, case: usize) -> String {
        match self.case_rows(case).next() {
            Some(row) if !self.vary_keys.is_empty() => self
                .vary_keys
                .iter()
                .zip(&row.values)
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" "),
            _ => "(base scene)".to_string(),
        }
    }

    /// A readable summary per case: per method mean, median, p95 and max of
    /// `e_tran` and `e_rot`; `ml`'s predicted RMS against the Monte Carlo RMS;
    /// seating; failures. Fast-mode tables say so on every case.
    pub fn summary(&self) -> String {
        let mut out = String::new();
        let fast = self.rows.iter().any(|r| r.mode == FAST_LABEL);
        if fast && self.calibration.is_some() {
            let _ = writeln!(
                out,
                "FAST MODE, NOT SIMULATED: readings from the stand model and the as-built robots' IK (--calibrate), \
                 seating error drawn from N(0, design.seating_sigma_m²) per axis; no contact physics, servo or teaching error."
            );
        } else if fast {
            let _ = writeln!(
                out,
                "FAST MODE, NOT SIMULATED: readings from the stand model and nominal FK, seating error drawn from \
                 N(0, design.seating_sigma_m²) per axis; no contact physics, servo, teaching or as-built model error."
            );
        }
        for case in self.case_indices() {
            let rows: Vec<&TrialRow> = self.case_rows(case).collect();
            let failed = rows.iter().filter(|r| r.status.starts_with("failed")).count();
            let mode = rows.first().map(|r| r.mode.as_str()).unwrap_or_default();
            let _ = writeln!(
                out,
                "\ncase {case}: {} [{}]: {} trials, {failed} failed",
                crate::names::text_escape(&self.case_label(case)),
                crate::names::text_escape(mode),
                rows.len()
            );
            let _ = writeln!(
                out,
                "  {:<7} {:>5}  {:>9} {:>9} {:>9} {:>9}   {:>9} {:>9} {:>9} {:>9}",
                "method", "n", "e_tran mm", "median", "p95", "max", "e_rot mrad", "median", "p95", "max"
            );
            let method_row = |out: &mut String, name: &str, errors: &dyn Fn(&TrialRow) -> Option<MethodErrors>| {
                let tran: Vec<f64> = rows.iter().filter_map(|r| errors(r).map(|e| e.e_tran_mm)).collect();
                let rot: Vec<f64> = rows.iter().filter_map(|r| errors(r).map(|e| e.e_rot_mrad)).collect();
                let (Some(t), Some(r)) = (box_stats(&tran), box_stats(&rot)) else {
                    let _ = writeln!(out, "  {name:<7} {:>5}  (no solution)", 0);
                    return;
                };
                let _ = writeln!(
                    out,
                    "  {name:<7} {:>5}  {:>9.4} {:>9.4} {:>9.4} {:>9.4}   {:>9.5} {:>9.5} {:>9.5} {:>9.5}",
                    tran.len(),
                    t.mean,
                    t.median,
                    t.p95,
                    t.max,
                    r.mean,
                    r.median,
                    r.p95,
                    r.max
                );
            };
            for (m, method) in self.methods.iter().enumerate() {
                method_row(&mut out, method.name(), &|r| r.methods[m]);
            }
            if self.has_model_frames() {
                let _ = writeln!(
                    out,
                    "  between the robots' model bases (as-built errors no contact tells from a base move folded into the truth):"
                );
                for (m, method) in self.methods.iter().enumerate() {
                    method_row(&mut out, method.name(), &|r| r.model_frames[m]);
                }
            }
            if let Some(check) = self.ml_check(case) {
                let _ = writeln!(
                    out,
                    "  ml predicted vs Monte Carlo{}: RMS e_tran {:.4} mm predicted, {:.4} mm observed (ratio {:.3}); \
                     RMS e_rot {:.5} mrad predicted, {:.5} mrad observed (ratio {:.3})",
                    if check.against_model_frames {
                        " (between the model bases)"
                    } else {
                        ""
                    },
                    check.predicted_tran_mm,
                    check.observed_tran_mm,
                    check.observed_tran_mm / check.predicted_tran_mm,
                    check.predicted_rot_mrad,
                    check.observed_rot_mrad,
                    check.observed_rot_mrad / check.predicted_rot_mrad
                );
            }
            if let (Some(calibration), Some(check)) = (self.calibration, self.kinematic_check(case)) {
                let stat = |values: &[f64], scale: f64, unit: &str| match box_stats(values) {
                    Some(s) => format!("mean {:.4} {unit}, max {:.4} {unit}", s.mean * scale, s.max * scale),
                    None => "none identified".to_string(),
                };
                let _ = writeln!(
                    out,
                    "  ml --calibrate {}: largest identified zero offset error {}; largest origin error {}",
                    calibration.name(),
                    stat(&check.zero_rad_max, 1e3, "mrad"),
                    stat(&check.origin_m_max, 1e3, "mm"),
                );
                if let Some(z) = check.z_rms {
                    let _ = writeln!(
                        out,
                        "  ml --calibrate {}: RMS(error/σ) of the identified parameters {z:.3} over {} parameter \
                         estimates in {} trials (1 when the stated σ is right)",
                        calibration.name(),
                        check.estimates,
                        check.trials
                    );
                }
            }
            let seating: Vec<f64> = rows.iter().filter_map(|r| r.seating_mean_mm).collect();
            if let Some(s) = box_stats(&seating) {
                let _ = writeln!(
                    out,
                    "  seating error: mean {:.4} µm over contacts and trials",
                    s.mean * 1e3
                );
            }
            let mut notes: Vec<(&str, usize)> = Vec::new();
            for status in rows.iter().filter(|r| r.status != "ok").map(|r| r.status.as_str()) {
                match notes.iter_mut().find(|(text, _)| *text == status) {
                    Some((_, count)) => *count += 1,
                    None => notes.push((status, 1)),
                }
            }
            for (text, count) in notes.iter().take(5) {
                let _ = writeln!(out, "  {count} × {}", crate::names::text_escape(text));
            }
            if notes.len() > 5 {
                let _ = writeln!(
                    out,
                    "  … and {} other messages (see the status column)",
                    notes.len() - 5
                );
            }
        }
        out
    }

    /// `ml`'s predicted RMS errors (root mean of the predicted variances)
    /// against the RMS of the observed errors, for one case.
    pub fn ml_check(&self, case: usize) -> Option<MlCheck> {
        let slot = self.methods.iter().position(|m| *m == Method::Ml)?;
        // The solver's σ is of the transform between the bases its models
        // imply: where the readings carry as-built base moves, the observed
        // errors are those against that truth.
        let against_model_frames = self.case_rows(case).any(|r| r.model_frames[slot].is_some());
        // (observed e_tran, predicted e_tran, observed e_rot, predicted e_rot)
        let quads: Vec<[f64; 4]> = self
            .case_rows(case)
            .filter_map(|r| {
                let e = if against_model_frames {
                    r.model_frames[slot]?
                } else {
                    r.methods[slot]?
                };
                Some([e.e_tran_mm, r.ml_pred_tran_mm?, e.e_rot_mrad, r.ml_pred_rot_mrad?])
            })
            .collect();
        if quads.is_empty() {
            return None;
        }
        let rms = |i: usize| (quads.iter().map(|q| q[i].powi(2)).sum::<f64>() / quads.len() as f64).sqrt();
        Some(MlCheck {
            trials: quads.len(),
            against_model_frames,
            observed_tran_mm: rms(0),
            predicted_tran_mm: rms(1),
            observed_rot_mrad: rms(2),
            predicted_rot_mrad: rms(3),
        })
    }
}

/// `ml --calibrate`'s identified parameters against the truth over one case's trials.
#[derive(Debug, Clone, PartialEq)]
pub struct KinematicCheck {
    /// Trials with a calibrated `ml` solution and a known truth.
    pub trials: usize,
    /// Per trial, the largest identified zero offset error, rad.
    pub zero_rad_max: Vec<f64>,
    /// Per trial, the largest identified origin error, m.
    pub origin_m_max: Vec<f64>,
    /// Identified parameter estimates pooled over the trials.
    pub estimates: usize,
    /// RMS of error/σ over those estimates.
    pub z_rms: Option<f64>,
}

impl SweepTable {
    /// The calibrated parameters' errors of one case (`None` without `--calibrate` or truth).
    pub fn kinematic_check(&self, case: usize) -> Option<KinematicCheck> {
        self.calibration?;
        let rows: Vec<KinematicRow> = self.case_rows(case).filter_map(|r| r.kinematics).collect();
        if rows.is_empty() {
            return None;
        }
        let estimates: usize = rows.iter().map(|k| k.identified).sum();
        let sum: f64 = rows
            .iter()
            .filter_map(|k| k.z_rms.map(|z| z * z * k.identified as f64))
            .sum();
        Some(KinematicCheck {
            trials: rows.len(),
            zero_rad_max: rows.iter().filter_map(|k| k.zero_rad_max).collect(),
            origin_m_max: rows.iter().filter_map(|k| k.origin_m_max).collect(),
            estimates,
            z_rms: (estimates > 0).then(|| (sum / estimates as f64).sqrt()),
        })
    }
}

/// `ml`'s prediction against the Monte Carlo scatter of one case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MlCheck {
    /// Trials with an `ml` solution.
    pub trials: usize,
    /// Whether the observed errors are against the truth between the robots'
    /// model bases (the readings carry as-built base moves).
    pub against_model_frames: bool,
    /// RMS of the observed `e_tran`, mm.
    pub observed_tran_mm: f64,
    /// Root mean of the predicted `e_tran` variances, mm.
    pub predicted_tran_mm: f64,
    /// RMS of the observed `e_rot`, mrad.
    pub observed_rot_mrad: f64,
    /// Root mean of the predicted `e_rot` variances, mrad.
    pub predicted_rot_mrad: f64,
}

/// The number of trials a sweep (or its shard) runs over `cases` cases.
pub fn trials_in_shard(spec: &SweepSpec, cases: usize) -> usize {
    let total = cases * spec.trials;
    match spec.shard {
        Some(s) => total / s.count + usize::from(total % s.count >= s.index),
        None => total,
    }
}

/// What a refusal of `--resume` tells the user to do.
const RESUME_HINT: &str = "not this sweep's rows: resume with the flags it was written with, \
                           or start again with --force instead of --resume";

/// Reads back, for `sweep --resume`, a results file this sweep wrote in
/// part (`FILE.partial`, its header as [`SweepTable::partial_header`]) or
/// in full (`FILE`, as [`SweepTable::to_csv`]): checks its header against
/// the sweep's columns and every row against the sweep (scene and its
/// `scene_sha256`, mode, trial and case counts, shard, `--set`, `--vary`,
/// seed, varied values), and that no trial is there twice; returns its rows.
/// Errors name the file, the row and what differs, in the file and in this sweep.
pub fn read_resumed(text: &str, path: &Path, spec: &SweepSpec, cases: &[Case]) -> Result<Vec<TrialRow>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = match reader.records().next() {
        Some(Ok(record)) => record.iter().map(|c| cell_text(c).to_string()).collect(),
        Some(Err(e)) => return Err(Error::invalid(path, "line 1", format!("not CSV: {e}"))),
        None => return Ok(Vec::new()),
    };
    let table = empty_table(spec);
    let (with, without) = (table.columns_with(true), table.columns_with(false));
    if header != with && header != without {
        let expected = if path.extension().is_some_and(|e| e == "partial") {
            &with
        } else {
            &without
        };
        let i = (0..header.len().max(expected.len()))
            .find(|&i| header.get(i) != expected.get(i))
            .unwrap_or(0);
        let name = |c: Option<&String>| c.map_or_else(|| "(none)".to_string(), |c| format!("'{c}'"));
        return Err(Error::invalid(
            path,
            "header",
            format!(
                "column {} is {} in the file, {} in this sweep (another --method, --calibrate or --vary): {RESUME_HINT}",
                i + 1,
                name(header.get(i)),
                name(expected.get(i))
            ),
        ));
    }
    if text.lines().nth(1).is_none() {
        return Ok(Vec::new());
    }
    let read = SweepTable::from_csv(text, path)?;
    let shard = spec.shard.unwrap_or(Shard { index: 1, count: 1 });
    let (set, vary) = (set_words(&spec.overrides), vary_words(&spec.varies));
    let quoted = |s: &str| {
        if s.is_empty() {
            "(none)".to_string()
        } else {
            format!("'{s}'")
        }
    };
    for row in &read.rows {
        let Some(case) = cases.get(row.case).filter(|_| row.cases == cases.len()) else {
            return Err(Error::invalid(
                path,
                format!("case {} trial {}", row.case, row.trial),
                format!(
                    "cases {} in the file, {} in this sweep: {RESUME_HINT}",
                    row.cases,
                    cases.len()
                ),
            ));
        };
        let fields: [(&str, String, String); 9] = [
            ("scene", quoted(&row.scene), quoted(&case.scene.name)),
            ("mode", row.mode.clone(), spec.mode.label().to_string()),
            (
                "trials_per_case",
                row.trials_per_case.to_string(),
                spec.trials.to_string(),
            ),
            (
                "shard",
                format!("--shard {}/{}", row.shard.index, row.shard.count),
                format!("--shard {}/{}", shard.index, shard.count),
            ),
            ("--set", quoted(&row.set), quoted(&set)),
            ("--vary", quoted(&row.vary), quoted(&vary)),
            ("sweep_seed", row.sweep_seed.to_string(), case.scene.seed.to_string()),
            (
                "varied values",
                quoted(&row.values.join(" ")),
                quoted(&case.values.join(" ")),
            ),
            (
                "scene_sha256",
                row.scene_sha256.clone(),
                format!(
                    "{} (the scene, after --set and --vary, or a robot file it names has changed)",
                    case.scene_sha256
                ),
            ),
        ];
        let differs = |(name, file, this): &(&str, String, String)| {
            if *name == "scene_sha256" {
                row.scene_sha256 != case.scene_sha256
            } else {
                file != this
            }
        };
        if let Some((name, file, this)) = fields.iter().find(|f| differs(f)) {
            return Err(Error::invalid(
                path,
                format!("case {} trial {}", row.case, row.trial),
                format!("{name} {file} in the file, {this} in this sweep: {RESUME_HINT}"),
            ));
        }
    }
    if read.rows.iter().any(|r| r.kinematics.is_some()) && read.calibration != spec.calibration {
        return Err(Error::invalid(
            path,
            "calibrate",
            format!("another --calibrate: {RESUME_HINT}"),
        ));
    }
    let mut rows = read.rows;
    rows.sort_by_key(|r| (r.case, r.trial));
    if let Some(pair) = rows
        .windows(2)
        .find(|p| (p[0].case, p[0].trial) == (p[1].case, p[1].trial))
    {
        return Err(Error::invalid(
            path,
            format!("case {} trial {}", pair[1].case, pair[1].trial),
            "twice in the file: it was edited, or written by two sweeps at once",
        ));
    }
    Ok(rows)
}

/// What every row of one sweep shares, named as a message shows it: the
/// first field in which `row` differs from `first`, as (name, row's, first's).
fn sweep_difference(row: &TrialRow, first: &TrialRow, seed_varied: bool) -> Option<(&'static str, String, String)> {
    let quoted = |s: &str| {
        if s.is_empty() {
            "(none)".to_string()
        } else {
            format!("'{s}'")
        }
    };
    let fields: [(&'static str, String, String); 8] = [
        ("scene", quoted(&row.scene), quoted(&first.scene)),
        ("mode", row.mode.clone(), first.mode.clone()),
        (
            "trials_per_case",
            row.trials_per_case.to_string(),
            first.trials_per_case.to_string(),
        ),
        ("cases", row.cases.to_string(), first.cases.to_string()),
        (
            "shard count",
            format!("--shard K/{}", row.shard.count),
            format!("--shard K/{}", first.shard.count),
        ),
        ("--set", quoted(&row.set), quoted(&first.set)),
        ("--vary", quoted(&row.vary), quoted(&first.vary)),
        (
            "sweep_seed",
            if seed_varied {
                String::new()
            } else {
                row.sweep_seed.to_string()
            },
            if seed_varied {
                String::new()
            } else {
                first.sweep_seed.to_string()
            },
        ),
    ];
    fields.into_iter().find(|(_, a, b)| a != b)
}

/// Merges shard tables (with the files they came from) into the table of the
/// whole sweep: same columns, the same sweep in every row (scene, mode,
/// trial and case counts, shard count, `--set`, `--vary`, seed), no trial
/// twice, every trial present; a missing shard is named. The merged rows
/// are those of the unsharded sweep (shard `1/1`).
pub fn merge(tables: &[(PathBuf, SweepTable)]) -> Result<SweepTable> {
    let Some((first_path, first)) = tables.first() else {
        return Err(Error::invalid("", "merge", "no results files given"));
    };
    let Some(expected) = first.rows.first() else {
        return Err(Error::invalid(first_path, "", "no trials in this file"));
    };
    let seed_varied = first.vary_keys.iter().any(|k| k == "seed");
    let mut rows: Vec<(TrialRow, &Path)> = Vec::new();
    for (path, table) in tables {
        if table.columns() != first.columns() {
            return Err(Error::invalid(
                path,
                "header",
                format!(
                    "its columns differ from {}'s: not shards of one sweep",
                    crate::names::text_escape(&first_path.display().to_string())
                ),
            ));
        }
        if table.rows.is_empty() {
            return Err(Error::invalid(path, "", "no trials in this file"));
        }
        for row in &table.rows {
            if let Some(("shard count", ..)) = sweep_difference(row, expected, seed_varied) {
                return Err(Error::invalid(
                    path,
                    format!("case {} trial {}", row.case, row.trial),
                    format!(
                        "shard {} of {}, but {} is a shard of {}: a leftover of a sweep with another --shard count; \
                         give merge the {} shards of one sweep",
                        row.shard.index,
                        row.shard.count,
                        first_path.display(),
                        expected.shard.count,
                        expected.shard.count
                    ),
                ));
            }
            if let Some((name, this, theirs)) = sweep_difference(row, expected, seed_varied) {
                return Err(Error::invalid(
                    path,
                    format!("case {} trial {}", row.case, row.trial),
                    format!(
                        "{name} {this}, but {} has {name} {theirs}: not shards of one sweep",
                        first_path.display()
                    ),
                ));
            }
        }
        rows.extend(table.rows.iter().cloned().map(|r| (r, path.as_path())));
    }
    rows.sort_by_key(|(r, _)| (r.case, r.trial));
    for pair in rows.windows(2) {
        let ((a, a_path), (b, b_path)) = (&pair[0], &pair[1]);
        if (a.case, a.trial) == (b.case, b.trial) {
            return Err(Error::invalid(
                b_path,
                format!("case {} trial {}", b.case, b.trial),
                format!(
                    "also in {}: a shard was given twice or shards overlap",
                    a_path.display()
                ),
            ));
        }
        if a.case == b.case
            && (a.values != b.values || a.sweep_seed != b.sweep_seed || a.scene_sha256 != b.scene_sha256)
        {
            let (what, this, theirs) = if a.values != b.values {
                ("varied values", b.values.join(" "), a.values.join(" "))
            } else if a.sweep_seed != b.sweep_seed {
                ("sweep_seed", b.sweep_seed.to_string(), a.sweep_seed.to_string())
            } else {
                (
                    "scene_sha256 (the scene after --set and --vary, and its robot files)",
                    b.scene_sha256.clone(),
                    a.scene_sha256.clone(),
                )
            };
            return Err(Error::invalid(
                b_path,
                format!("case {}", b.case),
                format!(
                    "its {what} {this} {} from {}'s {theirs}: not shards of one sweep",
                    if what == "varied values" { "differ" } else { "differs" },
                    a_path.display()
                ),
            ));
        }
    }
    if let Some((path, _)) = tables.iter().find(|(_, t)| t.calibration != first.calibration) {
        return Err(Error::invalid(
            path,
            "calibrate",
            format!(
                "its --calibrate differs from {}'s: not shards of one sweep",
                first_path.display()
            ),
        ));
    }
    // Every trial of the sweep, by its job index (case-major), once.
    let (cases, trials, shards) = (expected.cases, expected.trials_per_case, expected.shard.count);
    let total = cases * trials;
    if rows.len() != total {
        let mut present = vec![false; total];
        for (row, _) in &rows {
            present[row.case * trials + row.trial] = true;
        }
        let shard_file = |k: usize| {
            rows.iter()
                .find(|(r, _)| r.shard.index == k)
                .map(|(_, path)| path.display().to_string())
        };
        let missing: Vec<usize> = (0..total).filter(|j| !present[*j]).collect();
        let mut missing_shards: Vec<usize> = missing.iter().map(|j| j % shards + 1).collect();
        missing_shards.sort_unstable();
        missing_shards.dedup();
        let first_missing = |k: usize| {
            missing
                .iter()
                .find(|j| *j % shards + 1 == k)
                .map_or_else(String::new, |j| format!("case {} trial {}", j / trials, j % trials))
        };
        let absent: Vec<usize> = missing_shards
            .iter()
            .copied()
            .filter(|k| shard_file(*k).is_none())
            .collect();
        let message = if let Some(&k) = absent.first() {
            let list: Vec<String> = absent.iter().map(ToString::to_string).collect();
            format!(
                "{} of {total} trials present: shard{} {} of {shards} missing (no file given holds {}; its first trial: {})",
                rows.len(),
                if absent.len() > 1 { "s" } else { "" },
                list.join(", "),
                if absent.len() > 1 { "their trials" } else { "its trials" },
                first_missing(k)
            )
        } else {
            let k = missing_shards[0];
            format!(
                "{} of {total} trials present: shard {k} of {shards} ({}) lacks {} of its trials (the first: {}): rows were removed",
                rows.len(),
                shard_file(k).unwrap_or_default(),
                missing.iter().filter(|j| *j % shards + 1 == k).count(),
                first_missing(k)
            )
        };
        return Err(Error::invalid(first_path, "merge", message));
    }
    let rows = rows
        .into_iter()
        .map(|(mut r, _)| {
            r.shard = Shard { index: 1, count: 1 };
            r
        })
        .collect();
    Ok(SweepTable {
        vary_keys: first.vary_keys.clone(),
        methods: first.methods.clone(),
        calibration: first.calibration,
        rows,
    })
}

/// Box plots of `e_tran` and `e_rot` per case and method, as an SVG document;
/// with errors between the robots' model bases in the table, their two
/// panels follow.
pub fn plot_svg(table: &SweepTable) -> String {
    use super::plot::{BoxGroup, BoxSeries, Panel, box_plots_svg};
    let panel = |title: &str, y_label: &str, model_frames: bool, value: &dyn Fn(&MethodErrors) -> f64| Panel {
        title: title.to_string(),
        y_label: y_label.to_string(),
        groups: table
            .case_indices()
            .into_iter()
            .map(|case| BoxGroup {
                label: table.case_label(case),
                series: table
                    .methods
                    .iter()
                    .enumerate()
                    .map(|(m, method)| BoxSeries {
                        label: method.name().to_string(),
                        values: table
                            .case_rows(case)
                            .filter_map(|r| {
                                let errors = if model_frames {
                                    &r.model_frames[m]
                                } else {
                                    &r.methods[m]
                                };
                                errors.as_ref().map(value)
                            })
                            .collect(),
                    })
                    .collect(),
                markers: Vec::new(),
            })
            .collect(),
    };
    let mut panels = vec![
        panel("translation error e_tran", "e_tran (mm)", false, &|e| e.e_tran_mm),
        panel(
            "rotation error e_rot (the paper's metric)",
            "e_rot (mrad)",
            false,
            &|e| e.e_rot_mrad,
        ),
    ];
    if table.has_model_frames() {
        panels.push(panel(
            "e_tran between the robots' model bases",
            "e_tran (mm)",
            true,
            &|e| e.e_tran_mm,
        ));
        panels.push(panel(
            "e_rot between the robots' model bases",
            "e_rot (mrad)",
            true,
            &|e| e.e_rot_mrad,
        ));
    }
    let scene = table.rows.first().map(|r| r.scene.as_str()).unwrap_or_default();
    let mode = table.rows.first().map(|r| r.mode.as_str()).unwrap_or_default();
    let subtitle = if mode == FAST_LABEL {
        "FAST MODE, NOT SIMULATED: stand model + nominal FK, seating drawn from N(0, σ²)".to_string()
    } else {
        "physics episodes (rapier): readings from the simulated contacts".to_string()
    };
    box_plots_svg(
        &format!("basecal sweep of {scene} [{mode}], {} trials", table.rows.len()),
        &subtitle,
        &panels,
    )
}
