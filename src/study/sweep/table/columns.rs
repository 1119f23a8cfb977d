//! The one column spec of a results file: each column's name, value and cell.

use super::{SweepTable, TrialRow};

/// One column of the results file. [`SweepTable::column_spec`] lists a
/// table's columns in order; each column names itself ([`Column::name`]),
/// writes its cell from a row ([`Column::cell`]) and reads it back
/// (`Column::read`), so the CSV writer, the CSV reader and the Rerun
/// recording (`record::write_sweep`, through [`Column::value`]) share one
/// spec.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// `mode`: [`Mode::label`](super::Mode::label).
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
    /// `status`: [`Status`](super::Status)'s text.
    Status,
    /// `wall_s`: the trial's wall time (the one column that differs between runs).
    WallS,
}

/// The columns before the `--vary` values.
pub(super) const LEADING: [Column; 12] = [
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
pub(super) const KINEMATIC: [Column; 5] = [
    Column::Calibrate,
    Column::ZeroRadMax,
    Column::OriginMMax,
    Column::ParamZRms,
    Column::ParamsIdentified,
];

/// The last columns.
pub(super) const TRAILING: [Column; 7] = [
    Column::MlPredTranMm,
    Column::MlPredRotMrad,
    Column::MlChi2PerDof,
    Column::SeatingMeanMm,
    Column::SeatingMaxMm,
    Column::Status,
    Column::WallS,
];

/// An optional number as a cell: the shortest text that reads back to the same `f64`, or empty.
pub(super) fn number(value: Option<f64>) -> String {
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
}

/// The columns of a table with `values` `--vary` keys and `methods`
/// methods, with or without the model-frame errors and the kinematic columns.
pub(super) fn column_spec(values: usize, methods: usize, model_frames: bool, calibrated: bool) -> Vec<Column> {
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
    pub(in crate::study::sweep) fn columns_with(&self, model_frames: bool) -> Vec<String> {
        self.column_spec(model_frames)
            .into_iter()
            .map(|c| c.name(self))
            .collect()
    }
}
