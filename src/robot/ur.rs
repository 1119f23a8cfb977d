//! Universal Robots' kinematics file: the layout of ur_description's
//! `config/<model>/default_kinematics.yaml`, which is also what the UR
//! driver's calibration tool extracts from a controller (each UR leaves the
//! factory with its own).
//!
//! # ur_description's frames
//!
//! ur_description's `ur_macro.xacro` builds the arm as `base_link` →(turn π
//! about z) `base_link_inertia` → `shoulder_pan_joint` … `wrist_3_joint`,
//! each joint turning about its own +z, with the six file entries
//! (`shoulder`, `upper_arm`, `forearm`, `wrist_1`, `wrist_2`, `wrist_3`) as
//! the joints' `<origin>`s, then `wrist_3_link` → `flange` → `tool0` as two
//! rotations whose product is the identity. Its link frames sit on the joint
//! axes at other points than a URDF written from DH parameters puts them
//! (basecal's `assets/robots/ur5e/robot.urdf`: 0.1625, 0, 0, 0.1333, 0.0997
//! and 0.0996 m further along the six axes), so the entries are not a DH
//! URDF's joint origins.
//!
//! [`UrFrames`] places ur_description's link frame of each joint on a chain:
//! on the joint's axis at the foot of the common perpendicular with the next
//! axis (with the previous axis where the next is parallel; where both are,
//! the projection of the previous link frame's origin), the last one at the
//! projection of `tool0` onto the last axis. On a chain built from
//! ur_description these are its own link frames; on basecal's DH URDF they
//! are the shifts above. The frames are taken from the nominal model, so a
//! calibration moves them with the links it corrects, and a file read onto a
//! URDF and written back gives the same entries.
//!
//! The chain's root is ur_description's `base_link_inertia` (the
//! controller's base frame, also ur_description's `base`), unless the chain
//! passes a link called `base_link_inertia`, which is then used.

use crate::problem::{Problem, problem};
use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use yaml_rust2::Yaml;

pub use super::UrSource;
use super::urdf::RobotModel;
use super::{Chain, JointKind, KinematicCorrection};
use crate::error::{Error, Result};
use crate::names::text_escape;
use crate::pose::{Pose, pose_from_xyz_rpy, rpy_from_rotation};

/// The URDF joints of a Universal Robots arm, in the order of the
/// kinematics file's entries, with each joint's entry name.
pub const UR_JOINTS: [(&str, &str); 6] = [
    ("shoulder_pan_joint", "shoulder"),
    ("shoulder_lift_joint", "upper_arm"),
    ("elbow_joint", "forearm"),
    ("wrist_1_joint", "wrist_1"),
    ("wrist_2_joint", "wrist_2"),
    ("wrist_3_joint", "wrist_3"),
];

/// The keys of each entry, in the file's order: m, m, m, rad, rad, rad.
const ENTRY_KEYS: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// Largest magnitude of an entry's `x`, `y`, `z`, m (as URDF origins).
const MAX_OFFSET_M: f64 = 100.0;

/// Largest magnitude of an entry's `roll`, `pitch`, `yaw`, rad (as URDF origins).
const MAX_ANGLE_RAD: f64 = 100.0;

/// Largest number of `[` and `{` in a file: a kinematics file needs a few;
/// the bound keeps the YAML parser's recursion shallow.
const MAX_FLOW_OPENERS: usize = 64;

/// How far from +z a joint axis, or from a screw about z the wrist-to-tool0
/// transform, may be and still be written in ur_description's frames.
const FRAME_TOLERANCE: f64 = 1e-9;

/// Axes closer to parallel than this (the sine of their angle) have no
/// well-placed common perpendicular.
const PARALLEL_SINE: f64 = 1e-3;

/// The kinematics of a UR arm as its kinematics file holds them.
#[derive(Debug, Clone, PartialEq)]
pub struct UrKinematics {
    /// Per entry (`shoulder` … `wrist_3`), `parent_from_joint`: the joint's
    /// origin as ur_macro.xacro builds it (the shoulder's parent is
    /// `base_link_inertia`, the others the previous joint's link).
    pub origins: [Pose; 6],
    /// The file's `hash` as written, if any (ur_description does not read it).
    pub hash: Option<String>,
}

