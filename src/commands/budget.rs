//! `basecal budget`: the error budget of every located robot of a scene
//! ([`crate::study::budget`]), optionally with physics episodes.

use std::path::Path;

use crate::error::Result;
use crate::solve::kinematics::Calibration;
use crate::study::budget::{BUDGET_FORMAT, Budget, budget_tables, to_text};
use crate::study::overrides::Override;

/// What `basecal budget` found, one budget per located robot; its JSON is
/// `basecal/budget@1`: `{"format", "budgets": [one per located robot:
/// scene, reference, robot, seating_sigma_m, calibration, rows (source,
/// tran_mm, rot_mrad, systematic, physics), ml_predicted_tran_mm,
/// ml_predicted_rot_mrad, robot_model_between_model_bases, physics_floor,
/// physics_all]}`.
#[derive(Debug, Clone)]
pub struct BudgetOutcome {
    /// The budgets.
    pub budgets: Vec<Budget>,
}

impl serde::Serialize for BudgetOutcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        // As a JSON value: its keys sorted, every level.
        let budgets = serde_json::to_value(&self.budgets).map_err(serde::ser::Error::custom)?;
        serde_json::json!({ "format": BUDGET_FORMAT, "budgets": budgets }).serialize(serializer)
    }
}

impl crate::commands::Report for BudgetOutcome {
    const COMMAND: &'static str = "budget";

    fn text(&self) -> String {
        self.budgets.iter().map(to_text).collect::<Vec<_>>().join("\n")
    }
}

/// `basecal budget`: the budget of a scene (with `--set` changes), with
/// `physics_trials` episodes per source if given, on `jobs` threads.
pub fn budget(
    scene_path: &Path,
    overrides: &[Override],
    physics_trials: Option<usize>,
    jobs: usize,
    calibration: Option<Calibration>,
) -> Result<BudgetOutcome> {
    Ok(BudgetOutcome {
        budgets: budget_tables(scene_path, overrides, physics_trials, jobs, calibration)?,
    })
}
