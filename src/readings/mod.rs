//! The readings file `basecal/readings@1` (docs/formats.md): read, validate, write.
//!
//! [`ReadingsFile`] mirrors the JSON one to one (strict: unknown fields are
//! errors, except inside `meta`). [`Readings`] is the validated form the
//! solvers use: robots loaded from their URDF, contacts typed, sigmas filled
//! with their defaults, truths keyed by robot.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub mod build;
mod validate;

use crate::error::{Error, Result};
use crate::pose::{Pose, PoseRecord};
use crate::robot::urdf::RobotModel;
use crate::robot::{JointKind, KinematicCorrection};
pub use crate::stand::CupName;
use crate::stand::{CupReading, StandGeometry, StandSigma};

/// The `format` value of a readings file.
pub const READINGS_FORMAT: &str = "basecal/readings@1";

/// Largest plausible magnitude of a position (tip, slide, rod length), m.
/// Larger values are taken for a unit mistake (millimetres).
pub const MAX_PLAUSIBLE_DISTANCE_M: f64 = 100.0;

/// Largest rod angle a reading may give, rad: two full turns, as for every
/// other angle in a readings file (a scene plans at most one,
/// [`crate::scene::MAX_ROD_ANGLE_RAD`], so a noisy reading of it fits).
pub const MAX_ROD_ANGLE_READING_RAD: f64 = 2.0 * std::f64::consts::TAU;

/// Smallest 1σ a readings file may state, m or rad: a smaller one squares
/// below what the solvers can weigh (1 nm, 1 nrad).
pub const MIN_SIGMA: f64 = 1e-9;
/// Largest 1σ a readings file may state, m or rad (a scene's sensor models too).
pub use crate::scene::MAX_SIGMA;
/// Most robots a readings file may name.
pub const MAX_ROBOTS: usize = 16;
/// Most contacts a readings file may hold.
pub const MAX_CONTACTS: usize = 100_000;

/// A readings file as written on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReadingsFile {
    /// Always [`READINGS_FORMAT`].
    pub format: String,
    /// The robot whose base frame the answers are expressed in.
    pub reference: String,
    /// Robot name → its nominal kinematic model.
    pub robots: BTreeMap<String, RobotEntry>,
    /// The built stand's offsets; all optional, default 0.
    #[serde(default)]
    pub stand: StandGeometry,
    /// 1σ standard deviations weighting the `ml` solver; defaults in [`Sigma::default`].
    #[serde(default)]
    pub sigma: SigmaEntry,
    /// One entry per touch.
    pub contacts: Vec<ContactEntry>,
    /// Optional truths: poses keyed `<reference>_from_<robot>`, and the
    /// as-built robots' kinematic errors under `kinematics`.
    #[serde(default, skip_serializing_if = "TruthEntry::is_empty")]
    pub truth: TruthEntry,
    /// Free-form metadata.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub meta: Option<serde_json::Value>,
    /// The units the contacts' readings are typed in (default: rad and m),
    /// for values copied off a pendant; the sigmas and the truth stay SI.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub units: Option<UnitsEntry>,
}

/// `units`: what the contacts' joint, stand and tip values are in.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsEntry {
    /// Revolute joints and `rod_angle_rad`: `"rad"` (default) or `"deg"`.
    #[serde(default)]
    pub angle: AngleUnit,
    /// Prismatic joints, `slide_m`, `rod_length_m` and `tip_m`: `"m"` (default) or `"mm"`.
    #[serde(default)]
    pub length: LengthUnit,
}

/// An angle unit of [`UnitsEntry`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AngleUnit {
    /// Radians.
    #[default]
    Rad,
    /// Degrees.
    Deg,
}

/// A length unit of [`UnitsEntry`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    /// Metres.
    #[default]
    M,
    /// Millimetres.
    Mm,
}

impl UnitsEntry {
    /// Radians per unit of the stated angle.
    fn rad_per_unit(&self) -> f64 {
        match self.angle {
            AngleUnit::Rad => 1.0,
            AngleUnit::Deg => std::f64::consts::PI / 180.0,
        }
    }

    /// Metres per unit of the stated length.
    fn m_per_unit(&self) -> f64 {
        match self.length {
            LengthUnit::M => 1.0,
            LengthUnit::Mm => 1e-3,
        }
    }
}