/// Where ur_description's link frames sit on a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct UrFrames {
    /// Index into [`Chain::segments`] of the first segment after the UR base
    /// frame (0 unless the chain passes `base_link_inertia`).
    first_segment: usize,
    /// Index into [`Chain::segments`] of each UR joint.
    joint_segment: [usize; 6],
    /// Index into [`Chain::segments`] of the segment whose child is `tool0`.
    tool0_segment: usize,
    /// Per joint, `joint_from_ur_link`: a shift along, and (the last) a turn
    /// about, the joint's axis.
    joint_from_ur_link: [Pose; 6],
}

/// The product of the origins of `segments[range]` (no joint motion).
fn fixed_product(chain: &Chain, range: std::ops::Range<usize>) -> Pose {
    chain.segments[range]
        .iter()
        .fold(Pose::identity(), |acc, segment| acc * segment.parent_from_joint)
}

/// A shift along z and a turn about it.
fn screw_z(shift_m: f64, turn_rad: f64) -> Pose {
    Pose::from_parts(
        Translation3::new(0.0, 0.0, shift_m),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn_rad),
    )
}

/// Signed distance along axis `(point_a, dir_a)` to the foot of its common
/// perpendicular with axis `(point_b, dir_b)`, or `None` when they are parallel.
fn perpendicular_foot(
    point_a: &Vector3<f64>,
    dir_a: &Vector3<f64>,
    point_b: &Vector3<f64>,
    dir_b: &Vector3<f64>,
) -> Option<f64> {
    let cross = dir_a.cross(dir_b);
    let sine_squared = cross.norm_squared();
    if sine_squared < PARALLEL_SINE * PARALLEL_SINE {
        return None;
    }
    // Closest points: a + s·da and b + t·db with (a + s·da − b − t·db) ⊥ da, db.
    let w = point_b - point_a;
    Some(w.cross(dir_b).dot(&cross) / sine_squared)
}

