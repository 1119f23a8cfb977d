//! Writing a [`Solution`]: the `basecal/solution@1` JSON (docs/formats.md),
//! a readable table, a URDF `<joint>` snippet and ROS 2
//! `static_transform_publisher` arguments; the `fk` printout and its checks.
//!
//! Every name and text from the inputs is escaped for the syntax it goes
//! into ([`crate::names`]), even though names are validated at load.

use crate::problem::{Problem, problem};
use std::fmt::Write as _;

use serde::Serialize;

use crate::names::{shell_quote, text_escape, xml_attr_escape, xml_comment_escape};
use crate::pose::Pose;
use crate::pose::{PoseError, PoseOutput, rpy_from_rotation};
use crate::readings::Readings;
use crate::robot::{Chain, JointKind, ur};
use crate::solve::kinematics::{KinematicCalibration, KinematicError, ParameterEstimate};
use crate::solve::{ModelFramesError, PoseStd, Solution, SuspectContact};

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
    /// Per calibrated robot (`--calibrate`); absent otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub kinematics: Vec<KinematicsRecord>,
}

/// One robot's kinematic calibration in a solution file.
#[derive(Debug, Clone, Serialize)]
pub struct KinematicsRecord {
    /// The robot.
    pub robot: String,
    /// `offsets` or `offsets,lengths`.
    pub mode: &'static str,
    /// Every parameter of the mode, joint by joint from the base, zero first.
    pub parameters: Vec<ParameterEstimate>,
    /// Condition number of the scaled identification Jacobian.
    pub condition_number: f64,
    /// Borm–Menq observability index O1 of the scaled identification Jacobian.
    pub observability_o1: f64,
    /// Largest errors of the identified parameters against `truth.kinematics`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<KinematicError>,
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
    /// Errors against the truth between the robots' model bases (the
    /// as-built errors that are base moves folded in), with what was folded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_model_frames: Option<ModelFramesError>,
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
                error_model_frames: t.error_model_frames.clone(),
            })
            .collect(),
        residual_rms_m: solution.residual_rms_m,
        chi2_per_dof: solution.chi2_per_dof,
        suspect_contacts: solution.suspects.clone(),
        notes: solution.notes.clone(),
        kinematics: solution
            .kinematics
            .iter()
            .map(|k| KinematicsRecord {
                robot: k.robot.clone(),
                mode: k.mode.name(),
                parameters: k.parameters.clone(),
                condition_number: k.condition_number,
                observability_o1: k.observability_o1,
                error: k.error,
            })
            .collect(),
    }
}

/// A command's report as pretty JSON with a final newline; a value that
/// cannot be written (it cannot happen for the report types) is an error
/// naming `command`.
pub fn json_text(value: &impl serde::Serialize, command: &str) -> crate::error::Result<String> {
    serde_json::to_string_pretty(value)
        .map(|text| text + "\n")
        .map_err(|e| crate::error::Error::NotApplicable {
            method: command.into(),
            message: format!("JSON: {e}"),
        })
}

/// The solution as pretty JSON (`basecal/solution@1`, no final newline).
pub fn to_json(solution: &Solution) -> crate::error::Result<String> {
    serde_json::to_string_pretty(&solution_file(solution)).map_err(|e| crate::error::Error::NotApplicable {
        method: "solve".into(),
        message: format!("JSON: {e}"),
    })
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
        if let Some(m) = &t.error_model_frames {
            let _ = writeln!(
                out,
                "  error vs truth between the model bases: e_tran {:.4} mm, e_rot {:.3e} rad, geodesic {:.3e} rad\n    \
                 (as-built errors no contact tells from a base move, folded in: {})",
                m.error.tran_m * 1e3,
                m.error.rot_rad,
                m.error.rot_geodesic_rad,
                text_escape(&m.folded.join(", "))
            );
        }
    }
    if let Some(rms) = solution.residual_rms_m {
        let _ = writeln!(out, "\nresidual RMS {:.4} mm", rms * 1e3);
    }
    if let Some(chi2) = solution.chi2_per_dof {
        let _ = writeln!(out, "χ²/dof {chi2:.3}");
    }
    for calibration in &solution.kinematics {
        kinematics_text(&mut out, calibration);
    }
    for note in &solution.notes {
        let _ = writeln!(out, "note: {}", text_escape(note));
    }
    out
}

