//! The budget as text: a Markdown table with the dominant source named.

use std::fmt::Write as _;

use super::{Budget, PhysicsContribution};

/// The budget as a Markdown table with the dominant source named.
pub fn to_text(budget: &Budget) -> String {
    let mut out = String::new();
    let physics = budget.physics_floor.is_some();
    text_heading(&mut out, budget, physics);
    text_rows(&mut out, budget, physics);
    text_notes(&mut out, budget);
    text_dominant_source(&mut out, budget, physics);
    out
}

/// The report's first line and the table's header (with physics, its columns too).
fn text_heading(out: &mut String, budget: &Budget, physics: bool) {
    let method = match budget.calibration {
        Some(calibration) => format!("ml --calibrate {}", calibration.name()),
        None => "ml".to_string(),
    };
    let _ = writeln!(
        out,
        "error budget of {}: {} in {}'s frame, {method} linearised at the planned contacts \
         (weights: the scene's sensor models, seating σ {:.4} mm per axis)\n",
        budget.scene,
        budget.robot,
        budget.reference,
        budget.seating_sigma_m * 1e3
    );
    if physics {
        let n = budget.physics_all.as_ref().map_or(0, |p| p.trials + p.failed);
        let _ = writeln!(
            out,
            "| source | e_tran mm (covariance) | e_rot mrad (covariance) | e_tran mm RMS (physics, {n} episodes, only this source) | e_rot mrad RMS (physics) |"
        );
        let _ = writeln!(out, "|---|---:|---:|---:|---:|");
    } else {
        let _ = writeln!(out, "| source | e_tran mm | e_rot mrad |");
        let _ = writeln!(out, "|---|---:|---:|");
    }
}

/// The physics cells of a row (empty without physics).
fn physics_cells(p: Option<&PhysicsContribution>) -> String {
    match p {
        Some(p) if p.trials == 0 => format!(" – | – ({} failed) |", p.failed),
        Some(p) if p.failed > 0 => format!(" {:.4} | {:.5} ({} failed) |", p.tran_rms_mm, p.rot_rms_mrad, p.failed),
        Some(p) => format!(" {:.4} | {:.5} |", p.tran_rms_mm, p.rot_rms_mrad),
        None => String::new(),
    }
}

/// A row per source, the total and, with physics, the floor.
fn text_rows(out: &mut String, budget: &Budget, physics: bool) {
    for row in &budget.rows {
        let kind = if row.systematic { " (systematic)" } else { "" };
        let _ = writeln!(
            out,
            "| {}{kind} | {:.4} | {:.5} |{}",
            row.source.name(),
            row.tran_mm,
            row.rot_mrad,
            physics_cells(row.physics.as_ref())
        );
    }
    let (tran, rot) = budget.total();
    let _ = writeln!(
        out,
        "| total (root sum of squares) | {tran:.4} | {rot:.5} |{}",
        physics_cells(budget.physics_all.as_ref()).replace(" |", " (the scene as is) |")
    );
    if physics {
        let _ = writeln!(
            out,
            "| physics floor (every source off) | | |{}",
            physics_cells(budget.physics_floor.as_ref())
        );
    }
}

/// `ml`'s own prediction, the robot model error between the model bases and the physics failures.
fn text_notes(out: &mut String, budget: &Budget) {
    let _ = writeln!(
        out,
        "\nml's own prediction at these readings: RMS e_tran {:.4} mm, RMS e_rot {:.5} mrad (the random rows' root sum of squares).",
        budget.ml_predicted_tran_mm, budget.ml_predicted_rot_mrad
    );
    if let Some([tran_mm, rot_mrad]) = budget.robot_model_between_model_bases {
        let _ = writeln!(
            out,
            "robot model error between the robots' model bases (the as-built errors no contact tells from a base move folded into the truth): {tran_mm:.4} mm, {rot_mrad:.5} mrad."
        );
    }
    let failures = budget
        .rows
        .iter()
        .filter_map(|r| r.physics.as_ref().map(|p| (r.source.name(), p)))
        .chain(budget.physics_all.as_ref().map(|p| ("the scene as is", p)))
        .chain(budget.physics_floor.as_ref().map(|p| ("every source off", p)));
    for (name, p) in failures {
        if let Some(message) = &p.first_failure {
            let _ = writeln!(
                out,
                "{name}: {} of {} episodes failed, e.g. {message}",
                p.failed,
                p.trials + p.failed
            );
        }
    }
}

/// The dominant source of `e_tran` and its share of the sum of squares.
fn text_dominant_source(out: &mut String, budget: &Budget, physics: bool) {
    let (tran, _) = budget.total();
    if let Some(top) = budget.rows.first() {
        let share = if physics {
            let p = top.physics.as_ref().map_or(0.0, |p| p.tran_rms_mm.powi(2));
            let all: f64 = budget
                .rows
                .iter()
                .filter_map(|r| r.physics.as_ref().map(|p| p.tran_rms_mm.powi(2)))
                .sum();
            p / all.max(1e-300)
        } else {
            top.tran_mm.powi(2) / tran.powi(2).max(1e-300)
        };
        let _ = writeln!(
            out,
            "dominant source of e_tran: {} ({:.0}% of the sum of squares{})",
            top.source.name(),
            share * 100.0,
            if physics { ", physics" } else { ", covariance" }
        );
    }
}