/// The `truth` object of a readings file: the true `reference_from_robot`
/// poses keyed `<reference>_from_<robot>`, and, under `kinematics`, each
/// as-built robot's errors against its URDF (what `--calibrate` estimates).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TruthEntry {
    /// `<reference>_from_<robot>` → the true pose.
    pub poses: BTreeMap<String, PoseRecord>,
    /// Robot name → its true kinematic errors (`truth.kinematics`).
    pub kinematics: BTreeMap<String, KinematicsTruthEntry>,
}

/// `truth.kinematics.<robot>`: how the as-built robot differs from its URDF,
/// per moving joint in URDF order from the base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicsTruthEntry {
    /// Each joint's zero offset, added to its reading, rad (m for a prismatic joint).
    pub joint_zero_error_rad: Vec<f64>,
    /// Each joint's origin translation error, in its parent link's frame, m.
    pub joint_origin_error_m: Vec<[f64; 3]>,
}

/// Largest magnitude of a kinematic truth value, rad or m.
pub const MAX_KINEMATIC_ERROR: f64 = 0.1;

impl KinematicsTruthEntry {
    /// The entry of a correction of a chain with `dof` moving joints (missing values are 0).
    pub fn from_correction(correction: &KinematicCorrection, dof: usize) -> Self {
        KinematicsTruthEntry {
            joint_zero_error_rad: (0..dof)
                .map(|j| correction.zero.get(j).copied().unwrap_or(0.0))
                .collect(),
            joint_origin_error_m: (0..dof)
                .map(|j| correction.origin_m.get(j).map_or([0.0; 3], |o| [o.x, o.y, o.z]))
                .collect(),
        }
    }
}

impl TruthEntry {
    /// Whether there is no truth at all (the field is then not written).
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty() && self.kinematics.is_empty()
    }
}

impl FromIterator<(String, PoseRecord)> for TruthEntry {
    fn from_iter<I: IntoIterator<Item = (String, PoseRecord)>>(iter: I) -> Self {
        TruthEntry {
            poses: iter.into_iter().collect(),
            kinematics: BTreeMap::new(),
        }
    }
}

impl<const N: usize> From<[(String, PoseRecord); N]> for TruthEntry {
    fn from(poses: [(String, PoseRecord); N]) -> Self {
        poses.into_iter().collect()
    }
}

/// `truth["<reference>_from_<robot>"]`: a pose, as for the map it wraps (panics when absent).
impl std::ops::Index<&str> for TruthEntry {
    type Output = PoseRecord;

    fn index(&self, key: &str) -> &PoseRecord {
        &self.poses[key]
    }
}

/// The key of `truth` that holds the kinematic errors.
const KINEMATICS_KEY: &str = "kinematics";

impl Serialize for TruthEntry {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap as _;
        let extra = usize::from(!self.kinematics.is_empty());
        let mut map = serializer.serialize_map(Some(self.poses.len() + extra))?;
        for (key, pose) in &self.poses {
            map.serialize_entry(key, pose)?;
        }
        if !self.kinematics.is_empty() {
            map.serialize_entry(KINEMATICS_KEY, &self.kinematics)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for TruthEntry {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct TruthVisitor;
        impl<'de> serde::de::Visitor<'de> for TruthVisitor {
            type Value = TruthEntry;

            fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
                formatter.write_str("an object of `<reference>_from_<robot>` poses and an optional `kinematics`")
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> std::result::Result<Self::Value, A::Error> {
                let mut truth = TruthEntry::default();
                while let Some(key) = map.next_key::<String>()? {
                    if key == KINEMATICS_KEY {
                        truth.kinematics = map.next_value()?;
                    } else {
                        let pose = map.next_value()?;
                        truth.poses.insert(key, pose);
                    }
                }
                Ok(truth)
            }
        }
        deserializer.deserialize_map(TruthVisitor)
    }
}

/// A robot's nominal model in a readings file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotEntry {
    /// URDF path, relative to the readings file's folder or absolute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<String>,
    /// The link whose origin is the needle tip centre.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_link: Option<String>,
    /// A UR kinematics file (`default_kinematics.yaml` layout, e.g. the
    /// robot's own calibration) whose joint origins replace the URDF's;
    /// relative to the readings file's folder or absolute. Needs `urdf`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ur_kinematics: Option<String>,
}