impl UrFrames {
    /// The frames of a chain whose moving joints are the six UR joints, in
    /// order, each revolute about its +z, with a `tool0` link after the last
    /// one that is a shift along and a turn about its axis. The error says
    /// which condition fails.
    pub fn of(chain: &Chain) -> std::result::Result<UrFrames, Problem> {
        let names: Vec<&str> = chain.joints.iter().map(|j| j.name.as_str()).collect();
        if names != UR_JOINTS.map(|(joint, _)| joint) {
            return Err(problem!(
                "is not a Universal Robots arm: its moving joints are {}, not {}",
                text_escape(&names.join(", ")),
                UR_JOINTS.map(|(joint, _)| joint).join(", ")
            ));
        }
        for joint in &chain.joints {
            if joint.kind != JointKind::Revolute || (joint.axis.into_inner() - Vector3::z()).norm() > FRAME_TOLERANCE {
                return Err(problem!(
                    "joint '{}' does not turn about its +z axis, as ur_macro.xacro's joints do",
                    text_escape(&joint.name)
                ));
            }
        }
        let mut joint_segment = [0; 6];
        for (slot, (index, _)) in joint_segment
            .iter_mut()
            .zip(chain.segments.iter().enumerate().filter(|(_, s)| s.moving.is_some()))
        {
            *slot = index;
        }
        let first_segment = chain.segments[..joint_segment[0]]
            .iter()
            .position(|s| s.child_link == "base_link_inertia")
            .map_or(0, |index| index + 1);
        let tool0_segment = chain.segments[joint_segment[5]..]
            .iter()
            .position(|s| s.child_link == "tool0")
            .map(|index| index + joint_segment[5])
            .ok_or_else(|| {
                Problem::new("has no link 'tool0' after wrist_3_joint: ur_description's arm ends at tool0")
            })?;
        if tool0_segment == joint_segment[5] {
            return Err(Problem::new(
                "wrist_3_joint's child is tool0: ur_description has a wrist_3_link before it",
            ));
        }
        // The joint frames (before each joint's motion) at zero joints, in the base frame.
        let mut base_from_joint = [Pose::identity(); 6];
        let mut base_from_link = Pose::identity();
        for (index, segment) in chain.segments.iter().enumerate() {
            base_from_link *= segment.parent_from_joint;
            if let Some(joint) = joint_segment.iter().position(|&s| s == index) {
                base_from_joint[joint] = base_from_link;
            }
        }
        let wrist_3_from_tool0 = fixed_product(chain, joint_segment[5] + 1..tool0_segment + 1);
        let tail = wrist_3_from_tool0.translation.vector;
        let tail_axis = wrist_3_from_tool0.rotation * Vector3::z();
        if tail.xy().norm() > FRAME_TOLERANCE || (tail_axis - Vector3::z()).norm() > FRAME_TOLERANCE {
            return Err(problem!(
                "wrist_3_link → tool0 is not a shift along and a turn about wrist_3_joint's axis (translation {:?} m): \
                 ur_description's flange and tool0 joints are rotations only",
                [tail.x, tail.y, tail.z]
            ));
        }
        let point = |i: usize| base_from_joint[i].translation.vector;
        let axis = |i: usize| base_from_joint[i].rotation * Vector3::z();
        let mut shift_m = [0.0; 6];
        for i in 0..5 {
            let next = perpendicular_foot(&point(i), &axis(i), &point(i + 1), &axis(i + 1));
            let previous = i
                .checked_sub(1)
                .and_then(|p| perpendicular_foot(&point(i), &axis(i), &point(p), &axis(p)));
            shift_m[i] = match (next, previous) {
                (Some(foot), _) | (None, Some(foot)) => foot,
                (None, None) if i == 0 => 0.0,
                (None, None) => {
                    let previous_link = point(i - 1) + axis(i - 1) * shift_m[i - 1];
                    (previous_link - point(i)).dot(&axis(i))
                }
            };
        }
        shift_m[5] = tail.z;
        let turn_rad = wrist_3_from_tool0.rotation.scaled_axis().z;
        let mut joint_from_ur_link = shift_m.map(|shift| screw_z(shift, 0.0));
        joint_from_ur_link[5] = screw_z(shift_m[5], turn_rad);
        Ok(UrFrames {
            first_segment,
            joint_segment,
            tool0_segment,
            joint_from_ur_link,
        })
    }

    /// The kinematics file's entries of `chain`, a chain with the segment
    /// structure these frames were found on (the nominal one, or it corrected).
    pub fn kinematics_of(&self, chain: &Chain) -> UrKinematics {
        let mut origins = [Pose::identity(); 6];
        let mut previous_end = self.first_segment;
        for (i, &segment) in self.joint_segment.iter().enumerate() {
            // From the previous joint's link (or the UR base) to this joint's frame.
            let link_from_joint = fixed_product(chain, previous_end..segment + 1);
            let ur_link_from_link = match i {
                0 => Pose::identity(),
                _ => self.joint_from_ur_link[i - 1].inverse(),
            };
            origins[i] = ur_link_from_link * link_from_joint * self.joint_from_ur_link[i];
            previous_end = segment + 1;
        }
        UrKinematics { origins, hash: None }
    }

    /// `chain` with its six UR joints' origins set from `kinematics`, the
    /// links (and the fixed segments between) kept: the chain whose forward
    /// kinematics ur_macro.xacro builds from the file.
    pub fn apply(&self, chain: &Chain, kinematics: &UrKinematics) -> Chain {
        let mut out = chain.clone();
        let mut previous_end = self.first_segment;
        for (i, &segment) in self.joint_segment.iter().enumerate() {
            let ur_link_from_link = match i {
                0 => Pose::identity(),
                _ => self.joint_from_ur_link[i - 1].inverse(),
            };
            let between = fixed_product(chain, previous_end..segment);
            // ur_link_from_link · between · origin · joint_from_ur_link = entry.
            out.segments[segment].parent_from_joint = between.inverse()
                * ur_link_from_link.inverse()
                * kinematics.origins[i]
                * self.joint_from_ur_link[i].inverse();
            previous_end = segment + 1;
        }
        out
    }

    /// Index into [`Chain::segments`] of the segment whose child is `tool0`.
    pub fn tool0_segment(&self) -> usize {
        self.tool0_segment
    }
}

