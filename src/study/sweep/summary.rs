//! The summary of `basecal sweep` and `basecal merge`: computed once as
//! data ([`SweepReport`], built from the typed [`SweepTable`]: per case the
//! varied values, per method the statistics, `ml`'s prediction against the
//! Monte Carlo, with `--calibrate` the identified parameters' errors,
//! seating, the statuses of the trials that did not go through, and where
//! the outputs were written), then written as `--format json`
//! (`basecal/sweep@1`, [`SweepReport::to_json`]) or as text
//! ([`SweepReport::summary_text`]); the SVG box plots ([`plot_svg`]). The
//! CSV is the same in both formats.

use std::fmt::Write as _;

use serde::Serialize;

use super::SweepTable;
use super::table::{KinematicRow, MethodErrors, Mode, Status};
use crate::error::Result;
use crate::solve::Method;
use crate::study::fast::FAST_LABEL;
use crate::study::plot::box_stats;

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
    /// Trials with errors against the truth between the model bases (the
    /// text's `n` of that row; not in the JSON).
    #[serde(skip)]
    pub solved_model_frames: usize,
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
    /// `physics` or `fast (not simulated)` (its first trial's).
    pub mode: Mode,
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
    /// Physics trials in which a ball rests more than
    /// [`crate::twin::HELD_OFF_SEAT_M`] from its seat point: friction
    /// holds it there (`basecal design`'s "the cup centres the ball").
    pub held_off_seat_trials: usize,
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
                    solved_model_frames: model_tran.len(),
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
        let mut counts: Vec<(&Status, usize)> = Vec::new();
        for status in rows.iter().map(|r| &r.status).filter(|s| **s != Status::Ok) {
            match counts.iter_mut().find(|(s, _)| *s == status) {
                Some((_, count)) => *count += 1,
                None => counts.push((status, 1)),
            }
        }
        let statuses = counts
            .into_iter()
            .map(|(status, count)| StatusCount {
                status: status.to_string(),
                count,
            })
            .collect();
        CaseSummary {
            index: case,
            label: table.case_label(case),
            values,
            mode: rows.first().map_or(Mode::Physics, |r| r.mode),
            trials: rows.len(),
            failed: rows.iter().filter(|r| r.status.is_failed()).count(),
            methods,
            ml_prediction,
            kinematics,
            seating_mean_mm: Stats::of(&seating),
            seating_max_mm,
            held_off_seat_trials: rows
                .iter()
                .filter(|r| {
                    r.mode == Mode::Physics
                        && r.seating_max_mm
                            .is_some_and(|max_mm| max_mm > crate::twin::HELD_OFF_SEAT_M * 1e3)
                })
                .count(),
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
    /// Whether some trial has errors between the robots' model bases (the
    /// text then has their rows in every case; not in the JSON).
    #[serde(skip)]
    pub model_frames: bool,
}

impl SweepReport {
    /// The report of a table, with no sweep or merge details filled in.
    pub fn of(table: &SweepTable, command: &'static str, written: WrittenFiles) -> SweepReport {
        let mode = table
            .rows
            .first()
            .map(|r| r.mode.label())
            .unwrap_or_default()
            .to_string();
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
            model_frames: table.has_model_frames(),
        }
    }

    /// The report as pretty JSON, with a final newline.
    pub fn to_json(&self) -> Result<String> {
        crate::report::json_text(self, self.command)
    }

    /// The readable summary: per case per method mean, median, p95 and max
    /// of `e_tran` and `e_rot`; `ml`'s predicted RMS against the Monte Carlo
    /// RMS; with `--calibrate` the identified parameters' errors; seating;
    /// failures. Fast-mode reports say so first.
    pub fn summary_text(&self) -> String {
        let mut out = String::new();
        let fast = self.cases.iter().any(|c| c.mode == Mode::Fast);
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
        for case in &self.cases {
            self.case_text(&mut out, case);
        }
        out
    }

    /// One case of [`Self::summary_text`].
    fn case_text(&self, out: &mut String, case: &CaseSummary) {
        let _ = writeln!(
            out,
            "\ncase {}: {} [{}]: {} trials, {} failed",
            case.index,
            crate::names::text_escape(&case.label),
            crate::names::text_escape(case.mode.label()),
            case.trials,
            case.failed
        );
        self.methods_text(out, case);
        if let Some(check) = &case.ml_prediction {
            ml_check_text(out, check);
        }
        if let (Some(calibration), Some(check)) = (self.calibration, &case.kinematics) {
            kinematics_text(out, calibration, check);
        }
        statuses_text(out, case);
    }

    /// A case's table of the methods' errors (and between the model bases, when the rows have them).
    fn methods_text(&self, out: &mut String, case: &CaseSummary) {
        let _ = writeln!(
            out,
            "  {:<7} {:>5}  {:>9} {:>9} {:>9} {:>9}   {:>9} {:>9} {:>9} {:>9}",
            "method", "n", "e_tran mm", "median", "p95", "max", "e_rot mrad", "median", "p95", "max"
        );
        for m in &case.methods {
            method_row(out, m.method.name(), m.solved, m.e_tran_mm, m.e_rot_mrad);
        }
        if self.model_frames {
            let _ = writeln!(
                out,
                "  between the robots' model bases (as-built errors no contact tells from a base move folded into the truth):"
            );
            for m in &case.methods {
                method_row(
                    out,
                    m.method.name(),
                    m.solved_model_frames,
                    m.e_tran_model_mm,
                    m.e_rot_model_mrad,
                );
            }
        }
    }
}

