//! A sweep's rows ([`TrialRow`], one per trial) and their table
//! ([`SweepTable`]): the results file (CSV) written and read back.

use std::path::Path;
use std::str::FromStr;

use super::{MAX_CASES, MAX_SWEEP_TRIALS, MAX_TRIALS, trial_seed};
use crate::error::{Error, Result};
use crate::readings::Readings;
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, Solution};
use crate::study::fast::FAST_LABEL;

/// Physics episodes or fast (not simulated) readings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Every trial is a rapier episode of the scene.
    Physics,
    /// Readings from the stand model and nominal FK (see [`crate::study::fast`]).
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

    /// The mode whose [`Mode::label`] is `label`.
    pub fn from_label(label: &str) -> Option<Mode> {
        [Mode::Physics, Mode::Fast].into_iter().find(|m| m.label() == label)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

impl serde::Serialize for Mode {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.label())
    }
}

/// How a trial ended: the `status` column, `ok`, `ok; <method>: <why>; ...`
/// or `failed: <error>` (its [`std::fmt::Display`]).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Status {
    /// Every method solved (`ok`).
    Ok,
    /// The readings were made, but some methods did not solve: the text
    /// after `ok; ` (`<method>: <why>`, joined by `; `).
    Unsolved(String),
    /// The trial failed as a whole, no method ran: the error's text (after `failed: `).
    Failed(String),
}

impl Status {
    /// Whether the trial failed as a whole.
    pub fn is_failed(&self) -> bool {
        matches!(self, Status::Failed(_))
    }

