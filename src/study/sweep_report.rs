//! The summary of `basecal sweep` and `basecal merge` as data
//! ([`SweepReport`], `--format json`: `basecal/sweep@1`), built from the
//! typed [`SweepTable`], never from the text summary: per case the varied
//! values, per method the statistics the text summary prints, `ml`'s
//! prediction against the Monte Carlo, with `--calibrate` the identified
//! parameters' errors, seating, the statuses of the trials that did not go
//! through, and where the outputs were written. The CSV is the same in
//! both formats.

use serde::Serialize;

use super::fast::FAST_LABEL;
use super::plot::box_stats;
use super::sweep::SweepTable;
use crate::error::Result;
use crate::solve::Method;

/// The format tag of [`SweepReport`]'s JSON.
pub const SWEEP_FORMAT: &str = "basecal/sweep@1";

/// Count, mean, median, 95th percentile and maximum of one statistic over
/// a case's trials (the non-finite values left out, as in the text summary).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Finite values the statistics are over.
    pub count: usize,
    /// Their mean.
    pub mean: f64,
    /// Their median.
    pub median: f64,
    /// Their 95th percentile (linear interpolation, as the box plots).
    pub p95: f64,
    /// The largest.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values` (`None` when none is finite).
    pub fn of(values: &[f64]) -> Option<Stats> {
        box_stats(values).map(|s| Stats {
            count: s.count,
            mean: s.mean,
            median: s.median,
            p95: s.p95,
            max: s.max,
        })
    }
}

/// One method's errors over one case's trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodSummary {
    /// The method.
    pub method: Method,
    /// Trials in which it gave errors against the truth (the text's `n`).
    pub solved: usize,
    /// `e_tran` (the largest over the located robots), mm; `null` when no trial was solved.
    pub e_tran_mm: Option<Stats>,
    /// `e_rot` (the paper's metric, the largest over the located robots), mrad; `null` when none.
    pub e_rot_mrad: Option<Stats>,
    /// `e_tran` against the truth between the robots' model bases, mm;
    /// absent when the readings carry no as-built base move.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_tran_model_mm: Option<Stats>,
    /// `e_rot` against the truth between the robots' model bases, mrad; absent likewise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_rot_model_mrad: Option<Stats>,
}

/// A varied key and its value in one case, as typed on `--vary`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct VariedValue {
    /// The dotted scene key.
    pub key: String,
    /// The value, as typed.
    pub value: String,
}

/// `ml`'s predicted RMS errors against the RMS of the observed ones in one case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MlPrediction {
    /// Trials with an `ml` solution.
    pub trials: usize,
    /// Whether `observed_*` are against the truth between the robots' model
    /// bases (the readings carry as-built base moves; `e_*_model_*`).
    pub against_model_frames: bool,
    /// Root mean of the predicted `e_tran` variances, mm.
    pub predicted_tran_mm: f64,
    /// RMS of the observed `e_tran`, mm.
    pub observed_tran_mm: f64,
    /// Observed over predicted (`null` when the prediction is 0).
    pub ratio_tran: Option<f64>,
    /// Root mean of the predicted `e_rot` variances, mrad.
    pub predicted_rot_mrad: f64,
    /// RMS of the observed `e_rot`, mrad.
    pub observed_rot_mrad: f64,
    /// Observed over predicted (`null` when the prediction is 0).
    pub ratio_rot: Option<f64>,
}

/// With `--calibrate`: `ml`'s identified parameters against the truth over one case's trials.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KinematicSummary {
    /// Trials with a calibrated `ml` solution and a known truth.
    pub trials: usize,
    /// Per trial the largest identified zero offset error, rad (`null`: none identified).
    pub zero_error_rad: Option<Stats>,
    /// Per trial the largest identified origin (or prismatic zero) error, m (`null`: none identified).
    pub origin_error_m: Option<Stats>,
    /// Identified parameter estimates pooled over the trials.
    pub estimates: usize,
    /// RMS of error/σ over those estimates (1 when the stated σ is right).
    pub z_rms: Option<f64>,
}