/// One method's row of a case's table: its solved count and the statistics
/// of `e_tran` and `e_rot` (or that it has no solution).
fn method_row(out: &mut String, name: &str, n: usize, tran: Option<Stats>, rot: Option<Stats>) {
    let (Some(t), Some(r)) = (tran, rot) else {
        let _ = writeln!(out, "  {name:<7} {:>5}  (no solution)", 0);
        return;
    };
    let _ = writeln!(
        out,
        "  {name:<7} {n:>5}  {:>9.4} {:>9.4} {:>9.4} {:>9.4}   {:>9.5} {:>9.5} {:>9.5} {:>9.5}",
        t.mean, t.median, t.p95, t.max, r.mean, r.median, r.p95, r.max
    );
}

/// `ml`'s predicted RMS errors against the Monte Carlo's.
fn ml_check_text(out: &mut String, check: &MlPrediction) {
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

/// With `--calibrate`: the identified parameters' largest errors and their RMS(error/σ).
fn kinematics_text(out: &mut String, calibration: &str, check: &KinematicSummary) {
    let stat = |stats: Option<Stats>, scale: f64, unit: &str| match stats {
        Some(s) => format!("mean {:.4} {unit}, max {:.4} {unit}", s.mean * scale, s.max * scale),
        None => "none identified".to_string(),
    };
    let _ = writeln!(
        out,
        "  ml --calibrate {calibration}: largest identified zero offset error {}; largest origin error {}",
        stat(check.zero_error_rad, 1e3, "mrad"),
        stat(check.origin_error_m, 1e3, "mm"),
    );
    if let Some(z) = check.z_rms {
        let _ = writeln!(
            out,
            "  ml --calibrate {calibration}: RMS(error/σ) of the identified parameters {z:.3} over {} parameter \
             estimates in {} trials (1 when the stated σ is right)",
            check.estimates, check.trials
        );
    }
}

/// A case's seating error and its trials' statuses (the first five).
fn statuses_text(out: &mut String, case: &CaseSummary) {
    if let Some(s) = case.seating_mean_mm {
        let _ = writeln!(
            out,
            "  seating error: mean {:.4} µm over contacts and trials",
            s.mean * 1e3
        );
    }
    if case.held_off_seat_trials > 0 {
        let _ = writeln!(
            out,
            "  in {} of {} trials a ball rests more than {} µm from its seat point: friction holds it there \
             (basecal design: \"the cup centres the ball\")",
            case.held_off_seat_trials,
            case.trials,
            crate::twin::HELD_OFF_SEAT_M * 1e6
        );
    }
    for status in case.statuses.iter().take(5) {
        let _ = writeln!(
            out,
            "  {} × {}",
            status.count,
            crate::names::text_escape(&status.status)
        );
    }
    if case.statuses.len() > 5 {
        let _ = writeln!(
            out,
            "  … and {} other messages (see the status column)",
            case.statuses.len() - 5
        );
    }
}

impl SweepTable {
    /// The text summary of [`SweepReport::summary_text`] (of the table alone,
    /// no files written).
    pub fn summary(&self) -> String {
        let written = WrittenFiles {
            csv: None,
            plot: None,
            recording: None,
        };
        SweepReport::of(self, "sweep", written).summary_text()
    }
}

impl SweepTable {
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

/// Box plots of `e_tran` and `e_rot` per case and method, as an SVG document;
/// with errors between the robots' model bases in the table, their two
/// panels follow.
pub fn plot_svg(table: &SweepTable) -> String {
    use crate::study::plot::{BoxGroup, BoxSeries, Panel, box_plots_svg};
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
    let mode = table.rows.first().map(|r| r.mode.label()).unwrap_or_default();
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
