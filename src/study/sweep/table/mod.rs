//! A sweep's rows ([`TrialRow`], one per trial) and their table
//! ([`SweepTable`]): the results file (CSV) written and read back.

use std::str::FromStr;

use crate::readings::Readings;
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, Solution};
use crate::study::fast::FAST_LABEL;

mod columns;
mod read;
mod write;

pub use self::columns::Column;
pub(crate) use self::write::cell_text;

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
    type Err = crate::problem::Problem;

    fn from_str(text: &str) -> std::result::Result<Shard, Self::Err> {
        let parsed = text
            .split_once('/')
            .and_then(|(k, n)| Some((k.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?)));
        match parsed {
            Some((index, count)) if count >= 1 && (1..=count).contains(&index) => Ok(Shard { index, count }),
            _ => Err(crate::problem::problem!(
                "'{}' is not K/N with 1 ≤ K ≤ N (e.g. 2/3)",
                crate::names::text_escape(text)
            )),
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
    /// trial's seed is [`trial_seed`](super::trial_seed)`(sweep_seed, trial)`.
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

impl SweepTable {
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

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;
    use crate::study::sweep::trial_seed;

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