/// How many of a case's trials ended with one status other than `ok`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct StatusCount {
    /// The status column's text (`failed: …`, or `ok; <method>: …`).
    pub status: String,
    /// Trials with it.
    pub count: usize,
}

/// One case (a combination of the `--vary` values) of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseSummary {
    /// The case index (case-major order, the last `--vary` fastest).
    pub index: usize,
    /// `key=value ...`, or `(base scene)` without `--vary`.
    pub label: String,
    /// The varied values, in `--vary` order.
    pub values: Vec<VariedValue>,
    /// `physics` or `fast (not simulated)`.
    pub mode: String,
    /// Trials of the case in the table.
    pub trials: usize,
    /// Trials that failed as a whole (no method ran).
    pub failed: usize,
    /// Per method, in the table's order.
    pub methods: Vec<MethodSummary>,
    /// `ml`'s prediction against the Monte Carlo (`null` without `ml` solutions).
    pub ml_prediction: Option<MlPrediction>,
    /// With `--calibrate` and a known truth; `null` otherwise.
    pub kinematics: Option<KinematicSummary>,
    /// The per-trial mean seating error over the contacts, mm (`null`: none recorded).
    pub seating_mean_mm: Option<Stats>,
    /// The largest seating error of any contact of any trial, mm.
    pub seating_max_mm: Option<f64>,
    /// Every status other than `ok`, in order of first appearance.
    pub statuses: Vec<StatusCount>,
}