/// The kinematics file of `model` under `correction`, in ur_description's
/// frames: those of the URDF's chain ([`UrFrames::of`]; for a model read
/// from a kinematics file, the frames it was read in, so that it is written
/// back as read). The error says why the chain is not a UR arm
/// ur_description can build.
pub fn ur_kinematics(
    model: &RobotModel,
    correction: &KinematicCorrection,
) -> std::result::Result<UrKinematics, Problem> {
    let frames = match &model.ur_kinematics {
        Some(source) => source.frames.clone(),
        None => UrFrames::of(&model.chain)?,
    };
    Ok(frames.kinematics_of(&model.chain.corrected(correction)))
}

/// `model` with its six UR joints' origins from the kinematics file at
/// `path` (a UR's own calibration, or ur_description's generic one): links,
/// limits and inertias stay the URDF's. An error names the file and why.
pub fn with_kinematics_file(mut model: RobotModel, path: &Path) -> Result<RobotModel> {
    let kinematics = UrKinematics::from_file(path)?;
    let frames = UrFrames::of(&model.chain).map_err(|why| {
        Error::invalid(
            path,
            "",
            format!(
                "cannot be applied to {}: robot '{}' {why}",
                model.urdf_path.display(),
                model.name
            ),
        )
    })?;
    model.chain = frames.apply(&model.chain, &kinematics);
    model.ur_kinematics = Some(UrSource {
        path: path.to_path_buf(),
        frames,
    });
    Ok(model)
}