    /// The status whose text is `text` (`None`: not a status basecal writes).
    pub fn parse(text: &str) -> Option<Status> {
        if text == "ok" {
            Some(Status::Ok)
        } else if let Some(problems) = text.strip_prefix("ok; ") {
            Some(Status::Unsolved(problems.to_string()))
        } else {
            text.strip_prefix("failed: ")
                .map(|error| Status::Failed(error.to_string()))
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Status::Ok => f.write_str("ok"),
            Status::Unsolved(problems) => write!(f, "ok; {problems}"),
            Status::Failed(error) => write!(f, "failed: {error}"),
        }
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
    /// Physics or fast (the `mode` column: `physics` or `fast (not simulated)`).
    pub mode: Mode,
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
    /// The SHA-256 of the case's effective scene ([`super::Case::scene_sha256`]).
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
    pub status: Status,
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

/// One column of the results file. [`SweepTable::column_spec`] lists a
/// table's columns in order; each column names itself ([`Column::name`]),
/// writes its cell from a row ([`Column::cell`]) and reads it back
/// (`Column::read`), so the CSV writer, the CSV reader and the Rerun
/// recording (`record::write_sweep`, through [`Column::value`]) share one
/// spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// `mode`: [`Mode::label`].
    Mode,
    /// `scene`: the scene's name.
    Scene,
    /// `case`: the case index.
    Case,
    /// `trial`: the trial index within the case.
    Trial,
    /// `trials_per_case`.
    TrialsPerCase,
    /// `cases`: the cases in the whole sweep.
    Cases,
    /// `shard`: `K/N`.
    Shard,
    /// `sweep_seed`: the case's scene seed.
    SweepSeed,
    /// `set`: the sweep's `--set` changes as shell words.
    Set,
    /// `vary`: the sweep's `--vary` flags as shell words.
    Vary,
    /// `scene_sha256`: the case's effective scene's digest.
    SceneSha256,
    /// `seed`: the trial's seed.
    Seed,
    /// The value of the `--vary` key with this index, as typed (named by the key).
    Value(usize),
    /// `<method>_e_tran_mm` of the method in this slot of the table, or with
    /// `model_frames` `<method>_e_tran_model_mm` (between the robots' model bases).
    ETran {
        /// The method's slot in [`SweepTable::methods`].
        method: usize,
        /// Against the truth between the robots' model bases.
        model_frames: bool,
    },
    /// `<method>_e_rot_mrad`, or with `model_frames` `<method>_e_rot_model_mrad`.
    ERot {
        /// The method's slot in [`SweepTable::methods`].
        method: usize,
        /// Against the truth between the robots' model bases.
        model_frames: bool,
    },
    /// `calibrate` (with `--calibrate` only): its mode.
    Calibrate,
    /// `ml_zero_rad_max`.
    ZeroRadMax,
    /// `ml_origin_m_max`.
    OriginMMax,
    /// `ml_param_z_rms`.
    ParamZRms,
    /// `ml_params_identified`.
    ParamsIdentified,
    /// `ml_pred_tran_mm`.
    MlPredTranMm,
    /// `ml_pred_rot_mrad`.
    MlPredRotMrad,
    /// `ml_chi2_per_dof`.
    MlChi2PerDof,
    /// `seating_mean_mm`.
    SeatingMeanMm,
    /// `seating_max_mm`.
    SeatingMaxMm,
    /// `status`: [`Status`]'s text.
    Status,
    /// `wall_s`: the trial's wall time (the one column that differs between runs).
    WallS,
}

/// The columns before the `--vary` values.
const LEADING: [Column; 12] = [
    Column::Mode,
    Column::Scene,
    Column::Case,
    Column::Trial,
    Column::TrialsPerCase,
    Column::Cases,
    Column::Shard,
    Column::SweepSeed,
    Column::Set,
    Column::Vary,
    Column::SceneSha256,
    Column::Seed,
];

/// The columns `--calibrate` adds after the methods' (the mode, then `ml`'s
/// identified parameters against the truth).
const KINEMATIC: [Column; 5] = [
    Column::Calibrate,
    Column::ZeroRadMax,
    Column::OriginMMax,
    Column::ParamZRms,
    Column::ParamsIdentified,
];

/// The last columns.
const TRAILING: [Column; 7] = [
    Column::MlPredTranMm,
    Column::MlPredRotMrad,
    Column::MlChi2PerDof,
    Column::SeatingMeanMm,
    Column::SeatingMaxMm,
    Column::Status,
    Column::WallS,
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

/// A row being read back, cell by cell ([`Column::read`]), before the
/// checks across its cells.
impl TrialRow {
    /// A row with `methods` method slots and `values` case values, every
    /// result empty and its status `ok`: what a trial's row or a CSV row's
    /// reading starts from.
    pub(crate) fn blank(methods: usize, values: usize) -> TrialRow {
        TrialRow {
            mode: Mode::Physics,
            scene: String::new(),
            case: 0,
            trial: 0,
            trials_per_case: 0,
            cases: 0,
            shard: Shard { index: 1, count: 1 },
            sweep_seed: 0,
            set: String::new(),
            vary: String::new(),
            scene_sha256: String::new(),
            seed: 0,
            values: vec![String::new(); values],
            methods: vec![None; methods],
            model_frames: vec![None; methods],
            ml_pred_tran_mm: None,
            ml_pred_rot_mrad: None,
            ml_chi2_per_dof: None,
            kinematics: None,
            seating_mean_mm: None,
            seating_max_mm: None,
            status: Status::Ok,
            wall_s: 0.0,
        }
    }
}

struct RowDraft {
    /// The row, its fields filled as their cells are read.
    row: TrialRow,
    /// Per method slot (then per slot between the model bases), `e_tran` and `e_rot`.
    errors: Vec<[Option<f64>; 2]>,
    /// The `calibrate` cell.
    calibrate: Option<Calibration>,
    /// `ml_zero_rad_max`, `ml_origin_m_max`, `ml_param_z_rms`.
    kinematic: [Option<f64>; 3],
    /// `ml_params_identified` (empty: no truth, no kinematic row).
    identified: Option<usize>,
}

impl RowDraft {
    /// An empty row of a table with `methods` methods and `values` `--vary` keys.
    fn new(methods: usize, values: usize) -> RowDraft {
        RowDraft {
            row: TrialRow::blank(methods, values),
            errors: vec![[None, None]; 2 * methods],
            calibrate: None,
            kinematic: [None; 3],
            identified: None,
        }
    }

    /// The row, its method errors (a pair where both cells are there) and
    /// kinematic row (where `ml_params_identified` is) put together.
    fn finish(mut self) -> TrialRow {
        let methods = self.row.methods.len();
        for (slot, [tran, rot]) in self.errors.into_iter().enumerate() {
            let errors = match (tran, rot) {
                (Some(e_tran_mm), Some(e_rot_mrad)) => Some(MethodErrors { e_tran_mm, e_rot_mrad }),
                _ => None,
            };
            if slot < methods {
                self.row.methods[slot] = errors;
            } else {
                self.row.model_frames[slot - methods] = errors;
            }
        }
        let [zero_rad_max, origin_m_max, z_rms] = self.kinematic;
        self.row.kinematics = self.identified.map(|identified| KinematicRow {
            zero_rad_max,
            origin_m_max,
            z_rms,
            identified,
        });
        self.row
    }
}

/// An empty cell as `None`, else a finite number.
fn optional_number(name: &str, cell: &str) -> std::result::Result<Option<f64>, String> {
    if cell.is_empty() {
        return Ok(None);
    }
    match cell.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(Some(value)),
        Ok(_) => Err(format!("{name}: '{cell}' is not a finite number")),
        Err(_) => Err(format!("{name}: '{cell}' is not a number")),
    }
}

/// A cell holding a whole number.
fn whole<T: FromStr>(name: &str, cell: &str) -> std::result::Result<T, String> {
    cell.parse::<T>()
        .map_err(|_| format!("{name}: '{cell}' is not a number"))
}

/// An optional number as a cell: the shortest text that reads back to the same `f64`, or empty.
fn number(value: Option<f64>) -> String {
    value.map(|v| v.to_string()).unwrap_or_default()
}

impl Column {
    /// The name of a column that does not depend on the table (`None` for
    /// the `--vary` values' and the methods' columns).
    pub fn fixed_name(self) -> Option<&'static str> {
        Some(match self {
            Column::Mode => "mode",
            Column::Scene => "scene",
            Column::Case => "case",
            Column::Trial => "trial",
            Column::TrialsPerCase => "trials_per_case",
            Column::Cases => "cases",
            Column::Shard => "shard",
            Column::SweepSeed => "sweep_seed",
            Column::Set => "set",
            Column::Vary => "vary",
            Column::SceneSha256 => "scene_sha256",
            Column::Seed => "seed",
            Column::Calibrate => "calibrate",
            Column::ZeroRadMax => "ml_zero_rad_max",
            Column::OriginMMax => "ml_origin_m_max",
            Column::ParamZRms => "ml_param_z_rms",
            Column::ParamsIdentified => "ml_params_identified",
            Column::MlPredTranMm => "ml_pred_tran_mm",
            Column::MlPredRotMrad => "ml_pred_rot_mrad",
            Column::MlChi2PerDof => "ml_chi2_per_dof",
            Column::SeatingMeanMm => "seating_mean_mm",
            Column::SeatingMaxMm => "seating_max_mm",
            Column::Status => "status",
            Column::WallS => "wall_s",
            Column::Value(_) | Column::ETran { .. } | Column::ERot { .. } => return None,
        })
    }