impl CaseSummary {
    /// The summary of case `case` of `table`.
    pub fn of(table: &SweepTable, case: usize) -> CaseSummary {
        let rows: Vec<_> = table.case_rows(case).collect();
        let values = rows
            .first()
            .map(|row| {
                table
                    .vary_keys
                    .iter()
                    .zip(&row.values)
                    .map(|(key, value)| VariedValue {
                        key: key.clone(),
                        value: value.clone(),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let methods = table
            .methods
            .iter()
            .enumerate()
            .map(|(m, method)| {
                let tran: Vec<f64> = rows.iter().filter_map(|r| r.methods[m].map(|e| e.e_tran_mm)).collect();
                let rot: Vec<f64> = rows.iter().filter_map(|r| r.methods[m].map(|e| e.e_rot_mrad)).collect();
                let model_tran: Vec<f64> = rows
                    .iter()
                    .filter_map(|r| r.model_frames[m].map(|e| e.e_tran_mm))
                    .collect();
                let model_rot: Vec<f64> = rows
                    .iter()
                    .filter_map(|r| r.model_frames[m].map(|e| e.e_rot_mrad))
                    .collect();
                MethodSummary {
                    method: *method,
                    solved: tran.len(),
                    e_tran_mm: Stats::of(&tran),
                    e_rot_mrad: Stats::of(&rot),
                    e_tran_model_mm: Stats::of(&model_tran),
                    e_rot_model_mrad: Stats::of(&model_rot),
                }
            })
            .collect();
        let ratio = |observed: f64, predicted: f64| (predicted > 0.0).then(|| observed / predicted);
        let ml_prediction = table.ml_check(case).map(|c| MlPrediction {
            trials: c.trials,
            against_model_frames: c.against_model_frames,
            predicted_tran_mm: c.predicted_tran_mm,
            observed_tran_mm: c.observed_tran_mm,
            ratio_tran: ratio(c.observed_tran_mm, c.predicted_tran_mm),
            predicted_rot_mrad: c.predicted_rot_mrad,
            observed_rot_mrad: c.observed_rot_mrad,
            ratio_rot: ratio(c.observed_rot_mrad, c.predicted_rot_mrad),
        });
        let kinematics = table.kinematic_check(case).map(|k| KinematicSummary {
            trials: k.trials,
            zero_error_rad: Stats::of(&k.zero_rad_max),
            origin_error_m: Stats::of(&k.origin_m_max),
            estimates: k.estimates,
            z_rms: k.z_rms,
        });
        let seating: Vec<f64> = rows.iter().filter_map(|r| r.seating_mean_mm).collect();
        let seating_max_mm = rows
            .iter()
            .filter_map(|r| r.seating_max_mm)
            .filter(|v| v.is_finite())
            .reduce(f64::max);
        let mut statuses: Vec<StatusCount> = Vec::new();
        for status in rows.iter().filter(|r| r.status != "ok").map(|r| &r.status) {
            match statuses.iter_mut().find(|s| s.status == *status) {
                Some(entry) => entry.count += 1,
                None => statuses.push(StatusCount {
                    status: status.clone(),
                    count: 1,
                }),
            }
        }
        CaseSummary {
            index: case,
            label: table.case_label(case),
            values,
            mode: rows.first().map(|r| r.mode.clone()).unwrap_or_default(),
            trials: rows.len(),
            failed: rows.iter().filter(|r| r.status.starts_with("failed")).count(),
            methods,
            ml_prediction,
            kinematics,
            seating_mean_mm: Stats::of(&seating),
            seating_max_mm,
            statuses,
        }
    }
}

/// `--shard K/N` of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ShardRecord {
    /// K, from 1.
    pub index: usize,
    /// N.
    pub count: usize,
}

/// The files a sweep or merge wrote (`null`: not asked for); see
/// `sweep_command::Outputs::written`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct WrittenFiles {
    /// The results CSV (`--out`), one row per trial.
    pub csv: Option<String>,
    /// The SVG box plots (`--plot`).
    pub plot: Option<String>,
    /// The Rerun recording (`--rrd`).
    pub recording: Option<String>,
}

/// The summary of a sweep or a merge, as data (`basecal/sweep@1`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepReport {
    /// [`SWEEP_FORMAT`].
    pub format: &'static str,
    /// `sweep` or `merge`.
    pub command: &'static str,
    /// The scene's name.
    pub scene: String,
    /// `physics` or `fast (not simulated)`.
    pub mode: String,
    /// `false` for fast trials (readings from the stand model, no contact physics).
    pub simulated: bool,
    /// `--calibrate` (`null` without it).
    pub calibration: Option<&'static str>,
    /// The `--vary` keys, in order.
    pub vary_keys: Vec<String>,
    /// The methods solved, in the table's order.
    pub methods: Vec<Method>,
    /// Trials in the table (all cases).
    pub trials: usize,
    /// `sweep`: the scene file (`null` for `merge`).
    pub scene_path: Option<String>,
    /// `sweep --shard` (`null` otherwise).
    pub shard: Option<ShardRecord>,
    /// `sweep`: worker threads (`null` for `merge`).
    pub jobs: Option<usize>,
    /// `sweep`: wall time of the trials, s (`null` for `merge`).
    pub wall_s: Option<f64>,
    /// `merge`: the shard files merged, in the order given (empty for `sweep`).
    pub inputs: Vec<String>,
    /// Per case, in case order.
    pub cases: Vec<CaseSummary>,
    /// Where the outputs went.
    pub written: WrittenFiles,
}

impl SweepReport {
    /// The report of a table, with no sweep or merge details filled in.
    pub fn of(table: &SweepTable, command: &'static str, written: WrittenFiles) -> SweepReport {
        let mode = table.rows.first().map(|r| r.mode.clone()).unwrap_or_default();
        SweepReport {
            format: SWEEP_FORMAT,
            command,
            scene: table.rows.first().map(|r| r.scene.clone()).unwrap_or_default(),
            simulated: mode != FAST_LABEL,
            mode,
            calibration: table.calibration.map(|c| c.name()),
            vary_keys: table.vary_keys.clone(),
            methods: table.methods.clone(),
            trials: table.rows.len(),
            scene_path: None,
            shard: None,
            jobs: None,
            wall_s: None,
            inputs: Vec::new(),
            cases: table
                .case_indices()
                .into_iter()
                .map(|case| CaseSummary::of(table, case))
                .collect(),
            written,
        }
    }

    /// The report as pretty JSON, with a final newline.
    pub fn to_json(&self) -> Result<String> {
        crate::report::json_text(self, self.command)
    }
}
