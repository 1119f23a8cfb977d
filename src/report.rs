//! Writing a [`Solution`]: the `basecal/solution@1` JSON (FORMATS.md), a
//! readable table, a URDF `<joint>` snippet and ROS 2
//! `static_transform_publisher` arguments.

use std::fmt::Write as _;

use serde::Serialize;

use crate::pose::{PoseError, PoseOutput, rpy_from_rotation};
use crate::readings::Readings;
use crate::solve::{PoseStd, Solution, SuspectContact};

/// The `format` value of a solution file.
pub const SOLUTION_FORMAT: &str = "basecal/solution@1";

/// A solution file as written.
#[derive(Debug, Clone, Serialize)]
pub struct SolutionFile {
    /// Always [`SOLUTION_FORMAT`].
    pub format: &'static str,
    /// `paper`, `rigid` or `ml`.
    pub method: &'static str,
    /// One per robot other than the reference.
    pub transforms: Vec<TransformRecord>,
    /// RMS residual length over contacts, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residual_rms_m: Option<f64>,
    /// χ² per degree of freedom.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chi2_per_dof: Option<f64>,
    /// Contacts with implausible residuals, worst first.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub suspect_contacts: Vec<SuspectContact>,
    /// Assumptions and warnings in words.
    pub notes: Vec<String>,
}

/// One transform in a solution file.
#[derive(Debug, Clone, Serialize)]
pub struct TransformRecord {
    /// The reference robot.
    pub reference: String,
    /// The robot located.
    pub robot: String,
    /// 4 (levelled) or 6.
    pub dof: usize,
    /// `reference_from_robot`.
    pub pose: PoseOutput,
    /// 1σ per axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std: Option<PoseStd>,
    /// Errors against the truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<PoseError>,
}

/// The solution file of a solution.
pub fn solution_file(solution: &Solution) -> SolutionFile {
    SolutionFile {
        format: SOLUTION_FORMAT,
        method: solution.method.name(),
        transforms: solution
            .transforms
            .iter()
            .map(|t| TransformRecord {
                reference: t.reference.clone(),
                robot: t.robot.clone(),
                dof: t.dof.count(),
                pose: PoseOutput::from_pose(&t.reference_from_robot),
                std: t.std,
                error: t.error,
            })
            .collect(),
        residual_rms_m: solution.residual_rms_m,
        chi2_per_dof: solution.chi2_per_dof,
        suspect_contacts: solution.suspects.clone(),
        notes: solution.notes.clone(),
    }
}

/// The solution as pretty JSON.
pub fn to_json(solution: &Solution) -> String {
    // Serialising plain structs of numbers and strings cannot fail.
    serde_json::to_string_pretty(&solution_file(solution)).unwrap_or_default()
}

/// The solution as a readable table.
pub fn to_text(solution: &Solution) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "method {}", solution.method.name());
    for t in &solution.transforms {
        let p = t.reference_from_robot.translation.vector;
        let rpy = rpy_from_rotation(&t.reference_from_robot.rotation);
        let _ = writeln!(out, "\n{}_from_{}  ({} DOF)", t.reference, t.robot, t.dof.count());
        let _ = writeln!(out, "  {:<6} {:>14} {:>12}", "axis", "value", "1σ");
        let names = ["x m", "y m", "z m", "roll rad", "pitch rad", "yaw rad"];
        let values = [p.x, p.y, p.z, rpy[0], rpy[1], rpy[2]];
        for (i, (name, value)) in names.iter().zip(values).enumerate() {
            let sigma = match &t.std {
                Some(std) if i < 3 => format!("{:.3e}", std.xyz_m[i]),
                Some(std) if std.rpy_rad[i - 3] == 0.0 => "assumed".to_string(),
                Some(std) => format!("{:.3e}", std.rpy_rad[i - 3]),
                None => "-".to_string(),
            };
            let _ = writeln!(out, "  {name:<9} {value:>14.7} {sigma:>12}");
        }
        if let Some(e) = &t.error {
            let _ = writeln!(
                out,
                "  error vs truth: e_tran {:.4} mm, e_rot {:.3e} rad (paper's RPY metric), geodesic {:.3e} rad",
                e.tran_m * 1e3,
                e.rot_rad,
                e.rot_geodesic_rad
            );
        }
    }
    if let Some(rms) = solution.residual_rms_m {
        let _ = writeln!(out, "\nresidual RMS {:.4} mm", rms * 1e3);
    }
    if let Some(chi2) = solution.chi2_per_dof {
        let _ = writeln!(out, "χ²/dof {chi2:.3}");
    }
    for note in &solution.notes {
        let _ = writeln!(out, "note: {note}");
    }
    out
}

