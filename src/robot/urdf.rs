//! URDF → [`Chain`]: the one place that maps urdf-rs types to basecal's.
//!
//! Supported: `revolute`, `continuous`, `prismatic` and `fixed` joints on the
//! path from the root link to the tip link. Limitations (clear errors when met
//! on that path): `floating`, `planar` and `spherical` joints, `mimic`
//! joints, a zero axis. Joints and links off the path are ignored. A URDF with
//! more than one root link, or a tip link that is missing, is an error.
//! Link inertials, collision and visual primitives and material colours are
//! read into [`LinkDescription`]s for the twin; meshes are kept by name only.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};

use super::{Chain, ChainJoint, JointKind, Segment};
use crate::error::{Error, Result};
use crate::pose::{Pose, pose_from_xyz_rpy};

/// A robot model read from a URDF file: its kinematic chain to a tip link
/// and the geometry and inertia of every link.
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// The URDF file it was read from.
    pub urdf_path: PathBuf,
    /// The URDF `<robot name>`.
    pub name: String,
    /// The chain from the root link to the tip link.
    pub chain: Chain,
    /// Link name → its geometry and inertia.
    pub links: BTreeMap<String, LinkDescription>,
}

/// A primitive shape from a URDF `<geometry>`.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// `<box size>`: full edge lengths, m.
    Box {
        /// Edge lengths along x, y, z, m.
        size_m: [f64; 3],
    },
    /// `<cylinder>` along the shape frame's z.
    Cylinder {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// `<capsule>` along z (length between the cap centres).
    Capsule {
        /// Radius, m.
        radius_m: f64,
        /// Length, m.
        length_m: f64,
    },
    /// `<sphere>`.
    Sphere {
        /// Radius, m.
        radius_m: f64,
    },
    /// `<mesh>`: not supported by the twin; kept so that it can say so.
    Mesh {
        /// The mesh file as written.
        filename: String,
    },
}

/// A shape placed in its link's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedShape {
    /// `link_from_shape`: the URDF `<origin>`.
    pub link_from_shape: Pose,
    /// The shape.
    pub shape: Shape,
    /// RGBA colour (visuals with a coloured material).
    pub rgba: Option<[f64; 4]>,
}

/// The inertia of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkInertial {
    /// `link_from_inertial`: the centre of mass and the frame of the inertia tensor.
    pub link_from_inertial: Pose,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Inertia tensor about the centre of mass in the inertial frame, kg·m².
    pub inertia_kg_m2: Matrix3<f64>,
}

/// What the twin needs of a link beyond kinematics.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkDescription {
    /// `<collision>` shapes.
    pub collisions: Vec<PlacedShape>,
    /// `<visual>` shapes.
    pub visuals: Vec<PlacedShape>,
    /// `<inertial>`.
    pub inertial: LinkInertial,
}

fn shape_of(geometry: &urdf_rs::Geometry) -> Shape {
    match geometry {
        urdf_rs::Geometry::Box { size } => Shape::Box { size_m: size.0 },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius_m: *radius,
            length_m: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius_m: *radius,
            length_m: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius_m: *radius },
        urdf_rs::Geometry::Mesh { filename, .. } => Shape::Mesh {
            filename: filename.clone(),
        },
    }
}

fn material_rgba(robot: &urdf_rs::Robot, material: Option<&urdf_rs::Material>) -> Option<[f64; 4]> {
    let material = material?;
    if let Some(color) = &material.color {
        return Some(color.rgba.0);
    }
    robot
        .materials
        .iter()
        .find(|m| m.name == material.name)
        .and_then(|m| m.color.as_ref())
        .map(|c| c.rgba.0)
}

fn link_descriptions(robot: &urdf_rs::Robot) -> BTreeMap<String, LinkDescription> {
    robot
        .links
        .iter()
        .map(|link| {
            let inertia = &link.inertial.inertia;
            let description = LinkDescription {
                collisions: link
                    .collision
                    .iter()
                    .map(|c| PlacedShape {
                        link_from_shape: pose_from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0),
                        shape: shape_of(&c.geometry),
                        rgba: None,
                    })
                    .collect(),
                visuals: link
                    .visual
                    .iter()
                    .map(|v| PlacedShape {
                        link_from_shape: pose_from_xyz_rpy(v.origin.xyz.0, v.origin.rpy.0),
                        shape: shape_of(&v.geometry),
                        rgba: material_rgba(robot, v.material.as_ref()),
                    })
                    .collect(),
                inertial: LinkInertial {
                    link_from_inertial: pose_from_xyz_rpy(link.inertial.origin.xyz.0, link.inertial.origin.rpy.0),
                    mass_kg: link.inertial.mass.value,
                    inertia_kg_m2: Matrix3::new(
                        inertia.ixx,
                        inertia.ixy,
                        inertia.ixz,
                        inertia.ixy,
                        inertia.iyy,
                        inertia.iyz,
                        inertia.ixz,
                        inertia.iyz,
                        inertia.izz,
                    ),
                },
            };
            (link.name.clone(), description)
        })
        .collect()
}

