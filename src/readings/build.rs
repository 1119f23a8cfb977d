//! Assembling readings: a reference robot, its robots, the stand, the 1σ
//! weights, one entry per contact (the stand's values as a [`crate::stand::CupReading`],
//! the robot's joints or tip) and the truth, into a `basecal/readings@1`
//! document ([`ReadingsFile`], through [`ReadingsBuilder`]) or, for a scene's
//! fast studies, straight into its validated form ([`scene_readings`]).
//!
//! Every writer of readings assembles them here: the twin's episodes
//! ([`scene_document`]), the fast studies ([`scene_readings`]), the
//! synthetic generator, the paper's experiments and the tests. The true
//! `reference_from_robot` ([`reference_from_robot`]) and its key
//! ([`truth_key`]) are computed here only.

use std::collections::BTreeMap;

use super::{
    Contact, ContactEntry, KinematicsTruthEntry, Measurement, READINGS_FORMAT, Readings, ReadingsFile, RobotEntry,
    Sigma, SigmaEntry, TruthEntry,
};
use crate::pose::{Pose, PoseRecord};
use crate::robot::KinematicCorrection;
use crate::scene::Scene;
use crate::stand::StandGeometry;

/// The key of a truth pose in a readings file: `<reference>_from_<robot>`.
pub fn truth_key(reference: &str, robot: &str) -> String {
    format!("{reference}_from_{robot}")
}

/// The true `reference_from_robot` of two robots placed in a world:
/// `inverse(world_from_reference) · world_from_robot`.
pub fn reference_from_robot(world_from_reference: &Pose, world_from_robot: &Pose) -> Pose {
    world_from_reference.inverse() * world_from_robot
}

/// The true `reference_from_robot` of every robot of a scene but the reference, by name.
pub fn scene_truths(scene: &Scene) -> BTreeMap<String, Pose> {
    let world_from_reference = &scene.robots[scene.reference].world_from_base;
    scene
        .robots
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != scene.reference)
        .map(|(_, robot)| {
            (
                robot.name.clone(),
                reference_from_robot(world_from_reference, &robot.world_from_base),
            )
        })
        .collect()
}

/// The entry of a contact: its cup and stand values, and its joints or tip.
pub fn contact_entry(contact: Contact) -> ContactEntry {
    let (joints, tip_m) = match contact.measurement {
        Measurement::Joints(q) => (Some(q), None),
        Measurement::Tip(tip_m) => (None, Some(tip_m)),
    };
    ContactEntry::from_reading(&contact.robot, &contact.reading, joints, tip_m)
}

/// A readings document being assembled; [`Self::build`] gives the file.
#[derive(Debug, Clone)]
pub struct ReadingsBuilder {
    file: ReadingsFile,
}

impl ReadingsBuilder {
    /// A document whose answers are in `reference`'s base frame: no robots,
    /// no contacts, no truth, an idealised stand, the default σ (none written).
    pub fn new(reference: &str) -> ReadingsBuilder {
        ReadingsBuilder {
            file: ReadingsFile {
                format: READINGS_FORMAT.to_string(),
                reference: reference.to_string(),
                robots: BTreeMap::new(),
                stand: StandGeometry::default(),
                sigma: SigmaEntry::default(),
                contacts: Vec::new(),
                truth: TruthEntry::default(),
                meta: None,
                units: None,
            },
        }
    }

    /// Adds (or replaces) a robot and its model.
    pub fn robot(mut self, name: &str, entry: RobotEntry) -> ReadingsBuilder {
        self.file.robots.insert(name.to_string(), entry);
        self
    }

    /// The built stand's offsets.
    pub fn stand(mut self, stand: StandGeometry) -> ReadingsBuilder {
        self.file.stand = stand;
        self
    }

    /// The 1σ values written to the file.
    pub fn sigma(mut self, sigma: SigmaEntry) -> ReadingsBuilder {
        self.file.sigma = sigma;
        self
    }

    /// Appends contacts in order, each with its free-form metadata.
    pub fn contacts(
        mut self,
        contacts: impl IntoIterator<Item = (Contact, Option<serde_json::Value>)>,
    ) -> ReadingsBuilder {
        for (contact, meta) in contacts {
            let mut entry = contact_entry(contact);
            entry.meta = meta;
            self.file.contacts.push(entry);
        }
        self
    }

    /// The true `reference_from_robot` of `robot`, as written (keyed by [`truth_key`]).
    pub fn truth(mut self, robot: &str, reference_from_robot: PoseRecord) -> ReadingsBuilder {
        let key = truth_key(&self.file.reference, robot);
        self.file.truth.poses.insert(key, reference_from_robot);
        self
    }

    /// The true `reference_from_robot` of `robot` as a pose.
    pub fn truth_pose(self, robot: &str, reference_from_robot: &Pose) -> ReadingsBuilder {
        self.truth(robot, PoseRecord::from_pose(reference_from_robot))
    }

    /// `robot`'s true kinematic errors against its URDF, a chain of `dof` moving joints.
    pub fn kinematics_truth(mut self, robot: &str, correction: &KinematicCorrection, dof: usize) -> ReadingsBuilder {
        let entry = KinematicsTruthEntry::from_correction(correction, dof);
        self.file.truth.kinematics.insert(robot.to_string(), entry);
        self
    }

    /// The file's free-form metadata.
    pub fn meta(mut self, meta: serde_json::Value) -> ReadingsBuilder {
        self.file.meta = Some(meta);
        self
    }

    /// The assembled file.
    pub fn build(self) -> ReadingsFile {
        self.file
    }
}

/// The readings document of a scene, before its contacts: every robot with
/// its nominal URDF (absolute path where it resolves) and tip link, the
/// stand as drawn, `sigma`, and the truth: each robot's `reference_from_robot`
/// and its as-built kinematic errors.
pub fn scene_document(scene: &Scene, sigma: &Sigma) -> ReadingsBuilder {
    let mut builder = ReadingsBuilder::new(&scene.robots[scene.reference].name)
        .stand(scene.stand)
        .sigma(sigma.to_entry());
    for robot in &scene.robots {
        let urdf = &robot.nominal.urdf_path;
        let path = urdf.canonicalize().unwrap_or_else(|_| urdf.clone());
        let mut entry = RobotEntry::with_urdf(path.display().to_string(), &robot.nominal.chain.tip_link);
        entry.ur_kinematics = robot.nominal.ur_kinematics.as_ref().map(|source| {
            let file = source.path.canonicalize().unwrap_or_else(|_| source.path.clone());
            file.display().to_string()
        });
        builder = builder.robot(&robot.name, entry).kinematics_truth(
            &robot.name,
            &robot.as_built_correction,
            robot.nominal.chain.dof(),
        );
    }
    for (name, pose) in scene_truths(scene) {
        builder = builder.truth_pose(&name, &pose);
    }
    builder
}

/// The validated readings of a scene without contacts (the fast studies add
/// them): the robots' nominal models, the stand as drawn, `sigma`, the true
/// poses and the as-built kinematic errors; the path is the scene's.
pub fn scene_readings(scene: &Scene, sigma: Sigma) -> Readings {
    Readings {
        path: scene.path.clone(),
        reference: scene.robots[scene.reference].name.clone(),
        robots: scene
            .robots
            .iter()
            .map(|r| (r.name.clone(), Some(r.nominal.clone())))
            .collect(),
        stand: scene.stand,
        sigma,
        contacts: Vec::new(),
        truth: scene_truths(scene),
        kinematics_truth: scene
            .robots
            .iter()
            .map(|r| (r.name.clone(), r.as_built_correction.clone()))
            .collect(),
    }
}