/// A value with 9 decimals (nanometres, nanoradians), without a sign on zero.
fn fixed9(value: f64) -> String {
    let text = format!("{value:.9}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_string()
    } else {
        text
    }
}

fn frame_name(readings: &Readings, robot: &str) -> String {
    match readings.robots.get(robot).and_then(Option::as_ref) {
        Some(model) => format!("{robot}_{}", model.chain.base_link),
        None => format!("{robot}_base"),
    }
}

/// A URDF `<joint>` per transform, fixing each robot's base to the reference's.
pub fn to_urdf(solution: &Solution, readings: &Readings) -> String {
    let mut out = String::new();
    for t in &solution.transforms {
        let p = t.reference_from_robot.translation.vector;
        let rpy = rpy_from_rotation(&t.reference_from_robot.rotation);
        let _ = writeln!(
            out,
            "<!-- basecal {} solution, {} DOF: {}_from_{} -->",
            solution.method.name(),
            t.dof.count(),
            t.reference,
            t.robot
        );
        let _ = writeln!(out, "<joint name=\"{}_to_{}\" type=\"fixed\">", t.reference, t.robot);
        let _ = writeln!(out, "  <parent link=\"{}\"/>", frame_name(readings, &t.reference));
        let _ = writeln!(out, "  <child link=\"{}\"/>", frame_name(readings, &t.robot));
        let _ = writeln!(
            out,
            "  <origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
            fixed9(p.x),
            fixed9(p.y),
            fixed9(p.z),
            fixed9(rpy[0]),
            fixed9(rpy[1]),
            fixed9(rpy[2])
        );
        let _ = writeln!(out, "</joint>");
    }
    out
}

/// One `ros2 run tf2_ros static_transform_publisher` command per transform.
pub fn to_ros2(solution: &Solution, readings: &Readings) -> String {
    let mut out = String::new();
    for t in &solution.transforms {
        let p = t.reference_from_robot.translation.vector;
        let rpy = rpy_from_rotation(&t.reference_from_robot.rotation);
        let _ = writeln!(
            out,
            "ros2 run tf2_ros static_transform_publisher --x {} --y {} --z {} --roll {} --pitch {} --yaw {} --frame-id {} --child-frame-id {}",
            fixed9(p.x),
            fixed9(p.y),
            fixed9(p.z),
            fixed9(rpy[0]),
            fixed9(rpy[1]),
            fixed9(rpy[2]),
            frame_name(readings, &t.reference),
            frame_name(readings, &t.robot)
        );
    }
    out
}

/// The tip pose of a chain as printed by `basecal fk`: joints, xyz, rpy, matrix.
pub fn fk_text(chain: &crate::robot::Chain, joints: &[f64], base_from_tip: &crate::pose::Pose) -> String {
    let mut out = String::new();
    let p = base_from_tip.translation.vector;
    let rpy = rpy_from_rotation(&base_from_tip.rotation);
    let _ = writeln!(out, "{}_from_{}", chain.base_link, chain.tip_link);
    for (joint, value) in chain.joints.iter().zip(joints) {
        let unit = match joint.kind {
            crate::robot::JointKind::Revolute => "rad",
            crate::robot::JointKind::Prismatic => "m",
        };
        let _ = writeln!(out, "  joint {:<24} {value:>12.6} {unit}", joint.name);
    }
    let _ = writeln!(out, "xyz_m   {:>12.6} {:>12.6} {:>12.6}", p.x, p.y, p.z);
    let _ = writeln!(out, "rpy_rad {:>12.6} {:>12.6} {:>12.6}", rpy[0], rpy[1], rpy[2]);
    let h = base_from_tip.to_homogeneous();
    let _ = writeln!(out, "matrix");
    for r in 0..4 {
        let _ = writeln!(
            out,
            "  {:>10.6} {:>10.6} {:>10.6} {:>10.6}",
            h[(r, 0)],
            h[(r, 1)],
            h[(r, 2)],
            h[(r, 3)]
        );
    }
    out
}
