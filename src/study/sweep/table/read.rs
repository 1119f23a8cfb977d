//! Reading a results file back (`--resume`, `merge`): the header's layout,
//! each cell by its column, then each row checked as a whole.

use std::path::Path;
use std::str::FromStr;

use super::columns::{KINEMATIC, LEADING, TRAILING};
use super::write::cell_text;
use super::{Column, KinematicRow, MethodErrors, Mode, Status, SweepTable, TrialRow};
use crate::error::{Error, Result};
use crate::solve::Method;
use crate::solve::kinematics::Calibration;
use crate::study::fast::FAST_LABEL;
use crate::study::sweep::{MAX_CASES, MAX_SWEEP_TRIALS, MAX_TRIALS, trial_seed};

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

impl Column {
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

/// Whether `names` are the fixed columns `spec`.
fn named(names: &[String], spec: &[Column]) -> bool {
    names.len() == spec.len() && names.iter().zip(spec).all(|(n, c)| c.fixed_name() == Some(n.as_str()))
}

impl SweepTable {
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