/// Reads a URDF file and builds the chain from its root link to `tip_link`.
pub fn load_chain(urdf_path: &Path, tip_link: &str) -> Result<RobotModel> {
    let text = std::fs::read_to_string(urdf_path).map_err(|source| Error::Io {
        path: urdf_path.to_path_buf(),
        error: source,
    })?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| Error::Urdf {
        path: urdf_path.to_path_buf(),
        message: format!("not a readable URDF: {}", first_line(&e.to_string())),
    })?;
    let chain = chain_from_urdf(&robot, tip_link).map_err(|message| Error::Urdf {
        path: urdf_path.to_path_buf(),
        message,
    })?;
    Ok(RobotModel {
        urdf_path: urdf_path.to_path_buf(),
        name: robot.name.clone(),
        chain,
        links: link_descriptions(&robot),
    })
}

fn first_line(text: &str) -> &str {
    text.lines().next().unwrap_or("")
}

/// Builds the chain from the root link of `robot` to `tip_link`; the error is a message.
pub fn chain_from_urdf(robot: &urdf_rs::Robot, tip_link: &str) -> std::result::Result<Chain, String> {
    if !robot.links.iter().any(|link| link.name == tip_link) {
        let names: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        return Err(format!(
            "tip link '{tip_link}' is not a link of robot '{}' (links: {})",
            robot.name,
            names.join(", ")
        ));
    }
    let mut joint_by_child: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for joint in &robot.joints {
        if joint_by_child.insert(joint.child.link.as_str(), joint).is_some() {
            return Err(format!(
                "link '{}' is the child of more than one joint: not a tree",
                joint.child.link
            ));
        }
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|name| !joint_by_child.contains_key(name))
        .collect();
    if roots.len() != 1 {
        return Err(format!(
            "expected exactly one root link, found {} ({})",
            roots.len(),
            roots.join(", ")
        ));
    }

    // Walk from the tip up to the root.
    let mut path = Vec::new();
    let mut link = tip_link;
    while let Some(joint) = joint_by_child.get(link) {
        if path.len() > robot.joints.len() {
            return Err(format!("the joints above link '{tip_link}' form a loop"));
        }
        path.push(*joint);
        link = joint.parent.link.as_str();
    }
    path.reverse();

    let mut segments = Vec::with_capacity(path.len());
    let mut joints = Vec::new();
    for joint in path {
        let origin = pose_from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0);
        if joint.mimic.is_some() {
            return Err(format!(
                "joint '{}' is a mimic joint, which basecal does not support",
                joint.name
            ));
        }
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            ref other => {
                return Err(format!(
                    "joint '{}' is of type {other:?}, which basecal does not support \
                     (revolute, continuous, prismatic and fixed only)",
                    joint.name
                ));
            }
        };
        let moving = match kind {
            None => None,
            Some(kind) => {
                let axis = Vector3::from(joint.axis.xyz.0);
                let Some(axis) = nalgebra::Unit::try_new(axis, 1e-12) else {
                    return Err(format!("joint '{}' has a zero axis", joint.name));
                };
                let (lower, upper) = if joint.joint_type == urdf_rs::JointType::Continuous {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (joint.limit.lower, joint.limit.upper)
                };
                if lower.is_nan() || upper.is_nan() || lower > upper {
                    return Err(format!(
                        "joint '{}' has limits lower {lower} > upper {upper}",
                        joint.name
                    ));
                }
                joints.push(ChainJoint {
                    name: joint.name.clone(),
                    kind,
                    axis,
                    lower,
                    upper,
                });
                Some(joints.len() - 1)
            }
        };
        segments.push(Segment {
            joint_name: joint.name.clone(),
            parent_from_joint: origin,
            moving,
            child_link: joint.child.link.clone(),
        });
    }
    Ok(Chain {
        base_link: link.to_string(),
        tip_link: tip_link.to_string(),
        segments,
        joints,
    })
}