/// A robot's calibration as text: identified parameters with 1σ, then those held at 0 and why.
fn kinematics_text(out: &mut String, calibration: &KinematicCalibration) {
    let _ = writeln!(
        out,
        "\nkinematics of {} ({}): condition number {:.3e}, O1 {:.3e}",
        text_escape(&calibration.robot),
        calibration.mode.name(),
        calibration.condition_number,
        calibration.observability_o1
    );
    for p in calibration.parameters.iter().filter(|p| p.identified) {
        let sigma = p.std.map_or("-".to_string(), |s| format!("{s:.2e}"));
        let _ = writeln!(out, "  {:<32} {:>11.3e} ± {sigma}", text_escape(&p.name), p.value);
    }
    for p in calibration.parameters.iter().filter(|p| !p.identified) {
        let _ = writeln!(
            out,
            "  {:<32} held at 0: {}",
            text_escape(&p.name),
            text_escape(p.reason.as_deref().unwrap_or("not identified"))
        );
    }
    if let Some(error) = &calibration.error {
        let mut parts = Vec::new();
        if let Some(e) = error.zero_rad_max {
            parts.push(format!("zero offsets {e:.3e} rad"));
        }
        if let Some(e) = error.origin_m_max {
            parts.push(format!("origins {e:.3e} m"));
        }
        if !parts.is_empty() {
            let _ = writeln!(out, "  largest error vs truth: {}", parts.join(", "));
        }
    }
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

/// A URDF `<joint>` per transform, fixing each robot's base to the
/// reference's (and with `--calibrate` the calibrated joints), inside one
/// `<robot name="basecal_solution">` element: a well-formed XML document
/// whose joints go into the cell's URDF.
pub fn to_urdf(solution: &Solution, readings: &Readings) -> String {
    let mut inner = String::new();
    urdf_joints(&mut inner, solution, readings);
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<!-- basecal's solution: copy these joints into the cell's URDF -->\n\
         <robot name=\"basecal_solution\">\n",
    );
    for line in inner.lines() {
        let _ = writeln!(out, "  {line}");
    }
    out.push_str("</robot>\n");
    out
}

/// The joints of [`to_urdf`], unindented.
fn urdf_joints(out: &mut String, solution: &Solution, readings: &Readings) {
    for t in &solution.transforms {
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
        let _ = writeln!(out, "  <origin {}/>", origin_attributes(&t.reference_from_robot));
        let _ = writeln!(out, "</joint>");
    }
    for calibration in &solution.kinematics {
        calibrated_joints_urdf(out, solution, calibration, readings);
    }
}

/// The `xyz` and `rpy` attributes of an origin, 9 decimals.
fn origin_attributes(pose: &Pose) -> String {
    let p = pose.translation.vector;
    let rpy = rpy_from_rotation(&pose.rotation);
    format!(
        "xyz=\"{} {} {}\" rpy=\"{} {} {}\"",
        fixed9(p.x),
        fixed9(p.y),
        fixed9(p.z),
        fixed9(rpy[0]),
        fixed9(rpy[1]),
        fixed9(rpy[2])
    )
}

/// The calibrated robot's moving joints as URDF `<joint>` elements: the
/// corrected origin (translation correction added; the zero offset folded
/// in as a turn about the joint axis, or a shift along it for a prismatic
/// joint), with parent, child and axis as in the URDF. They replace the
/// joints of the same name; limits and dynamics stay as in the robot's URDF.
fn calibrated_joints_urdf(
    out: &mut String,
    solution: &Solution,
    calibration: &KinematicCalibration,
    readings: &Readings,
) {
    let Some(model) = readings.robots.get(&calibration.robot).and_then(Option::as_ref) else {
        return;
    };
    let corrected = model.chain.corrected(&calibration.correction);
    let _ = writeln!(
        out,
        "<!-- basecal {} with calibrate {} of {}: its moving joints with corrected origins (zero offsets folded into \
         the origin, so the joint readings stay as the controller gives them); replace these joints' origins in {} \
         and keep their limits -->",
        solution.method.name(),
        calibration.mode.name(),
        xml_comment_escape(&calibration.robot),
        xml_comment_escape(&model.urdf_path.display().to_string())
    );
    let mut parent = corrected.base_link.clone();
    for segment in &corrected.segments {
        if let Some(index) = segment.moving {
            let joint = &corrected.joints[index];
            let kind = match joint.kind {
                JointKind::Revolute if joint.lower.is_infinite() || joint.upper.is_infinite() => "continuous",
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
            };
            let axis = joint.axis.into_inner();
            let _ = writeln!(
                out,
                "<joint name=\"{}\" type=\"{kind}\">",
                xml_attr_escape(&segment.joint_name)
            );
            let _ = writeln!(out, "  <origin {}/>", origin_attributes(&segment.parent_from_joint));
            let _ = writeln!(out, "  <parent link=\"{}\"/>", xml_attr_escape(&parent));
            let _ = writeln!(out, "  <child link=\"{}\"/>", xml_attr_escape(&segment.child_link));
            let _ = writeln!(
                out,
                "  <axis xyz=\"{} {} {}\"/>",
                fixed9(axis.x),
                fixed9(axis.y),
                fixed9(axis.z)
            );
            let _ = writeln!(out, "</joint>");
        }
        parent = segment.child_link.clone();
    }
}