impl RobotEntry {
    /// A robot with its URDF path, as it is to be written, and its tip link.
    pub fn with_urdf(urdf: impl Into<String>, tip_link: impl Into<String>) -> RobotEntry {
        RobotEntry {
            urdf: Some(urdf.into()),
            tip_link: Some(tip_link.into()),
            ur_kinematics: None,
        }
    }
}

/// The optional `sigma` object; missing values take the defaults of [`Sigma`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SigmaEntry {
    /// Revolute joint reading, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_rad: Option<f64>,
    /// Prismatic joint reading, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_m: Option<f64>,
    /// Tip position read directly from a controller, per axis, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_m: Option<f64>,
    /// Laser range finder, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slide_m: Option<f64>,
    /// Angle sensor, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rod_angle_rad: Option<f64>,
    /// Displacement sensor, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rod_length_m: Option<f64>,
    /// Seating repeatability of the needle in a cup, per axis, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seat_m: Option<f64>,
    /// A basecal extension: joint noise proportional to the reading (the
    /// paper's Eq. 12), 1σ per unit of the joint value; default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_relative: Option<f64>,
}

/// One touch as written in a readings file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactEntry {
    /// The robot that touched.
    pub robot: String,
    /// The cup it touched.
    pub cup: CupName,
    /// Table position along the rail, m.
    pub slide_m: f64,
    /// Rod angle, rad (rod cup only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rod_angle_rad: Option<f64>,
    /// Rod length, m (rod cup only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rod_length_m: Option<f64>,
    /// Joint readings from base to tip, rad or m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<Vec<f64>>,
    /// Needle tip in the robot's base frame, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_m: Option<[f64; 3]>,
    /// Free-form metadata (the twin writes truth and seating error here).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub meta: Option<serde_json::Value>,
}

impl ContactEntry {
    /// The entry of a contact with its stand readings and one measurement
    /// (`joints` or `tip_m`; the other `None`).
    pub fn from_reading(robot: &str, reading: &CupReading, joints: Option<Vec<f64>>, tip_m: Option<[f64; 3]>) -> Self {
        let (cup, slide_m, rod_angle_rad, rod_length_m) = match *reading {
            CupReading::Slide { slide_m } => (CupName::Slide, slide_m, None, None),
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => (CupName::Rod, slide_m, Some(rod_angle_rad), Some(rod_length_m)),
        };
        ContactEntry {
            robot: robot.to_string(),
            cup,
            slide_m,
            rod_angle_rad,
            rod_length_m,
            joints,
            tip_m,
            meta: None,
        }
    }
}

/// The 1σ values used by the `ml` solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sigma {
    /// Revolute joint reading, rad (default 1e-5).
    pub joint_rad: f64,
    /// Prismatic joint reading, m (default 1e-6).
    pub joint_m: f64,
    /// Tip position read from a controller, per axis, m (default 5e-5).
    pub tip_m: f64,
    /// The stand's sensors (defaults: slide 5e-5 m, angle 2e-5 rad, length 1e-5 m).
    pub stand: StandSigma,
    /// Seating repeatability, per axis, m (default 2e-5).
    pub seat_m: f64,
    /// Joint noise proportional to the reading, 1σ per unit of the joint
    /// value (default 0): joint `j` has `σ² = joint(kind)² + (joint_relative·q_j)²`.
    pub joint_relative: f64,
}

impl Default for Sigma {
    fn default() -> Self {
        Sigma {
            joint_rad: 1e-5,
            joint_m: 1e-6,
            tip_m: 5e-5,
            stand: StandSigma {
                slide_m: 5e-5,
                rod_angle_rad: 2e-5,
                rod_length_m: 1e-5,
            },
            seat_m: 2e-5,
            joint_relative: 0.0,
        }
    }
}

impl Sigma {
    /// The 1σ of one joint reading of the given kind (without the relative term).
    pub fn joint(&self, kind: JointKind) -> f64 {
        match kind {
            JointKind::Revolute => self.joint_rad,
            JointKind::Prismatic => self.joint_m,
        }
    }

    /// The 1σ of the joint reading `value` of the given kind, relative term included.
    pub fn joint_at(&self, kind: JointKind, value: f64) -> f64 {
        self.joint(kind).hypot(self.joint_relative * value)
    }