    /// A method column's quantity, its name after `<method>_`
    /// (`e_tran_mm`, `e_rot_mrad`, `e_tran_model_mm`, `e_rot_model_mrad`).
    pub fn quantity(self) -> Option<&'static str> {
        match self {
            Column::ETran {
                model_frames: false, ..
            } => Some("e_tran_mm"),
            Column::ERot {
                model_frames: false, ..
            } => Some("e_rot_mrad"),
            Column::ETran { model_frames: true, .. } => Some("e_tran_model_mm"),
            Column::ERot { model_frames: true, .. } => Some("e_rot_model_mrad"),
            _ => None,
        }
    }

    /// The column's name in the header of `table`'s results file.
    pub fn name(self, table: &SweepTable) -> String {
        match self {
            Column::Value(i) => table.vary_keys.get(i).cloned().unwrap_or_default(),
            Column::ETran { method, .. } | Column::ERot { method, .. } => format!(
                "{}_{}",
                table.methods.get(method).map_or("", |m| m.name()),
                self.quantity().unwrap_or_default()
            ),
            _ => self.fixed_name().unwrap_or_default().to_string(),
        }
    }

    /// A numeric column's value in `row` (`None` where the cell is empty,
    /// and for the columns that do not hold a measured number).
    pub fn value(self, row: &TrialRow) -> Option<f64> {
        let kinematics = row.kinematics;
        match self {
            Column::ETran { method, model_frames } | Column::ERot { method, model_frames } => {
                let errors = if model_frames { &row.model_frames } else { &row.methods };
                let errors = errors.get(method).copied().flatten()?;
                Some(if matches!(self, Column::ETran { .. }) {
                    errors.e_tran_mm
                } else {
                    errors.e_rot_mrad
                })
            }
            Column::ZeroRadMax => kinematics.and_then(|k| k.zero_rad_max),
            Column::OriginMMax => kinematics.and_then(|k| k.origin_m_max),
            Column::ParamZRms => kinematics.and_then(|k| k.z_rms),
            Column::MlPredTranMm => row.ml_pred_tran_mm,
            Column::MlPredRotMrad => row.ml_pred_rot_mrad,
            Column::MlChi2PerDof => row.ml_chi2_per_dof,
            Column::SeatingMeanMm => row.seating_mean_mm,
            Column::SeatingMaxMm => row.seating_max_mm,
            Column::WallS => Some(row.wall_s),
            _ => None,
        }
    }

    /// The cell of `row` in this column of `table`'s results file (before
    /// the CSV's quoting and its leading `'` for cells a spreadsheet would evaluate).
    pub fn cell(self, table: &SweepTable, row: &TrialRow) -> String {
        match self {
            Column::Mode => row.mode.label().to_string(),
            Column::Scene => row.scene.clone(),
            Column::Case => row.case.to_string(),
            Column::Trial => row.trial.to_string(),
            Column::TrialsPerCase => row.trials_per_case.to_string(),
            Column::Cases => row.cases.to_string(),
            Column::Shard => format!("{}/{}", row.shard.index, row.shard.count),
            Column::SweepSeed => row.sweep_seed.to_string(),
            Column::Set => row.set.clone(),
            Column::Vary => row.vary.clone(),
            Column::SceneSha256 => row.scene_sha256.clone(),
            Column::Seed => row.seed.to_string(),
            Column::Value(i) => row.values.get(i).cloned().unwrap_or_default(),
            Column::Calibrate => table.calibration.map(|c| c.name().to_string()).unwrap_or_default(),
            Column::ParamsIdentified => row.kinematics.map(|k| k.identified.to_string()).unwrap_or_default(),
            Column::Status => row.status.to_string(),
            Column::WallS => row.wall_s.to_string(),
            _ => number(self.value(row)),
        }
    }

    /// Reads `cell` (the text of the column named `name`) into `draft`;
    /// the error says what is wrong with the value, naming the column.
    fn read(self, name: &str, cell: &str, draft: &mut RowDraft) -> std::result::Result<(), String> {
        let row = &mut draft.row;
        let methods = row.methods.len();
        match self {
            Column::Mode => {
                row.mode =
                    Mode::from_label(cell).ok_or_else(|| format!("mode: '{cell}' is not physics or {FAST_LABEL}"))?;
            }
            Column::Scene => row.scene = cell.to_string(),
            Column::Case => row.case = whole(name, cell)?,
            Column::Trial => row.trial = whole(name, cell)?,
            Column::TrialsPerCase => row.trials_per_case = whole(name, cell)?,
            Column::Cases => row.cases = whole(name, cell)?,
            Column::Shard => row.shard = cell.parse().map_err(|e| format!("shard: {e}"))?,
            Column::SweepSeed => row.sweep_seed = whole(name, cell)?,
            Column::Set => row.set = cell.to_string(),
            Column::Vary => row.vary = cell.to_string(),
            Column::SceneSha256 => {
                if cell.len() != 64 || !cell.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)) {
                    return Err(format!("scene_sha256: '{cell}' is not 64 lowercase hex digits"));
                }
                row.scene_sha256 = cell.to_string();
            }
            Column::Seed => row.seed = whole(name, cell)?,
            Column::Value(i) => {
                if let Some(value) = row.values.get_mut(i) {
                    *value = cell.to_string();
                }
            }
            Column::ETran { method, model_frames } | Column::ERot { method, model_frames } => {
                let slot = method + if model_frames { methods } else { 0 };
                let half = usize::from(matches!(self, Column::ERot { .. }));
                if let Some(pair) = draft.errors.get_mut(slot) {
                    pair[half] = optional_number(name, cell)?;
                }
            }
            Column::Calibrate => {
                draft.calibrate = Some(Calibration::parse(cell).map_err(|e| format!("calibrate: {e}"))?);
            }
            Column::ZeroRadMax => draft.kinematic[0] = optional_number(name, cell)?,
            Column::OriginMMax => draft.kinematic[1] = optional_number(name, cell)?,
            Column::ParamZRms => draft.kinematic[2] = optional_number(name, cell)?,
            Column::ParamsIdentified => {
                draft.identified = if cell.is_empty() {
                    None
                } else {
                    Some(whole(name, cell)?)
                };
            }
            Column::MlPredTranMm => row.ml_pred_tran_mm = optional_number(name, cell)?,
            Column::MlPredRotMrad => row.ml_pred_rot_mrad = optional_number(name, cell)?,
            Column::MlChi2PerDof => row.ml_chi2_per_dof = optional_number(name, cell)?,
            Column::SeatingMeanMm => row.seating_mean_mm = optional_number(name, cell)?,
            Column::SeatingMaxMm => row.seating_max_mm = optional_number(name, cell)?,
            Column::Status => {
                row.status = Status::parse(cell)
                    .ok_or_else(|| format!("status: '{cell}' is not ok, 'ok; <method>: <why>' or 'failed: <error>'"))?;
            }
            Column::WallS => row.wall_s = optional_number(name, cell)?.unwrap_or(0.0),
        }
        Ok(())
    }
}