/// The corrected kinematics of the calibrated UR arm as ur_description's
/// `config/<model>/default_kinematics.yaml` (the file a UR driver's
/// calibration tool extracts), in ur_description's own frames
/// ([`crate::robot::ur`]): what ur_macro.xacro builds from it is the
/// calibrated model. The `hash:` is basecal's. An error when no calibrated
/// robot is a UR arm ur_description can build, or when several are.
pub fn to_ur_calibration(solution: &Solution, readings: &Readings) -> Result<String, Problem> {
    if solution.kinematics.is_empty() {
        return Err(Problem::new(
            "--format ur-calibration needs --calibrate (offsets or offsets,lengths)",
        ));
    }
    let mut arms = Vec::new();
    let mut others = Vec::new();
    for calibration in &solution.kinematics {
        let Some(model) = readings.robots.get(&calibration.robot).and_then(Option::as_ref) else {
            continue;
        };
        match ur::ur_kinematics(model, &calibration.correction) {
            Ok(kinematics) => arms.push((calibration, model, kinematics)),
            Err(why) => others.push(format!("'{}' {why}", text_escape(&calibration.robot))),
        }
    }
    let (calibration, model, kinematics) = match arms.as_slice() {
        [one] => one,
        [] => {
            return Err(problem!(
                "--format ur-calibration needs a calibrated Universal Robots arm, but {}",
                others.join("; ")
            ));
        }
        several => {
            return Err(problem!(
                "--format ur-calibration writes one arm's file, but {} are calibrated UR arms: solve readings of one at a time",
                several
                    .iter()
                    .map(|(c, _, _)| format!("'{}'", text_escape(&c.robot)))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    };
    let source = match &model.ur_kinematics {
        Some(source) => format!("its kinematics file {}", source.path.display()),
        None => format!("its URDF {}", model.urdf_path.display()),
    };
    let comment = format!(
        "{}'s kinematics as calibrated by basecal ({} --calibrate {}, from {source}),\n\
         in ur_description's frames: pass this file as ur.urdf.xacro's kinematics_params.\n\
         The hash is basecal's: ur_description does not read it; the UR driver compares it with the\n\
         controller's calibration checksum and logs an error that they differ, then carries on.",
        calibration.robot,
        solution.method.name(),
        calibration.mode.name()
    );
    Ok(kinematics.to_yaml(&calibration.robot, &comment))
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
pub fn parse_fk_joints(texts: &[String]) -> Result<Vec<f64>, Problem> {
    texts
        .iter()
        .filter(|text| *text != "--")
        .enumerate()
        .map(|(i, text)| match text.parse::<f64>() {
            Ok(value) if value.is_finite() => Ok(value),
            Ok(_) => Err(problem!(
                "joints[{i}] = '{}' is not a finite number: joint values are in rad or m",
                text_escape(text)
            )),
            Err(_) if looks_like_option(text) => Err(problem!(
                "joints[{i}] = '{}' is not a number: put options such as --tip before the joint values",
                text_escape(text)
            )),
            Err(_) => Err(problem!("joints[{i}] = '{}' is not a number", text_escape(text))),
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
pub fn check_fk_limits(chain: &Chain, joints: &[f64]) -> Result<(), Problem> {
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
    Err(problem!(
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

/// The format tag of [`FkRecord`].
pub const FK_FORMAT: &str = "basecal/fk@1";

/// One joint value of an `fk` query.
#[derive(Debug, Clone, Serialize)]
pub struct FkJoint {
    /// The URDF joint name.
    pub name: String,
    /// `revolute` (value in rad) or `prismatic` (value in m).
    pub kind: &'static str,
    /// The joint value given.
    pub value: f64,
}

/// The `fk` result as data (`basecal/fk@1`).
#[derive(Debug, Clone, Serialize)]
pub struct FkRecord {
    /// [`FK_FORMAT`].
    pub format: &'static str,
    /// The chain's root link.
    pub base_link: String,
    /// The tip link.
    pub tip_link: String,
    /// The moving joints from base to tip, with the values given.
    pub joints: Vec<FkJoint>,
    /// `base_link_from_tip_link`.
    pub pose: PoseOutput,
}

/// The `fk` printout as `basecal/fk@1`: the chain's links, the joints
/// with their values and the tip pose (xyz, RPY, quaternion, matrix).
pub fn fk_record(chain: &Chain, joints: &[f64], base_from_tip: &crate::pose::Pose) -> FkRecord {
    FkRecord {
        format: FK_FORMAT,
        base_link: chain.base_link.clone(),
        tip_link: chain.tip_link.clone(),
        joints: chain
            .joints
            .iter()
            .zip(joints)
            .map(|(joint, value)| FkJoint {
                name: joint.name.clone(),
                kind: match joint.kind {
                    JointKind::Revolute => "revolute",
                    JointKind::Prismatic => "prismatic",
                },
                value: *value,
            })
            .collect(),
        pose: PoseOutput::from_pose(base_from_tip),
    }
}
