//! The plan as data: `basecal plan --format json`, `basecal/plan@1`.

use std::path::PathBuf;

use super::text::rounded;
use super::{CalibrationFigures, Plan, PlanRun, RANDOM_PLANS, RobotSelection};
use crate::scene::{PlannedContact, Scene};
use crate::stand::CupReading;

/// The format tag of [`PlanReport`]'s JSON.
pub const PLAN_FORMAT: &str = "basecal/plan@1";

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
            selections: plan.selections.iter().map(SelectionRecord::of).collect(),
            accuracy: accuracy_records(plan),
            scene_contacts_error: plan.current.as_ref().err().map(ToString::to_string),
            calibration_figures: calibration_records(plan),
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

impl SelectionRecord {
    /// The record of one robot's pool and selection.
    fn of(s: &RobotSelection) -> SelectionRecord {
        SelectionRecord {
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
        }
    }
}

/// Per located robot: the plan's, the random plans' (when one was solved)
/// and the scene's contacts' (when predicted) errors.
fn accuracy_records(plan: &Plan) -> Vec<RobotAccuracy> {
    let scene = &plan.scene;
    let random = &plan.random;
    let solved = random.solved > 0;
    let current = plan.current.as_ref().ok();
    let errors = |tran: f64, rot: f64| PredictedErrors {
        e_tran_mm: tran,
        e_rot_mrad: rot,
    };
    plan.accuracy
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
        .collect()
}

/// With `--calibrate`, per robot: the plan's, the random plans' mean and
/// the scene's contacts' calibration figures.
fn calibration_records(plan: &Plan) -> Vec<RobotCalibrationRecord> {
    let random = &plan.random;
    let solved = random.solved > 0;
    let current = plan.current.as_ref().ok();
    plan.accuracy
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
        .collect()
}