impl UrKinematics {
    /// The file's text: a comment naming the robot, `kinematics:` with the
    /// six entries (`x y z roll pitch yaw`, shortest round-trip decimals),
    /// then `hash:` (given, or basecal's FNV-1a of the entries).
    pub fn to_yaml(&self, robot: &str, comment: &str) -> String {
        let mut body = String::new();
        let _ = writeln!(body, "kinematics:");
        for ((_, entry), origin) in UR_JOINTS.iter().zip(&self.origins) {
            let p = origin.translation.vector;
            let rpy = rpy_from_rotation(&origin.rotation);
            let _ = writeln!(body, "  {entry}:");
            for (key, value) in ENTRY_KEYS.iter().zip([p.x, p.y, p.z, rpy[0], rpy[1], rpy[2]]) {
                // +0.0 turns -0 into 0.
                let _ = writeln!(body, "    {key}: {}", value + 0.0);
            }
        }
        let hash = match &self.hash {
            Some(hash) => hash.clone(),
            None => {
                let fnv = body.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
                    (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
                });
                format!("basecal_{fnv:016x}")
            }
        };
        let mut out = String::new();
        for line in comment.lines() {
            let _ = writeln!(out, "# {}", text_escape(line));
        }
        let _ = writeln!(out, "# robot: {}", text_escape(robot));
        out.push_str(&body);
        let plain = !hash.is_empty() && hash.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        let hash = if plain { hash } else { crate::names::yaml_string(&hash) };
        let _ = writeln!(out, "  hash: {hash}");
        out
    }

    /// Reads a kinematics file's text. The error names the key and the
    /// problem, e.g. `kinematics.wrist_2.roll: 'x' is not a number`.
    pub fn from_yaml(text: &str) -> std::result::Result<UrKinematics, Problem> {
        let openers = text
            .lines()
            .map(|line| line.split(" #").next().unwrap_or(""))
            .filter(|line| !line.trim_start().starts_with('#'))
            .flat_map(str::chars)
            .filter(|c| *c == '[' || *c == '{')
            .count();
        if openers > MAX_FLOW_OPENERS {
            return Err(problem!(
                "more than {MAX_FLOW_OPENERS} '[' or '{{': not a UR kinematics file"
            ));
        }
        let documents = yaml_rust2::YamlLoader::load_from_str(text).map_err(|e| {
            let marker = e.marker();
            format!(
                "line {} column {}: not readable YAML: {}",
                marker.line(),
                marker.col() + 1,
                e.info()
            )
        })?;
        let document = match documents.as_slice() {
            [one] => one,
            [] => return Err("is empty: a UR kinematics file has a 'kinematics:' mapping".into()),
            _ => return Err("holds several YAML documents; a UR kinematics file has one".into()),
        };
        let top = mapping(document, "the top level")?;
        let kinematics = top
            .get(&Yaml::String("kinematics".to_string()))
            .ok_or_else(|| "kinematics: missing (a UR kinematics file has a 'kinematics:' mapping)".to_string())?;
        let kinematics = mapping(kinematics, "kinematics")?;
        for key in kinematics.keys() {
            let name = key_name(key, "kinematics")?;
            if name != "hash" && !UR_JOINTS.iter().any(|(_, entry)| *entry == name) {
                return Err(problem!(
                    "kinematics.{}: unknown entry (expected {}, hash)",
                    text_escape(&name),
                    UR_JOINTS.map(|(_, entry)| entry).join(", ")
                ));
            }
        }
        let mut origins = [Pose::identity(); 6];
        for (origin, (_, entry)) in origins.iter_mut().zip(UR_JOINTS) {
            let field = format!("kinematics.{entry}");
            let value = kinematics
                .get(&Yaml::String(entry.to_string()))
                .ok_or_else(|| format!("{field}: missing"))?;
            let values = mapping(value, &field)?;
            for key in values.keys() {
                let name = key_name(key, &field)?;
                if !ENTRY_KEYS.contains(&name.as_str()) {
                    return Err(problem!(
                        "{field}.{}: unknown key (expected {})",
                        text_escape(&name),
                        ENTRY_KEYS.join(", ")
                    ));
                }
            }
            let mut numbers = [0.0; 6];
            for (slot, key) in numbers.iter_mut().zip(ENTRY_KEYS) {
                let field = format!("{field}.{key}");
                let value = values
                    .get(&Yaml::String(key.to_string()))
                    .ok_or_else(|| format!("{field}: missing"))?;
                let number = match value {
                    Yaml::Real(_) => value.as_f64(),
                    Yaml::Integer(i) => Some(*i as f64),
                    _ => None,
                }
                .ok_or_else(|| format!("{field}: {} is not a number", shown(value)))?;
                let (limit, unit) = if ["x", "y", "z"].contains(&key) {
                    (MAX_OFFSET_M, "m")
                } else {
                    (MAX_ANGLE_RAD, "rad")
                };
                if !number.is_finite() || number.abs() > limit {
                    return Err(problem!(
                        "{field}: {} is outside [-{limit}, {limit}] {unit}",
                        crate::error::show_number(number)
                    ));
                }
                *slot = number;
            }
            *origin = pose_from_xyz_rpy(
                [numbers[0], numbers[1], numbers[2]],
                [numbers[3], numbers[4], numbers[5]],
            );
        }
        let hash = match kinematics.get(&Yaml::String("hash".to_string())) {
            None => None,
            Some(Yaml::String(text)) => Some(text.clone()),
            Some(Yaml::Integer(i)) => Some(i.to_string()),
            Some(other) => return Err(problem!("kinematics.hash: {} is not a text", shown(other))),
        };
        Ok(UrKinematics { origins, hash })
    }

    /// Reads a kinematics file (a regular file of at most 64 KiB:
    /// [`crate::files::Input::UrKinematics`]).
    pub fn from_file(path: &Path) -> Result<UrKinematics> {
        let text = crate::files::read_text(path, crate::files::Input::UrKinematics)?;
        UrKinematics::from_yaml(&text).map_err(|problem| problem.at(path, ""))
    }
}

/// A YAML value that must be a mapping.
fn mapping<'a>(value: &'a Yaml, field: &str) -> std::result::Result<&'a yaml_rust2::yaml::Hash, String> {
    match value {
        Yaml::Hash(hash) => Ok(hash),
        other => Err(format!("{field}: {} is not a mapping", shown(other))),
    }
}

/// A mapping key that must be a text.
fn key_name(key: &Yaml, field: &str) -> std::result::Result<String, String> {
    match key {
        Yaml::String(text) => Ok(text.clone()),
        other => Err(format!("{field}: key {} is not a name", shown(other))),
    }
}

