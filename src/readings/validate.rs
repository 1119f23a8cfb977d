//! The checks of a parsed readings file ([`Readings::from_file`](super::Readings::from_file)):
//! each field against its format, its plausible range and the robots'
//! models, failing with one error naming the file and the field.

use std::collections::BTreeMap;
use std::path::Path;

use super::{
    AngleUnit, Contact, ContactEntry, CupName, KinematicsTruthEntry, LengthUnit, MAX_CONTACTS, MAX_KINEMATIC_ERROR,
    MAX_PLAUSIBLE_DISTANCE_M, MAX_ROBOTS, MAX_ROD_ANGLE_READING_RAD, MAX_SIGMA, MIN_SIGMA, Measurement,
    READINGS_FORMAT, Readings, ReadingsFile, RobotEntry, Sigma, SigmaEntry, UnitsEntry,
};
use crate::error::{Error, Result};
use crate::pose::Pose;
use crate::robot::urdf::{RobotModel, load_chain};
use crate::robot::{ChainJoint, JointKind, KinematicCorrection};
use crate::stand::{CupReading, StandGeometry, StandSigma};

/// The robots' models by name (`None`: a robot without a URDF).
type RobotModels = BTreeMap<String, Option<RobotModel>>;

/// The checks of one readings file, naming `path` in their errors.
pub(super) struct Validator<'a> {
    pub(super) path: &'a Path,
}

/// One contact's field names and the file's units, for its checks.
#[derive(Debug, Clone, Copy)]
struct ContactUnits {
    index: usize,
    units: UnitsEntry,
    /// Radians per unit of the file's angles.
    rad: f64,
    /// Metres per unit of the file's lengths.
    metre: f64,
}

impl ContactUnits {
    fn new(index: usize, units: UnitsEntry) -> ContactUnits {
        ContactUnits {
            index,
            units,
            rad: units.rad_per_unit(),
            metre: units.m_per_unit(),
        }
    }

    /// The contact's `field`, as an error names it.
    fn at(&self, field: &str) -> String {
        format!("contacts[{}].{field}", self.index)
    }

    /// Which unit a value was converted from, if not SI (the hints that a
    /// value looks like degrees or millimetres are for SI files).
    fn stated(&self, unit: &str) -> &'static str {
        match unit {
            "rad" if self.units.angle == AngleUnit::Deg => " (converted from the file's degrees)",
            "m" if self.units.length == LengthUnit::Mm => " (converted from the file's millimetres)",
            _ => "",
        }
    }
}