/// The columns of a table with `values` `--vary` keys and `methods`
/// methods, with or without the model-frame errors and the kinematic columns.
fn column_spec(values: usize, methods: usize, model_frames: bool, calibrated: bool) -> Vec<Column> {
    let mut columns = LEADING.to_vec();
    columns.extend((0..values).map(Column::Value));
    let errors = |model_frames: bool| {
        (0..methods).flat_map(move |method| {
            [
                Column::ETran { method, model_frames },
                Column::ERot { method, model_frames },
            ]
        })
    };
    columns.extend(errors(false));
    if model_frames {
        columns.extend(errors(true));
    }
    if calibrated {
        columns.extend(KINEMATIC);
    }
    columns.extend(TRAILING);
    columns
}

/// Whether `names` are the fixed columns `spec`.
fn named(names: &[String], spec: &[Column]) -> bool {
    names.len() == spec.len() && names.iter().zip(spec).all(|(n, c)| c.fixed_name() == Some(n.as_str()))
}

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
pub(super) fn cell_text(cell: &str) -> &str {
    cell.strip_prefix('\'').unwrap_or(cell)
}

impl SweepTable {
    /// The header line's columns.
    pub fn columns(&self) -> Vec<String> {
        self.columns_with(self.has_model_frames())
    }

    /// The columns of this table's results file, with or without those of
    /// the errors between the robots' model bases.
    pub fn column_spec(&self, model_frames: bool) -> Vec<Column> {
        column_spec(
            self.vary_keys.len(),
            self.methods.len(),
            model_frames,
            self.calibration.is_some(),
        )
    }

