//! The plan as text: the report and the `[[contacts]]` TOML.

use std::fmt::Write as _;

use super::{Plan, PlanRun, RANDOM_PLANS, ROD_ANGLE_STEP_DEG, ROD_LENGTHS};
use crate::scene::{PlannedContact, Scene};
use crate::stand::CupReading;
use crate::study::fast::FAST_LABEL;

/// A number as TOML writes it: rounded to 1e-6, shortest form that reads back the same.
fn toml_number(value: f64) -> String {
    rounded(value).to_string()
}

/// The contacts as scene `[[contacts]]` tables (rod angles in degrees).
pub fn contacts_toml(scene: &Scene, contacts: &[PlannedContact]) -> String {
    let mut out = String::new();
    for contact in contacts {
        let name = toml::Value::String(scene.robots[contact.robot].name.clone());
        let _ = writeln!(out, "\n[[contacts]]\nrobot = {name}");
        match contact.reading {
            CupReading::Slide { slide_m } => {
                let _ = writeln!(out, "cup = \"slide\"\nslide_m = {}", toml_number(slide_m));
            }
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => {
                let _ = writeln!(
                    out,
                    "cup = \"rod\"\nslide_m = {}\nrod_angle_deg = {}\nrod_length_m = {}",
                    toml_number(slide_m),
                    toml_number(rod_angle_rad.to_degrees()),
                    toml_number(rod_length_m)
                );
            }
        }
        if contact.needle_tilt_rad != [0.0; 2] {
            let [x, y] = contact.needle_tilt_rad;
            let _ = writeln!(
                out,
                "needle_tilt_deg = [{}, {}]",
                toml_number(x.to_degrees()),
                toml_number(y.to_degrees())
            );
        }
    }
    out
}

/// The plan file: a comment naming how it was made, then the contacts.
pub fn plan_toml(plan: &Plan) -> String {
    let counts: Vec<String> = plan
        .selections
        .iter()
        .map(|s| format!("{} {}", s.chosen.len(), s.robot))
        .collect();
    let mut out = format!(
        "# Contacts planned by `basecal plan` for {} ({}): {}, D-optimal for {}.\n\
         # Replace a scene's [[contacts]] with these tables.\n",
        crate::names::text_escape(&plan.scene.name),
        crate::names::path_text(&plan.scene.path),
        counts.join(" + "),
        match plan.calibration {
            Some(c) => format!("ml --calibrate {}", c.name()),
            None => "ml".to_string(),
        }
    );
    out.push_str(&contacts_toml(&plan.scene, &plan.scene.contacts));
    out
}

/// The plan's report: a heading, then a table per step (the pool, the
/// selection, the predicted accuracy, with `--calibrate` the calibration)
/// and the notes.
pub fn to_text(plan: &Plan) -> String {
    let method = match plan.calibration {
        Some(c) => format!("ml --calibrate {}", c.name()),
        None => "ml".to_string(),
    };
    let mut out = format!(
        "contact plan of {} ({}), D-optimal for {method}; prediction: {method}'s covariance at exact readings, {FAST_LABEL}\n\n",
        crate::names::text_escape(&plan.scene.name),
        crate::names::path_text(&plan.scene.path)
    );
    pool_table(&mut out, plan);
    selection_table(&mut out, plan);
    accuracy_table(&mut out, plan);
    if !plan.accuracy.calibration.is_empty() {
        calibration_table(&mut out, plan);
    }
    notes(&mut out, plan);
    out
}

/// The candidate pool per robot.
fn pool_table(out: &mut String, plan: &Plan) {
    let _ = writeln!(
        out,
        "candidate pool (the rail on a grid, rod angle every {ROD_ANGLE_STEP_DEG}°, {ROD_LENGTHS} rod lengths; \
         IK from home; every design check of a contact passed):\n\
         | robot | rail step m | poses in reach | pass design | information columns | held by the whole pool |\n\
         |---|---:|---:|---:|---:|---:|"
    );
    for s in &plan.selections {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            s.robot,
            s.slide_step_m,
            s.in_reach,
            s.candidates.len(),
            s.columns,
            s.held.len()
        );
    }
}

/// The selection per robot.
fn selection_table(out: &mut String, plan: &Plan) {
    let _ = writeln!(
        out,
        "\nselection (greedy, then Fedorov exchange; log det of the unit-scaled information matrix):\n\
         | robot | contacts | log det plan | log det random (mean of {RANDOM_PLANS}) | swaps | exchange passes |\n\
         |---|---:|---:|---:|---:|---:|"
    );
    for s in &plan.selections {
        let _ = writeln!(
            out,
            "| {} | {} | {:.2} | {:.2} | {} | {} |",
            s.robot,
            s.chosen.len(),
            s.log_det,
            s.random_log_det,
            s.exchanges,
            s.passes
        );
    }
}