impl Validator<'_> {
    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::invalid(self.path, field, message)
    }

    fn finite(&self, field: &str, value: f64) -> Result<()> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(self.err(field, format!("{value} is not a finite number")))
        }
    }

    fn distance(&self, field: &str, value: f64) -> Result<()> {
        self.finite(field, value)?;
        if value.abs() > MAX_PLAUSIBLE_DISTANCE_M {
            return Err(self.err(
                field,
                format!(
                    "{} m is beyond {MAX_PLAUSIBLE_DISTANCE_M} m: is it in millimetres? values are in metres",
                    crate::error::show_number(value)
                ),
            ));
        }
        Ok(())
    }

    pub(super) fn validate(&self, file: &ReadingsFile, folder: &Path) -> Result<Readings> {
        let robot_names = || file.robots.keys().cloned().collect::<Vec<_>>().join(", ");
        self.header(file, &robot_names)?;
        let sigma = self.sigma(&file.sigma)?;
        self.stand(&file.stand)?;
        let robots = self.robot_models(file, folder)?;
        let contacts = self.contacts(file, &robots, &robot_names)?;
        let truth = self.truth_poses(file, &robot_names)?;
        let mut kinematics_truth = BTreeMap::new();
        for (robot, entry) in &file.truth.kinematics {
            kinematics_truth.insert(
                robot.clone(),
                self.kinematics_truth(robot, entry, &robots, &robot_names)?,
            );
        }

        Ok(Readings {
            path: self.path.to_path_buf(),
            reference: file.reference.clone(),
            robots,
            stand: file.stand,
            sigma,
            contacts,
            truth,
            kinematics_truth,
        })
    }

    /// `format`, `reference`, the robots' names and count, the contacts' count.
    fn header(&self, file: &ReadingsFile, robot_names: &dyn Fn() -> String) -> Result<()> {
        if file.format != READINGS_FORMAT {
            return Err(self.err(
                "format",
                format!("expected \"{READINGS_FORMAT}\", got \"{}\"", file.format),
            ));
        }
        if !file.robots.contains_key(&file.reference) {
            return Err(self.err(
                "reference",
                format!("'{}' is not one of the robots ({})", file.reference, robot_names()),
            ));
        }
        if file.robots.len() < 2 {
            return Err(self.err("robots", "at least two robots are needed (the reference and one more)"));
        }
        for name in file.robots.keys() {
            crate::names::check_frame_name(name).map_err(|e| self.err("robots", e))?;
        }
        if file.robots.len() > MAX_ROBOTS {
            return Err(self.err("robots", format!("{} robots; at most {MAX_ROBOTS}", file.robots.len())));
        }
        if file.contacts.len() > MAX_CONTACTS {
            return Err(self.err(
                "contacts",
                format!("{} contacts; at most {MAX_CONTACTS}", file.contacts.len()),
            ));
        }
        Ok(())
    }

    /// Each robot's model, loaded from its `urdf` (and `ur_kinematics`)
    /// against `folder`.
    fn robot_models(&self, file: &ReadingsFile, folder: &Path) -> Result<RobotModels> {
        let mut robots = BTreeMap::new();
        for (name, entry) in &file.robots {
            let needs_model = file.contacts.iter().any(|c| &c.robot == name && c.joints.is_some());
            robots.insert(name.clone(), self.robot_model(name, entry, needs_model, folder)?);
        }
        Ok(robots)
    }

    /// `robots.<name>`'s model: both `urdf` and `tip_link` or neither (then
    /// none of its contacts may give joints, `needs_model`).
    fn robot_model(
        &self,
        name: &str,
        entry: &RobotEntry,
        needs_model: bool,
        folder: &Path,
    ) -> Result<Option<RobotModel>> {
        if entry.ur_kinematics.is_some() && entry.urdf.is_none() {
            return Err(self.err(
                format!("robots.{name}.ur_kinematics"),
                "needs urdf: the file replaces the joint origins of the robot's URDF",
            ));
        }
        match (&entry.urdf, &entry.tip_link) {
            (Some(urdf), Some(tip_link)) => {
                let urdf_path = folder.join(urdf);
                let model = load_chain(&urdf_path, tip_link)
                    .map_err(|e| self.err(format!("robots.{name}.urdf"), e.to_string()))?;
                let model = match &entry.ur_kinematics {
                    Some(file) => crate::robot::ur::with_kinematics_file(model, &folder.join(file))
                        .map_err(|e| self.err(format!("robots.{name}.ur_kinematics"), e.to_string()))?,
                    None => model,
                };
                crate::robot::urdf::note_inertia_problems(&model);
                Ok(Some(model))
            }
            (Some(_), None) => Err(self.err(format!("robots.{name}.tip_link"), "required when urdf is given")),
            (None, Some(_)) => Err(self.err(format!("robots.{name}.urdf"), "required when tip_link is given")),
            (None, None) if needs_model => Err(self.err(
                format!("robots.{name}"),
                "has contacts with joints but no urdf and tip_link to compute the tip",
            )),
            (None, None) => Ok(None),
        }
    }

    /// Every contact, then at least two per robot.
    fn contacts(
        &self,
        file: &ReadingsFile,
        robots: &RobotModels,
        robot_names: &dyn Fn() -> String,
    ) -> Result<Vec<Contact>> {
        let mut contacts = Vec::with_capacity(file.contacts.len());
        for (index, entry) in file.contacts.iter().enumerate() {
            contacts.push(self.contact(index, entry, robots, robot_names, file.units.unwrap_or_default())?);
        }
        for name in file.robots.keys() {
            let count = contacts.iter().filter(|c| &c.robot == name).count();
            if count < 2 {
                return Err(self.err(
                    "contacts",
                    format!("robot '{name}' has {count} contact(s); at least 2 are needed"),
                ));
            }
        }
        Ok(contacts)
    }

    /// `truth.<reference>_from_<robot>`: the true poses by robot.
    fn truth_poses(&self, file: &ReadingsFile, robot_names: &dyn Fn() -> String) -> Result<BTreeMap<String, Pose>> {
        let mut truth = BTreeMap::new();
        for (key, record) in &file.truth.poses {
            let field = format!("truth.{key}");
            let robot = key
                .strip_prefix(&format!("{}_from_", file.reference))
                .filter(|robot| *robot != file.reference && file.robots.contains_key(*robot))
                .ok_or_else(|| {
                    self.err(
                        &field,
                        format!(
                            "keys are '{}_from_<robot>' with <robot> one of ({})",
                            file.reference,
                            robot_names()
                        ),
                    )
                })?;
            for (i, value) in record.xyz_m.iter().enumerate() {
                self.distance(&format!("{field}.xyz_m[{i}]"), *value)?;
            }
            for (i, value) in record.rpy_rad.iter().enumerate() {
                self.finite(&format!("{field}.rpy_rad[{i}]"), *value)?;
                if value.abs() > 2.0 * std::f64::consts::TAU {
                    return Err(self.err(
                        format!("{field}.rpy_rad[{i}]"),
                        format!("{value} rad is more than two full turns: is it in degrees? values are in radians"),
                    ));
                }
            }
            truth.insert(robot.to_string(), record.to_pose());
        }
        Ok(truth)
    }

    /// `truth.kinematics.<robot>`: a robot with a URDF, one finite value of
    /// at most [`MAX_KINEMATIC_ERROR`] per moving joint.
    fn kinematics_truth(
        &self,
        robot: &str,
        entry: &KinematicsTruthEntry,
        robots: &RobotModels,
        robot_names: &dyn Fn() -> String,
    ) -> Result<KinematicCorrection> {
        let field = format!("truth.kinematics.{robot}");
        let chain = match robots.get(robot) {
            Some(Some(model)) => &model.chain,
            Some(None) => return Err(self.err(&field, format!("robot '{robot}' has no urdf to compare with"))),
            None => {
                return Err(self.err(&field, format!("unknown robot '{robot}' (robots: {})", robot_names())));
            }
        };
        let dof = chain.dof();
        let check_count = |name: &str, count: usize| {
            if count == dof {
                Ok(())
            } else {
                Err(self.err(
                    format!("{field}.{name}"),
                    format!("{count} values, but the chain of '{robot}' has {dof} moving joints"),
                ))
            }
        };
        check_count("joint_zero_error_rad", entry.joint_zero_error_rad.len())?;
        check_count("joint_origin_error_m", entry.joint_origin_error_m.len())?;
        let check_value = |name: String, value: f64| {
            self.finite(&name, value)?;
            if value.abs() > MAX_KINEMATIC_ERROR {
                return Err(self.err(
                    name,
                    format!(
                        "{} is beyond ±{MAX_KINEMATIC_ERROR} (rad or m): is it in degrees or millimetres?",
                        crate::error::show_number(value)
                    ),
                ));
            }
            Ok(())
        };
        for (i, value) in entry.joint_zero_error_rad.iter().enumerate() {
            check_value(format!("{field}.joint_zero_error_rad[{i}]"), *value)?;
        }
        for (i, origin) in entry.joint_origin_error_m.iter().enumerate() {
            for (axis, value) in origin.iter().enumerate() {
                check_value(format!("{field}.joint_origin_error_m[{i}][{axis}]"), *value)?;
            }
        }
        Ok(KinematicCorrection {
            zero: entry.joint_zero_error_rad.clone(),
            origin_m: entry
                .joint_origin_error_m
                .iter()
                .map(|o| nalgebra::Vector3::from(*o))
                .collect(),
        })
    }

    fn sigma(&self, entry: &SigmaEntry) -> Result<Sigma> {
        let defaults = Sigma::default();
        let pick = |name: &str, value: Option<f64>, default: f64| -> Result<f64> {
            let value = value.unwrap_or(default);
            if !(value.is_finite() && (MIN_SIGMA..=MAX_SIGMA).contains(&value)) {
                return Err(self.err(
                    format!("sigma.{name}"),
                    format!("{value} is not a plausible 1σ: give one in [{MIN_SIGMA}, {MAX_SIGMA}] (m or rad)"),
                ));
            }
            Ok(value)
        };
        Ok(Sigma {
            joint_rad: pick("joint_rad", entry.joint_rad, defaults.joint_rad)?,
            joint_m: pick("joint_m", entry.joint_m, defaults.joint_m)?,
            tip_m: pick("tip_m", entry.tip_m, defaults.tip_m)?,
            stand: StandSigma {
                slide_m: pick("slide_m", entry.slide_m, defaults.stand.slide_m)?,
                rod_angle_rad: pick("rod_angle_rad", entry.rod_angle_rad, defaults.stand.rod_angle_rad)?,
                rod_length_m: pick("rod_length_m", entry.rod_length_m, defaults.stand.rod_length_m)?,
            },
            seat_m: pick("seat_m", entry.seat_m, defaults.seat_m)?,
            joint_relative: match entry.joint_relative {
                None => 0.0,
                Some(value) if value.is_finite() && (0.0..=MAX_SIGMA).contains(&value) => value,
                Some(value) => {
                    return Err(self.err("sigma.joint_relative", format!("{value} must be in [0, {MAX_SIGMA}]")));
                }
            },
        })
    }

    fn stand(&self, stand: &StandGeometry) -> Result<()> {
        for i in 0..3 {
            self.distance(&format!("stand.slide_cup_m[{i}]"), stand.slide_cup_m[i])?;
            self.distance(&format!("stand.rod_pivot_m[{i}]"), stand.rod_pivot_m[i])?;
        }
        self.distance("stand.rod_cup_rise_m", stand.rod_cup_rise_m)
    }

    fn contact(
        &self,
        index: usize,
        entry: &ContactEntry,
        robots: &RobotModels,
        robot_names: &dyn Fn() -> String,
        units: UnitsEntry,
    ) -> Result<Contact> {
        let u = ContactUnits::new(index, units);
        let Some(model) = robots.get(&entry.robot) else {
            return Err(self.err(
                u.at("robot"),
                format!("unknown robot '{}' (robots: {})", entry.robot, robot_names()),
            ));
        };
        let slide_m = entry.slide_m * u.metre;
        self.distance(&u.at("slide_m"), slide_m)?;
        let reading = match entry.cup {
            CupName::Slide => {
                for (name, value) in [
                    ("rod_angle_rad", entry.rod_angle_rad),
                    ("rod_length_m", entry.rod_length_m),
                ] {
                    if value.is_some() {
                        return Err(self.err(
                            u.at(name),
                            "is only read for the rod cup; this contact is on the slide cup",
                        ));
                    }
                }
                CupReading::Slide { slide_m }
            }
            CupName::Rod => self.rod_reading(entry, slide_m, &u)?,
        };
        let measurement = match (&entry.joints, &entry.tip_m) {
            (Some(_), Some(_)) => {
                return Err(self.err(u.at("joints"), "give exactly one of joints and tip_m, not both"));
            }
            (None, None) => {
                return Err(self.err(u.at("joints"), "give exactly one of joints and tip_m"));
            }
            (None, Some(tip)) => {
                let tip = tip.map(|v| v * u.metre);
                for (i, value) in tip.iter().enumerate() {
                    self.distance(&u.at(&format!("tip_m[{i}]")), *value)?;
                }
                Measurement::Tip(tip)
            }
            (Some(joints), None) => {
                let Some(model) = model else {
                    return Err(self.err(u.at("joints"), format!("robot '{}' has no urdf", entry.robot)));
                };
                Measurement::Joints(self.joints(entry, joints, model, &u)?)
            }
        };
        Ok(Contact {
            robot: entry.robot.clone(),
            reading,
            measurement,
        })
    }

    /// A rod cup contact's reading: its `rod_angle_rad` (at most two turns)
    /// and its positive `rod_length_m`, in SI.
    fn rod_reading(&self, entry: &ContactEntry, slide_m: f64, u: &ContactUnits) -> Result<CupReading> {
        let rod_angle_rad = entry
            .rod_angle_rad
            .ok_or_else(|| self.err(u.at("rod_angle_rad"), "required for the rod cup"))?
            * u.rad;
        let rod_length_m = entry
            .rod_length_m
            .ok_or_else(|| self.err(u.at("rod_length_m"), "required for the rod cup"))?
            * u.metre;
        self.finite(&u.at("rod_angle_rad"), rod_angle_rad)?;
        if rod_angle_rad.abs() > MAX_ROD_ANGLE_READING_RAD {
            let hint = if u.units.angle == AngleUnit::Rad {
                ": is it in degrees? values are in radians (or state \"units\": {\"angle\": \"deg\"})"
            } else {
                ""
            };
            return Err(self.err(
                u.at("rod_angle_rad"),
                format!(
                    "{rod_angle_rad} rad{} is more than two full turns{hint}",
                    u.stated("rad")
                ),
            ));
        }
        self.distance(&u.at("rod_length_m"), rod_length_m)?;
        if rod_length_m <= 0.0 {
            return Err(self.err(u.at("rod_length_m"), format!("{rod_length_m} m must be positive")));
        }
        Ok(CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        })
    }

    /// A contact's `joints`, in SI: one per joint of the robot's chain, each
    /// finite and within its joint's limits.
    fn joints(&self, entry: &ContactEntry, joints: &[f64], model: &RobotModel, u: &ContactUnits) -> Result<Vec<f64>> {
        let chain = &model.chain;
        if joints.len() != chain.dof() {
            return Err(self.err(
                u.at("joints"),
                format!(
                    "{} values, but the chain of '{}' from '{}' to '{}' has {} joints ({})",
                    joints.len(),
                    entry.robot,
                    chain.base_link,
                    chain.tip_link,
                    chain.dof(),
                    chain
                        .joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        let joints: Vec<f64> = joints
            .iter()
            .zip(&chain.joints)
            .map(|(value, joint)| match joint.kind {
                JointKind::Revolute => value * u.rad,
                JointKind::Prismatic => value * u.metre,
            })
            .collect();
        for (i, (value, joint)) in joints.iter().zip(&chain.joints).enumerate() {
            self.joint_value(&u.at(&format!("joints[{i}]")), *value, joint, u)?;
        }
        Ok(joints)
    }

    /// One joint value (SI) at `field`: finite and within `joint`'s limits,
    /// with a hint if it looks like degrees or millimetres.
    fn joint_value(&self, field: &str, value: f64, joint: &ChainJoint, u: &ContactUnits) -> Result<()> {
        self.finite(field, value)?;
        if value < joint.lower || value > joint.upper {
            let unit = match joint.kind {
                JointKind::Revolute => "rad",
                JointKind::Prismatic => "m",
            };
            let hint = match joint.kind {
                JointKind::Revolute if u.units.angle == AngleUnit::Rad && value.abs() > std::f64::consts::TAU => {
                    ": is it in degrees? values are in radians (or state \"units\": {\"angle\": \"deg\"})"
                }
                JointKind::Prismatic if u.units.length == LengthUnit::M && value.abs() > 10.0 => {
                    ": is it in millimetres? values are in metres (or state \"units\": {\"length\": \"mm\"})"
                }
                _ => "",
            };
            return Err(self.err(
                field,
                format!(
                    "{value} {unit}{} is outside the limits [{}, {}] of joint '{}'{hint}",
                    u.stated(unit),
                    joint.lower,
                    joint.upper,
                    joint.name
                ),
            ));
        }
        Ok(())
    }
}