    /// The column names, with or without those of the errors between the robots' model bases.
    pub(super) fn columns_with(&self, model_frames: bool) -> Vec<String> {
        self.column_spec(model_frames)
            .into_iter()
            .map(|c| c.name(self))
            .collect()
    }

    /// A row's fields as written (before [`csv_cell`]).
    fn record(&self, row: &TrialRow, model_frames: bool) -> Vec<String> {
        self.column_spec(model_frames)
            .into_iter()
            .map(|c| c.cell(self, row))
            .collect()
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
    /// crate): the header gives the layout ([`Self::column_spec`]), each
    /// cell is read by its [`Column`], then each row is checked as a whole;
    /// errors name the file, line and column.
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
        let (mut table, model_frames) = Self::layout(&columns).map_err(|message| at(1, message))?;
        let spec = table.column_spec(model_frames);
        let calibrate_at = spec.iter().position(|c| *c == Column::Calibrate);
        let mut calibration = None;
        for record in records {
            let (line_number, fields) = record?;
            if fields.len() != columns.len() {
                return Err(at(
                    line_number,
                    format!("{} fields, the header has {}", fields.len(), columns.len()),
                ));
            }
            let mut draft = RowDraft::new(table.methods.len(), table.vary_keys.len());
            for ((column, name), cell) in spec.iter().zip(&columns).zip(&fields) {
                column
                    .read(name, cell, &mut draft)
                    .map_err(|message| at(line_number, message))?;
            }
            if let (Some(mode), Some(k)) = (draft.calibrate, calibrate_at) {
                if calibration.is_some_and(|c| c != mode) {
                    return Err(at(
                        line_number,
                        format!("calibrate: '{}' differs from the rows above", fields[k]),
                    ));
                }
                calibration = Some(mode);
            }
            let row = draft.finish();
            check_row(&row).map_err(|message| at(line_number, message))?;
            table.rows.push(row);
        }
        if calibrate_at.is_some() && calibration.is_none() {
            return Err(at(1, "calibrate columns but no rows".to_string()));
        }
        table.calibration = calibration;
        Ok(table)
    }

