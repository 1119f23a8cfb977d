//! Writing a [`Solution`]: the `basecal/solution@1` JSON (docs/formats.md),
//! a readable table, a URDF `<joint>` snippet and ROS 2
//! `static_transform_publisher` arguments; the `fk` printout and its checks.
//!
//! Every name and text from the inputs is escaped for the syntax it goes
//! into ([`crate::names`]), even though names are validated at load.

use std::fmt::Write as _;

use serde::Serialize;

use crate::names::{shell_quote, text_escape, xml_attr_escape, xml_comment_escape};
use crate::pose::{PoseError, PoseOutput, rpy_from_rotation};
use crate::readings::Readings;
use crate::robot::{Chain, JointKind};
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
        let _ = writeln!(
            out,
            "\n{}_from_{}  ({} DOF)",
            text_escape(&t.reference),
            text_escape(&t.robot),
            t.dof.count()
        );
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
        let _ = writeln!(out, "note: {}", text_escape(note));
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

/// The frame of a robot's base, unescaped: `<robot>_<base link>`.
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
            "<!-- basecal {} solution, {} DOF: {} -->",
            solution.method.name(),
            t.dof.count(),
            xml_comment_escape(&format!("{}_from_{}", t.reference, t.robot))
        );
        let _ = writeln!(
            out,
            "<joint name=\"{}\" type=\"fixed\">",
            xml_attr_escape(&format!("{}_to_{}", t.reference, t.robot))
        );
        let _ = writeln!(
            out,
            "  <parent link=\"{}\"/>",
            xml_attr_escape(&frame_name(readings, &t.reference))
        );
        let _ = writeln!(
            out,
            "  <child link=\"{}\"/>",
            xml_attr_escape(&frame_name(readings, &t.robot))
        );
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

/// One `ros2 run tf2_ros static_transform_publisher` command per transform,
/// frame names quoted for a POSIX shell ([`shell_quote`]): one line each
/// unless a name holds a line break, which stays inside its quotes.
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
            shell_quote(&frame_name(readings, &t.reference)),
            shell_quote(&frame_name(readings, &t.robot))
        );
    }
    out
}

/// The joint values of `basecal fk` from their command-line texts (rad, m),
/// a `--` separator among them skipped. Each must be a finite number; the
/// error names the first that is not by its index and text, e.g.
/// `joints[1] = 'nan' is not a finite number: joint values are in rad or m`.
pub fn parse_fk_joints(texts: &[String]) -> Result<Vec<f64>, String> {
    texts
        .iter()
        .filter(|text| *text != "--")
        .enumerate()
        .map(|(i, text)| match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            Ok(_) => Err(format!(
                "joints[{i}] = '{}' is not a finite number: joint values are in rad or m",
                text_escape(text)
            )),
            Err(_) if looks_like_option(text) => Err(format!(
                "joints[{i}] = '{}' is not a number: put options such as --tip before the joint values",
                text_escape(text)
            )),
            Err(_) => Err(format!("joints[{i}] = '{}' is not a number", text_escape(text))),
        })
        .collect()
}

/// Whether a text that is not a number looks like an option: `-x…` or `--…`.
fn looks_like_option(text: &str) -> bool {
    text.strip_prefix('-')
        .is_some_and(|rest| rest.starts_with(|c: char| c == '-' || c.is_ascii_alphabetic()))
}

/// Checks joint values against their URDF limits by the rule `solve` applies
/// to readings ([`Chain::first_out_of_limits`]); the error names the first
/// joint outside, its value and its limits.
pub fn check_fk_limits(chain: &Chain, joints: &[f64]) -> Result<(), String> {
    let Some((i, value)) = chain.first_out_of_limits(joints) else {
        return Ok(());
    };
    let Some(joint) = chain.joints.get(i) else {
        return Ok(());
    };
    let (unit, hint) = match joint.kind {
        JointKind::Revolute if value.abs() > std::f64::consts::TAU => {
            ("rad", ": is it in degrees? values are in radians")
        }
        JointKind::Revolute => ("rad", ""),
        JointKind::Prismatic if value.abs() > 10.0 => ("m", ": is it in millimetres? values are in metres"),
        JointKind::Prismatic => ("m", ""),
    };
    Err(format!(
        "joints[{i}] = {value} {unit} is outside the limits [{}, {}] of joint '{}'{hint}",
        joint.lower,
        joint.upper,
        text_escape(&joint.name)
    ))
}

/// The tip pose of a chain as printed by `basecal fk`: joints, xyz, rpy, matrix.
pub fn fk_text(chain: &Chain, joints: &[f64], base_from_tip: &crate::pose::Pose) -> String {
    let mut out = String::new();
    let p = base_from_tip.translation.vector;
    let rpy = rpy_from_rotation(&base_from_tip.rotation);
    let _ = writeln!(
        out,
        "{}_from_{}",
        text_escape(&chain.base_link),
        text_escape(&chain.tip_link)
    );
    for (joint, value) in chain.joints.iter().zip(joints) {
        let unit = match joint.kind {
            JointKind::Revolute => "rad",
            JointKind::Prismatic => "m",
        };
        let _ = writeln!(out, "  joint {:<24} {value:>12.6} {unit}", text_escape(&joint.name));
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