    /// The entry that writes these values.
    pub fn to_entry(&self) -> SigmaEntry {
        SigmaEntry {
            joint_rad: Some(self.joint_rad),
            joint_m: Some(self.joint_m),
            tip_m: Some(self.tip_m),
            slide_m: Some(self.stand.slide_m),
            rod_angle_rad: Some(self.stand.rod_angle_rad),
            rod_length_m: Some(self.stand.rod_length_m),
            seat_m: Some(self.seat_m),
            joint_relative: (self.joint_relative > 0.0).then_some(self.joint_relative),
        }
    }
}

/// What a contact measured of the needle tip.
#[derive(Debug, Clone, PartialEq)]
pub enum Measurement {
    /// Joint readings, in chain order; the tip follows from forward kinematics.
    Joints(Vec<f64>),
    /// The tip position in the robot's base frame, m.
    Tip([f64; 3]),
}

/// A validated contact.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// The robot that touched.
    pub robot: String,
    /// The cup and the stand readings.
    pub reading: CupReading,
    /// The robot's measurement.
    pub measurement: Measurement,
}

/// A validated readings file.
#[derive(Debug, Clone)]
pub struct Readings {
    /// Where it was read from (for messages).
    pub path: PathBuf,
    /// The reference robot.
    pub reference: String,
    /// Robot name → its model (`None` when all its contacts give `tip_m`).
    pub robots: BTreeMap<String, Option<RobotModel>>,
    /// The stand's offsets.
    pub stand: StandGeometry,
    /// The 1σ values.
    pub sigma: Sigma,
    /// The contacts, in file order (indices match `contacts[i]` in the file).
    pub contacts: Vec<Contact>,
    /// Robot name → the true `reference_from_robot`, where the file gives it.
    pub truth: BTreeMap<String, Pose>,
    /// Robot name → its true kinematic errors (`truth.kinematics`), where the file gives them.
    pub kinematics_truth: BTreeMap<String, KinematicCorrection>,
}

impl Readings {
    /// Reads and validates a readings file.
    pub fn load(path: &Path) -> Result<Readings> {
        let text = crate::files::read_text(path, crate::files::Input::Readings)?;
        let file = parse_readings(&text, path)?;
        let folder = path.parent().unwrap_or(Path::new("."));
        Readings::from_file(&file, path, folder)
    }

    /// Validates a parsed readings file; URDF paths resolve against `folder`.
    pub fn from_file(file: &ReadingsFile, path: &Path, folder: &Path) -> Result<Readings> {
        validate::Validator { path }.validate(file, folder)
    }

    /// Indices of the contacts of one robot.
    pub fn contacts_of<'a>(&'a self, robot: &'a str) -> impl Iterator<Item = (usize, &'a Contact)> + 'a {
        self.contacts.iter().enumerate().filter(move |(_, c)| c.robot == robot)
    }

    /// The robots other than the reference, in name order.
    pub fn other_robots(&self) -> impl Iterator<Item = &str> {
        self.robots
            .keys()
            .map(String::as_str)
            .filter(move |name| *name != self.reference)
    }
}

/// Parses the JSON of a readings file, with errors naming the field path and line.
pub fn parse_readings(text: &str, path: &Path) -> Result<ReadingsFile> {
    parse_json(text, path)
}

/// Parses JSON into `T` with errors naming file, field path, line and column.
/// Strict: a key repeated in one object is an error naming the key and line
/// (serde would silently keep the last value).
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    {
        let mut deserializer = serde_json::Deserializer::from_str(text);
        let checked: std::result::Result<NoDuplicateKeys, _> = serde_path_to_error::deserialize(&mut deserializer);
        if let Err(e) = checked {
            let field = e.path().to_string();
            let inner = e.into_inner();
            // Syntax errors are reported by the typed pass below, with its field path.
            if inner.is_data() {
                let field = crate::names::text_escape(&field);
                let message = crate::names::text_escape(&strip_position(&inner.to_string()));
                let message = if field.is_empty() || field == "." {
                    message
                } else {
                    format!("{field}: {message}")
                };
                return Err(Error::Json {
                    path: path.to_path_buf(),
                    line: inner.line(),
                    column: inner.column(),
                    message,
                });
            }
        }
    }
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let parsed: std::result::Result<T, _> = serde_path_to_error::deserialize(&mut deserializer);
    let value = parsed.map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let message = crate::names::text_escape(&strip_position(&inner.to_string()));
        let field = crate::names::text_escape(&field);
        let message = if field.is_empty() || field == "." {
            message
        } else {
            format!("{field}: {message}")
        };
        Error::Json {
            path: path.to_path_buf(),
            line: inner.line(),
            column: inner.column(),
            message,
        }
    })?;
    deserializer.end().map_err(|e| Error::Json {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: crate::names::text_escape(&strip_position(&e.to_string())),
    })?;
    Ok(value)
}