/// A YAML value as a short quoted text for a message.
fn shown(value: &Yaml) -> String {
    let text = match value {
        Yaml::Real(text) | Yaml::String(text) => text.clone(),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Null => "null".to_string(),
        Yaml::Array(_) => "a list".to_string(),
        Yaml::Hash(_) => "a mapping".to_string(),
        Yaml::Alias(_) => "an alias".to_string(),
        Yaml::BadValue => "a bad value".to_string(),
    };
    let short: String = text.chars().take(40).collect();
    format!("'{}'", text_escape(&short))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::urdf::load_chain;

    fn ur5e() -> Chain {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/ur5e/robot.urdf");
        load_chain(&path, "needle_tip").unwrap().chain
    }

    #[test]
    fn the_dh_urdf_frames_are_shifted_by_d1_d4_d5_d6() {
        let frames = UrFrames::of(&ur5e()).unwrap();
        let shifts: Vec<f64> = frames.joint_from_ur_link.iter().map(|p| p.translation.z).collect();
        for (got, want) in shifts.iter().zip([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996]) {
            assert!((got - want).abs() < 1e-12, "{shifts:?}");
        }
        assert_eq!(frames.first_segment, 0);
    }

    #[test]
    fn perpendicular_foot_of_skew_axes() {
        // z axis through 0 and an x-directed axis through (0, 1, 2): foot at z = 2.
        let foot = perpendicular_foot(
            &Vector3::zeros(),
            &Vector3::z(),
            &Vector3::new(0.0, 1.0, 2.0),
            &Vector3::x(),
        );
        assert!((foot.unwrap() - 2.0).abs() < 1e-15);
        assert_eq!(
            perpendicular_foot(&Vector3::zeros(), &Vector3::z(), &Vector3::x(), &Vector3::z()),
            None
        );
    }

    #[test]
    fn entries_and_apply_are_inverse() {
        let chain = ur5e();
        let frames = UrFrames::of(&chain).unwrap();
        let mut correction = KinematicCorrection::zeros(6);
        correction.zero = vec![1e-3, -2e-3, 5e-4, 0.0, 1e-3, -1e-3];
        correction.origin_m[2] = Vector3::new(1e-3, -2e-3, 3e-4);
        let corrected = chain.corrected(&correction);
        let kinematics = frames.kinematics_of(&corrected);
        let back = frames.apply(&chain, &kinematics);
        let q = [0.3, -1.1, 0.7, 0.2, -0.5, 1.9];
        let a = back.forward(&q).unwrap();
        let b = corrected.forward(&q).unwrap();
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
        assert!(a.rotation.angle_to(&b.rotation) < 1e-12);
        let text = kinematics.to_yaml("ur5e", "test");
        let read = UrKinematics::from_yaml(&text).unwrap();
        for (x, y) in read.origins.iter().zip(&kinematics.origins) {
            assert!((x.translation.vector - y.translation.vector).norm() < 1e-15);
            assert!(x.rotation.angle_to(&y.rotation) < 1e-15);
        }
    }

    #[test]
    fn bad_files_name_the_key() {
        let good = UrKinematics {
            origins: [Pose::identity(); 6],
            hash: None,
        }
        .to_yaml("r", "c");
        let cases = [
            (
                good.replace("    roll: 0\n", "    roll: x\n"),
                "kinematics.shoulder.roll: 'x' is not a number",
            ),
            (
                good.replacen("    z: 0\n", "    z: 1e300\n", 1),
                "kinematics.shoulder.z: 1e300 is outside",
            ),
            (good.replacen("    yaw: 0\n", "", 1), "kinematics.shoulder.yaw: missing"),
            (
                good.replace("  wrist_3:", "  wrist_4:"),
                "kinematics.wrist_4: unknown entry",
            ),
            ("[[[[".repeat(20), "more than 64"),
            ("kinematics: 3".to_string(), "kinematics: '3' is not a mapping"),
            (String::new(), "is empty"),
            ("a: [".to_string(), "not readable YAML"),
        ];
        for (text, want) in cases {
            let got = UrKinematics::from_yaml(&text).unwrap_err();
            assert!(got.message.contains(want), "{got} <> {want}");
        }
    }
}