    /// The table (without rows; `calibration` a placeholder when calibrated)
    /// whose results file has the header `columns`, and whether it has the
    /// model-frame columns; or what is wrong with the header.
    fn layout(columns: &[String]) -> std::result::Result<(SweepTable, bool), String> {
        if columns.len() > PRE_DIGEST_LEADING.len() && columns[..PRE_DIGEST_LEADING.len()] == PRE_DIGEST_LEADING {
            return Err(
                "written by an older basecal (no scene_sha256 column, which merge and sweep --resume check): \
                 run the sweep's shards again"
                    .to_string(),
            );
        }
        if columns.len() > OLD_LEADING.len() && columns[..OLD_LEADING.len()] == OLD_LEADING {
            return Err(
                "written by an older basecal (no cases, shard, sweep_seed, set and vary columns, which merge checks): \
                 run the sweep's shards again"
                    .to_string(),
            );
        }
        let not_ours = || "the header is not a basecal sweep header (mode,scene,case,trial,...)".to_string();
        if columns.len() < LEADING.len() + TRAILING.len()
            || !named(&columns[..LEADING.len()], &LEADING)
            || !named(&columns[columns.len() - TRAILING.len()..], &TRAILING)
        {
            return Err(not_ours());
        }
        let first_method = columns
            .iter()
            .position(|c| c.ends_with("_e_tran_mm"))
            .ok_or_else(not_ours)?;
        let vary_keys = columns[LEADING.len()..first_method].to_vec();
        let t = columns.len() - TRAILING.len();
        let calibrated = t >= first_method + KINEMATIC.len() && named(&columns[t - KINEMATIC.len()..t], &KINEMATIC);
        let errors_end = if calibrated { t - KINEMATIC.len() } else { t };
        let methods_end = columns[first_method..errors_end]
            .iter()
            .position(|c| c.ends_with(MODEL_TRAN_SUFFIX))
            .map_or(errors_end, |p| first_method + p);
        let mut methods = Vec::new();
        for pair in columns[first_method..methods_end].chunks(2) {
            let name = pair[0].trim_end_matches("_e_tran_mm");
            let method = Method::ALL
                .into_iter()
                .find(|m| m.name() == name)
                .filter(|m| pair.get(1).is_some_and(|c| *c == format!("{}_e_rot_mrad", m.name())))
                .ok_or_else(|| format!("unexpected columns {pair:?}"))?;
            methods.push(method);
        }
        let table = SweepTable {
            vary_keys,
            methods,
            calibration: calibrated.then_some(Calibration::Offsets),
            rows: Vec::new(),
        };
        let with_model_frames = methods_end < errors_end;
        if with_model_frames {
            let expected: Vec<String> = (0..table.methods.len())
                .flat_map(|method| {
                    [
                        Column::ETran {
                            method,
                            model_frames: true,
                        }
                        .name(&table),
                        Column::ERot {
                            method,
                            model_frames: true,
                        }
                        .name(&table),
                    ]
                })
                .collect();
            if columns[methods_end..errors_end] != expected[..] {
                return Err(format!(
                    "model-frame columns {:?}: expected {expected:?}, one pair per method",
                    &columns[methods_end..errors_end]
                ));
            }
        }
        if table.columns_with(with_model_frames) != columns {
            return Err(not_ours());
        }
        Ok((table, with_model_frames))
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
}

/// The suffix of the per-method columns of `e_tran` between the robots'
/// model bases (`ml_e_tran_model_mm`), written when some row has them.
const MODEL_TRAN_SUFFIX: &str = "_e_tran_model_mm";

/// The checks across a row's cells read back: the case and trial within
/// the counts and caps, the trial in its shard, the seed the trial's.
fn check_row(row: &TrialRow) -> std::result::Result<(), String> {
    let (case, trial, trials_per_case, cases) = (row.case, row.trial, row.trials_per_case, row.cases);
    if !(1..=MAX_TRIALS).contains(&trials_per_case) {
        return Err(format!(
            "trials_per_case: {trials_per_case} is outside [1, {MAX_TRIALS}]"
        ));
    }
    if trial >= trials_per_case {
        return Err(format!("trial: {trial} is not below trials_per_case {trials_per_case}"));
    }
    if case >= MAX_CASES {
        return Err(format!("case: {case} is not below {MAX_CASES}"));
    }
    if case >= cases {
        return Err(format!("case: {case} is not below cases {cases}"));
    }
    if cases.checked_mul(trials_per_case).is_none_or(|n| n > MAX_SWEEP_TRIALS) {
        return Err(format!(
            "cases × trials_per_case: {cases} × {trials_per_case} is above {MAX_SWEEP_TRIALS}"
        ));
    }
    let shard = row.shard;
    // Both below the caps, so the product fits.
    let job = case * trials_per_case + trial;
    if job % shard.count != shard.index - 1 {
        return Err(format!(
            "shard: case {case} trial {trial} is in shard {} of {}, not {}: the row was edited",
            job % shard.count + 1,
            shard.count,
            shard.index
        ));
    }
    let (seed, sweep_seed) = (row.seed, row.sweep_seed);
    let expected_seed = trial_seed(sweep_seed, trial);
    if seed != expected_seed {
        return Err(format!(
            "seed: {seed} is not trial {trial}'s seed in a sweep seeded {sweep_seed} ({expected_seed}): \
             the row was edited"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIGEST: &str = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

    /// A row of case `case`, trial `trial` of a 2-case, 3-trial sweep seeded 7.
    fn row(case: usize, trial: usize, methods: usize) -> TrialRow {
        TrialRow {
            mode: Mode::Fast,
            scene: "a scene, \"quoted\"".to_string(),
            case,
            trial,
            trials_per_case: 3,
            cases: 2,
            shard: Shard { index: 1, count: 1 },
            sweep_seed: 7,
            set: "seed=7 'name=a b'".to_string(),
            vary: "stand.cup.friction=0.1,=x".to_string(),
            scene_sha256: DIGEST.to_string(),
            seed: trial_seed(7, trial),
            values: vec![["0.1", "=x"][case].to_string()],
            methods: (0..methods)
                .map(|m| {
                    (m != 1).then_some(MethodErrors {
                        e_tran_mm: 0.1 + m as f64 / 3.0 + trial as f64,
                        e_rot_mrad: 1e-7 * (case + 1) as f64,
                    })
                })
                .collect(),
            model_frames: vec![None; methods],
            ml_pred_tran_mm: Some(0.123_456_789_012_345_67),
            ml_pred_rot_mrad: None,
            ml_chi2_per_dof: Some(1.0 / 3.0),
            kinematics: None,
            seating_mean_mm: Some(2e-6),
            seating_max_mm: Some(-0.0),
            status: Status::Ok,
            wall_s: 0.25,
        }
    }

    /// A table of every trial of that sweep, with each status kind.
    fn table(calibration: Option<Calibration>, model_frames: bool) -> SweepTable {
        let methods = vec![Method::Paper, Method::Rigid, Method::Ml];
        let mut rows = Vec::new();
        for case in 0..2 {
            for trial in 0..3 {
                let mut row = row(case, trial, methods.len());
                row.status = match trial {
                    0 => Status::Ok,
                    1 => Status::Unsolved("rigid: no; really: no, 'x'".to_string()),
                    _ => Status::Failed("scenes/x.toml: contacts[0]: watchdog:\nsecond line".to_string()),
                };
                if model_frames && trial != 1 {
                    row.model_frames[2] = Some(MethodErrors {
                        e_tran_mm: 3.5,
                        e_rot_mrad: 1e300,
                    });
                }
                if calibration.is_some() && case == 1 {
                    row.kinematics = Some(KinematicRow {
                        zero_rad_max: Some(1e-5),
                        origin_m_max: None,
                        z_rms: Some(0.9),
                        identified: 12,
                    });
                }
                rows.push(row);
            }
        }
        SweepTable {
            vary_keys: vec!["stand.cup.friction".to_string()],
            methods,
            calibration,
            rows,
        }
    }

    #[test]
    fn csv_round_trip_gives_the_same_rows() {
        for calibration in [None, Some(Calibration::Offsets), Some(Calibration::OffsetsAndLengths)] {
            for model_frames in [false, true] {
                let table = table(calibration, model_frames);
                let csv = table.to_csv();
                let back = SweepTable::from_csv(&csv, Path::new("t.csv")).unwrap();
                assert_eq!(back, table, "{csv}");
                assert_eq!(back.to_csv(), csv);
                // The partial layout (always with the model-frame columns) reads back the same.
                let mut partial = table.partial_header();
                for row in &table.rows {
                    partial.push_str(&table.partial_line(row));
                }
                let back = SweepTable::from_csv(&partial, Path::new("t.csv.partial")).unwrap();
                assert_eq!(back.rows, table.rows);
            }
        }
    }

    #[test]
    fn the_column_spec_names_the_header() {
        let table = table(Some(Calibration::Offsets), true);
        let spec = table.column_spec(true);
        let header = table.columns();
        assert_eq!(spec.len(), header.len());
        assert_eq!(header[..3], ["mode", "scene", "case"]);
        assert_eq!(header[12], "stand.cup.friction");
        assert_eq!(header[13], "paper_e_tran_mm");
        assert!(header.contains(&"ml_e_rot_model_mrad".to_string()));
        assert_eq!(header.last().map(String::as_str), Some("wall_s"));
        let ml_tran = Column::ETran {
            method: 2,
            model_frames: false,
        };
        assert_eq!(ml_tran.name(&table), "ml_e_tran_mm");
        assert_eq!(
            ml_tran.value(&table.rows[0]),
            Some(table.rows[0].methods[2].unwrap().e_tran_mm)
        );
        assert_eq!(Column::SeatingMeanMm.value(&table.rows[0]), Some(2e-6));
        assert_eq!(
            Column::Status.cell(&table, &table.rows[1]),
            "ok; rigid: no; really: no, 'x'"
        );
    }

    #[test]
    fn status_and_mode_parse_their_text() {
        for status in [
            Status::Ok,
            Status::Unsolved("ml: singular".to_string()),
            Status::Failed("watchdog: x".to_string()),
            Status::Failed(String::new()),
        ] {
            assert_eq!(Status::parse(&status.to_string()), Some(status.clone()));
        }
        assert!(Status::parse("failed: x").is_some_and(|s| s.is_failed()));
        assert!(!Status::parse("ok; failed: x").is_some_and(|s| s.is_failed()));
        for text in ["", "OK", "ok;", "failed", "fine", " ok"] {
            assert_eq!(Status::parse(text), None, "{text:?}");
        }
        for mode in [Mode::Physics, Mode::Fast] {
            assert_eq!(Mode::from_label(mode.label()), Some(mode));
        }
        assert_eq!(Mode::from_label("fast"), None);
    }

    /// The table's CSV with one cell of its first row replaced.
    fn with_cell(column: &str, cell: &str) -> String {
        let table = table(None, false);
        let at = table.columns().iter().position(|c| c == column).unwrap();
        let mut record = table.record(&table.rows[0], false);
        record[at] = cell.to_string();
        SweepTable::csv_lines([table.columns(), record])
    }

    #[test]
    fn an_unknown_mode_or_status_is_one_line_naming_file_line_column_and_value() {
        let error = SweepTable::from_csv(&with_cell("status", "done"), Path::new("runs/a.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            error,
            "runs/a.csv: line 2: status: 'done' is not ok, 'ok; <method>: <why>' or 'failed: <error>'"
        );
        let error = SweepTable::from_csv(&with_cell("mode", "simulated"), Path::new("runs/a.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            error,
            "runs/a.csv: line 2: mode: 'simulated' is not physics or fast (not simulated)"
        );
        let error = SweepTable::from_csv(&with_cell("status", "ok\nfailed: x"), Path::new("runs/a.csv"))
            .unwrap_err()
            .to_string();
        assert!(!error.contains('\n'), "{error}");
        assert!(error.starts_with("runs/a.csv: line 2: status: 'ok"), "{error}");
    }

    #[test]
    fn a_bad_number_names_its_column() {
        let error = SweepTable::from_csv(&with_cell("rigid_e_rot_mrad", "1e999"), Path::new("a.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(error, "a.csv: line 2: rigid_e_rot_mrad: '1e999' is not a finite number");
        let error = SweepTable::from_csv(&with_cell("case", "x"), Path::new("a.csv"))
            .unwrap_err()
            .to_string();
        assert_eq!(error, "a.csv: line 2: case: 'x' is not a number");
    }
}