/// The predicted accuracy per located robot: the plan, the random plans and the scene's contacts.
fn accuracy_table(out: &mut String, plan: &Plan) {
    let random = &plan.random;
    let _ = writeln!(
        out,
        "\npredicted accuracy (RMS of reference_from_robot's error; random: mean over {} of {RANDOM_PLANS} seeded plans, seed {}):\n\
         | robot | e_tran mm plan | e_tran mm random | e_tran mm scene's contacts | e_rot mrad plan | e_rot mrad random | e_rot mrad scene's contacts |\n\
         |---|---:|---:|---:|---:|---:|---:|",
        random.solved, plan.seed
    );
    for ((name, tran, rot), (_, random_tran, random_rot)) in plan.accuracy.located.iter().zip(&random.located) {
        let current = plan
            .current
            .as_ref()
            .ok()
            .and_then(|c| c.located.iter().find(|(n, _, _)| n == name));
        let (current_tran, current_rot) = current.map_or(("–".to_string(), "–".to_string()), |(_, t, r)| {
            (format!("{t:.4}"), format!("{r:.5}"))
        });
        let _ = writeln!(
            out,
            "| {name} in {}'s frame | {tran:.4} | {random_tran:.4} | {current_tran} | {rot:.5} | {random_rot:.5} | {current_rot} |",
            plan.scene.robots[plan.scene.reference].name
        );
    }
    if let Err(message) = &plan.current {
        let _ = writeln!(out, "the scene's own contacts: not predicted: {message}");
    }
}

/// With `--calibrate`: identified and held parameters and condition numbers per robot.
fn calibration_table(out: &mut String, plan: &Plan) {
    let _ = writeln!(
        out,
        "\ncalibration (identified / held kinematic parameters, condition number of the scaled identification Jacobian):\n\
         | robot | identified plan | held plan | condition plan | identified random | held random | condition random | identified / condition scene's contacts |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for (c, (_, identified, held, condition)) in plan.accuracy.calibration.iter().zip(&plan.random.calibration) {
        let current = plan
            .current
            .as_ref()
            .ok()
            .and_then(|a| a.calibration.iter().find(|k| k.robot == c.robot))
            .map_or("–".to_string(), |k| {
                format!("{} / {:.1}", k.identified, k.condition_number)
            });
        let _ = writeln!(
            out,
            "| {} | {} | {} | {:.1} | {identified:.1} | {held:.1} | {condition:.1} | {current} |",
            c.robot, c.identified, c.held, c.condition_number
        );
    }
}

/// The random plans `ml` could not solve, and the contacts on another IK branch.
fn notes(out: &mut String, plan: &Plan) {
    let random = &plan.random;
    if random.failed > 0 {
        let _ = writeln!(
            out,
            "\n{} of {RANDOM_PLANS} random plans could not be solved (not in the means), e.g. {}",
            random.failed,
            random.first_failure.as_deref().unwrap_or("")
        );
    }
    if plan.other_branch > 0 {
        let _ = writeln!(
            out,
            "\nnote: {} planned contacts posed from the previous contact land on other joints than from home \
             (their information differs from the pool's)",
            plan.other_branch
        );
    }
}

/// The first random comparison plan's file.
pub(super) fn random_toml(plan: &Plan) -> String {
    format!(
        "# The first random comparison plan of `basecal plan` (seed {}) for {}.\n{}",
        plan.seed,
        crate::names::text_escape(&plan.scene.name),
        contacts_toml(&plan.scene, &plan.first_random)
    )
}

/// The readable report of a run of `basecal plan`: without a plan file the
/// report is followed by the contacts' TOML.
pub fn run_text(run: &PlanRun) -> String {
    let plan = &run.plan;
    let mut text = to_text(plan);
    match &run.plan_file {
        Some(out) => {
            let _ = writeln!(
                text,
                "\nwrote {} contacts to {}",
                plan.scene.contacts.len(),
                crate::names::path_text(out)
            );
        }
        None => {
            text.push('\n');
            text.push_str(&plan_toml(plan));
        }
    }
    if let Some(random) = &run.random_file {
        let _ = writeln!(
            text,
            "wrote the first random plan to {}",
            crate::names::path_text(random)
        );
    }
    text
}

/// A number as the plan's TOML writes it (rounded to 1e-6, no `-0`).
pub(super) fn rounded(value: f64) -> f64 {
    let rounded = (value * 1e6).round() / 1e6;
    if rounded == 0.0 { 0.0 } else { rounded }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_numbers_read_back() {
        assert_eq!(toml_number(0.35), "0.35");
        assert_eq!(toml_number(-160.0), "-160");
        assert_eq!(toml_number(-0.0), "0");
        assert_eq!(toml_number((-160f64).to_radians().to_degrees()), "-160");
    }
}