/// Any JSON value, refused when an object repeats a key.
struct NoDuplicateKeys;

impl<'de> Deserialize<'de> for NoDuplicateKeys {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        deserializer.deserialize_any(NoDuplicateKeysVisitor)
    }
}

struct NoDuplicateKeysVisitor;

impl<'de> serde::de::Visitor<'de> for NoDuplicateKeysVisitor {
    type Value = NoDuplicateKeys;

    fn expecting(&self, formatter: &mut std::fmt::Formatter) -> std::fmt::Result {
        formatter.write_str("a JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> std::result::Result<Self::Value, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_i64<E>(self, _: i64) -> std::result::Result<Self::Value, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_u64<E>(self, _: u64) -> std::result::Result<Self::Value, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_f64<E>(self, _: f64) -> std::result::Result<Self::Value, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_str<E>(self, _: &str) -> std::result::Result<Self::Value, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_unit<E>(self) -> std::result::Result<Self::Value, E> {
        Ok(NoDuplicateKeys)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Self::Value, A::Error> {
        while seq.next_element::<NoDuplicateKeys>()?.is_some() {}
        Ok(NoDuplicateKeys)
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> std::result::Result<Self::Value, A::Error> {
        let mut seen = std::collections::BTreeSet::new();
        while let Some(key) = map.next_key::<String>()? {
            if !seen.insert(key.clone()) {
                return Err(serde::de::Error::custom(format!(
                    "duplicate key '{key}' (a key may appear once per object)"
                )));
            }
            map.next_value::<NoDuplicateKeys>()?;
        }
        Ok(NoDuplicateKeys)
    }
}

/// serde_json appends " at line L column C"; we print the position ourselves.
fn strip_position(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(index) => message[..index].to_string(),
        None => message.to_string(),
    }
}

/// Writes a readings file as pretty JSON; refuses to overwrite unless `overwrite`.
pub fn write_readings(file: &ReadingsFile, path: &Path, overwrite: bool) -> Result<()> {
    let text = serde_json::to_string_pretty(file).map_err(|e| Error::invalid(path, "", e.to_string()))?;
    write_new_file(path, &(text + "\n"), overwrite)
}

/// [`write_readings`] with every URDF path rewritten relative to the
/// file's folder (a readings file written next to its robots stays valid
/// when the folder moves); absolute paths go in, as the twin assembles them.
pub fn write_readings_relative(file: &ReadingsFile, path: &Path, overwrite: bool) -> Result<()> {
    let mut file = file.clone();
    let folder = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let folder = folder.canonicalize().map_err(|error| Error::Io {
        path: folder.to_path_buf(),
        error,
    })?;
    for entry in file.robots.values_mut() {
        if let Some(urdf) = &entry.urdf {
            entry.urdf = Some(relative_path(&folder, Path::new(urdf)).display().to_string());
        }
        if let Some(file) = &entry.ur_kinematics {
            entry.ur_kinematics = Some(relative_path(&folder, Path::new(file)).display().to_string());
        }
    }
    write_readings(&file, path, overwrite)
}

/// `target` relative to the folder `from` (both absolute).
fn relative_path(from: &Path, target: &Path) -> PathBuf {
    let from: Vec<_> = from.components().collect();
    let to: Vec<_> = target.components().collect();
    let common = from.iter().zip(&to).take_while(|(a, b)| a == b).count();
    let mut relative = PathBuf::new();
    for _ in common..from.len() {
        relative.push("..");
    }
    for component in &to[common..] {
        relative.push(component);
    }
    relative
}

/// Writes `text` to `path` atomically ([`crate::files::write_atomic`]); an
/// existing file is an error unless `overwrite`.
pub fn write_new_file(path: &Path, text: &str, overwrite: bool) -> Result<()> {
    crate::files::write_atomic(path, text.as_bytes(), overwrite)
}
