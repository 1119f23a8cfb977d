//! URDF → [`Chain`]: the one place that maps urdf-rs types to basecal's.
//!
//! Supported: `revolute`, `continuous`, `prismatic` and `fixed` joints on the
//! path from the root link to the tip link. Limitations (clear errors when met
//! on that path): `floating`, `planar` and `spherical` joints, `<mimic>` on a
//! moving joint, a zero axis. The types of joints off the path do not matter.
//! A URDF with more than one root link, or a tip link that is missing, is an
//! error. Link inertials, collision and visual primitives and material colours
//! are read into [`LinkDescription`]s for the twin; meshes are kept by name
//! only.
//!
//! # Hostile input
//!
//! [`load_chain`] scans the text with a small XML reader before urdf-rs parses
//! it, and refuses bad input with one line that names the file, the line, the
//! link or joint, the element and attribute, and the problem, e.g.
//! `robot.urdf: line 12: joint 'shoulder': origin xyz: 1e308 is outside [-100, 100] m`.
//! It refuses:
//! - text that is not well-formed XML (as far as locating elements needs),
//!   elements nested more than 64 deep (urdf-rs recurses on them), files over
//!   64 MiB or other than regular files ([`crate::files::read_text`]), a root element other than `<robot>`, a second root element;
//! - a link, joint or material without a name; a repeated `<origin>`, `<mass>`,
//!   `<geometry>`… where URDF allows one; a missing required element or
//!   attribute; a malformed number (`1 2 x`, two numbers where three are
//!   needed); an unknown joint type or shape;
//! - duplicate link or joint names, a joint whose parent or child is not a
//!   link, a `revolute` or `prismatic` joint without `<limit>` (as urdfdom
//!   does; urdf-rs would read limits 0, 0);
//! - a number outside its range below, in every link and every joint (on the
//!   chain or not). NaN and infinities are always refused, except the
//!   infinite limits that URDF 1.2 gives an omitted `lower`, `upper`,
//!   `effort` or `velocity`.
//!
//! | value | range |
//! |---|---|
//! | `<origin xyz>` of joints, inertials, visuals, collisions | [-100, 100] m |
//! | `<origin rpy>` | [-100, 100] rad |
//! | `<origin quat_xyzw>` (URDF 1.1+), `<axis xyz>` | [-1e6, 1e6]; the axis of a moving chain joint non-zero |
//! | `<box size>`, `<cylinder>`/`<capsule>` `radius` and `length`, `<sphere radius>` | (0, 100] m |
//! | `<mass value>` | [0, 1e6] kg |
//! | `<inertia>` `ixx`, `iyy`, `izz` / `ixy`, `ixz`, `iyz` | [0, 1e10] / [-1e10, 1e10] kg·m² |
//! | `<limit lower upper>` of revolute and continuous / prismatic joints | [-100, 100] rad / m, `lower <= upper` |
//! | `<limit effort velocity>` of revolute, continuous and prismatic joints | [0, 1e9] |
//! | `<color rgba>` | [0, 1] |
//!
//! Inertias that no rigid body has (a principal moment below 0, or principal
//! moments breaking the triangle inequality, either by more than 1e-6 of the
//! trace) are not refused: pinocchio and urdfdom load them, and kinematics
//! never use them. The link keeps them with the problem in
//! [`LinkDescription::inertia_problem`]; [`note_inertia_problems`] prints one
//! note per file, the twin refuses them unless the scene repairs them
//! ([`balance_inertia`], the scene key `robots[i].balance_inertia`).
//!
//! Lenient where urdfdom is: a `<texture>` without `filename` in a
//! `<material>` is dropped (basecal uses no textures; urdf-rs would refuse the
//! whole file). It is blanked out in place, so the lines and columns in
//! urdf-rs's own messages still point into the file as written. A `<mimic>`
//! on a `fixed` joint is ignored.

use crate::problem::Problem;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::{Chain, ChainJoint, JointKind, Segment};
use crate::error::{Error, Result};
use crate::pose::{Pose, pose_from_xyz_rpy};

mod precheck;

use precheck::{
    ANGLE, Bounds, DIRECTION, INERTIA_TOLERANCE, Locations, POSITION, Scan, blank, num, num6, one_line, out_of, xml,
};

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
    /// The UR kinematics file whose joint origins replace the URDF's, if any
    /// ([`crate::robot::ur::with_kinematics_file`]).
    pub ur_kinematics: Option<super::UrSource>,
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
    /// Why the inertia is not one a rigid body has (`line N: link 'a':
    /// inertial inertia …`), if it is not; kinematics ignore it, the twin
    /// refuses it unless repaired by [`balance_inertia`].
    pub inertia_problem: Option<String>,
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

fn link_descriptions(robot: &urdf_rs::Robot, problems: &HashMap<String, String>) -> BTreeMap<String, LinkDescription> {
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
                inertia_problem: problems.get(&link.name).cloned(),
            };
            (link.name.clone(), description)
        })
        .collect()
}

/// What is wrong with an inertia tensor.
#[derive(Debug, Clone, PartialEq)]
enum InertiaProblem {
    /// Its principal moments could not be computed (refused).
    NoEigen(String),
    /// No rigid body has it (kept, and noted).
    Unphysical(String),
}

impl InertiaProblem {
    #[cfg(test)]
    fn message(&self) -> &str {
        match self {
            InertiaProblem::NoEigen(m) | InertiaProblem::Unphysical(m) => m,
        }
    }
}

/// The principal moments (ascending) and axes of a symmetric tensor.
fn principal(tensor: &Matrix3<f64>) -> Option<([f64; 3], Matrix3<f64>)> {
    let eigen = SymmetricEigen::try_new(*tensor, f64::EPSILON, 10_000)?;
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let moments = order.map(|i| eigen.eigenvalues[i]);
    let axes = Matrix3::from_columns(&order.map(|i| eigen.eigenvectors.column(i).into_owned()));
    Some((moments, axes))
}

/// What is wrong with an inertia tensor (finite entries) physically, if anything.
fn inertia_problem(tensor: &Matrix3<f64>) -> Option<InertiaProblem> {
    let Some((moments, _)) = principal(tensor) else {
        return Some(InertiaProblem::NoEigen(
            "its principal moments could not be computed".to_string(),
        ));
    };
    let [smallest, middle, largest] = moments;
    let tolerance = INERTIA_TOLERANCE * moments.iter().map(|m| m.abs()).sum::<f64>();
    let shown = moments.map(num6).join(", ");
    if smallest < -tolerance {
        return Some(InertiaProblem::Unphysical(format!(
            "is not positive semi-definite (principal moments {shown} kg·m²)"
        )));
    }
    if smallest + middle < largest - tolerance {
        return Some(InertiaProblem::Unphysical(format!(
            "has principal moments {shown} kg·m², which break the triangle inequality \
             ({} + {} < {}): no rigid body has them",
            num6(smallest),
            num6(middle),
            num6(largest)
        )));
    }
    None
}

/// An inertia tensor repaired as MuJoCo's `balanceinertia` does, for a
/// tensor `inertia_problem` finds not physical: negative principal moments
/// (rounding in the file) become 0, then, if the moments still break the
/// triangle inequality (beyond 1e-6 of the trace), all three become their
/// mean (the trace is kept; the tensor becomes that of a sphere). A tensor
/// that is physical comes back unchanged. `None`: its principal moments
/// could not be computed.
pub fn balance_inertia(tensor: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    if inertia_problem(tensor).is_none() {
        return Some(*tensor);
    }
    let (moments, axes) = principal(tensor)?;
    let mut moments = moments.map(|m| m.max(0.0));
    let [smallest, middle, largest] = moments;
    let tolerance = INERTIA_TOLERANCE * (smallest + middle + largest);
    if smallest + middle < largest - tolerance {
        moments = [(smallest + middle + largest) / 3.0; 3];
    }
    let repaired = axes * Matrix3::from_diagonal(&Vector3::from(moments)) * axes.transpose();
    // Exactly symmetric, as a URDF tensor is.
    Some((repaired + repaired.transpose()) / 2.0)
}

impl RobotModel {
    /// Repairs every link inertia that no rigid body has with
    /// [`balance_inertia`] (and clears its problem); returns how many.
    pub fn balance_inertias(&mut self) -> usize {
        let mut repaired = 0;
        for link in self.links.values_mut() {
            if link.inertia_problem.is_some()
                && let Some(balanced) = balance_inertia(&link.inertial.inertia_kg_m2)
            {
                link.inertial.inertia_kg_m2 = balanced;
                link.inertia_problem = None;
                repaired += 1;
            }
        }
        repaired
    }
}

/// Most links a note about inertias names (the rest are counted).
const NOTED_LINKS: usize = 3;

/// The one-line note about a model's inertias that are not physical, if
/// it has any: how many links, the first few with their problem, and what
/// the twin does with them.
pub fn inertia_note(model: &RobotModel) -> Option<String> {
    let mut problems: Vec<&str> = model
        .links
        .values()
        .filter_map(|link| link.inertia_problem.as_deref())
        .collect();
    // In file order: each starts `line N:`.
    problems.sort_by_key(|p| {
        p.strip_prefix("line ")
            .and_then(|rest| rest.split(':').next())
            .and_then(|n| n.parse::<usize>().ok())
            .unwrap_or(usize::MAX)
    });
    if problems.is_empty() {
        return None;
    }
    let mut listed = problems
        .iter()
        .take(NOTED_LINKS)
        .copied()
        .collect::<Vec<_>>()
        .join("; ");
    if problems.len() > NOTED_LINKS {
        listed.push_str(&format!("; and {} more", problems.len() - NOTED_LINKS));
    }
    Some(one_line(&format!(
        "note: {}: {} with an inertia no rigid body has, ignored here (kinematics do not use inertias; \
         the twin refuses {} unless the scene sets robots[i].balance_inertia = true): {listed}",
        model.urdf_path.display(),
        if problems.len() == 1 {
            "1 link".to_string()
        } else {
            format!("{} links", problems.len())
        },
        if problems.len() == 1 { "it" } else { "them" }
    )))
}

/// Prints [`inertia_note`] of a model to stderr, once per file (by its
/// canonical path) in this process.
pub fn note_inertia_problems(model: &RobotModel) {
    use std::io::Write as _;
    use std::sync::{Mutex, OnceLock};
    static NOTED: OnceLock<Mutex<HashSet<PathBuf>>> = OnceLock::new();
    let Some(note) = inertia_note(model) else {
        return;
    };
    let key = std::fs::canonicalize(&model.urdf_path).unwrap_or_else(|_| model.urdf_path.clone());
    let first_time = NOTED
        .get_or_init(|| Mutex::new(HashSet::new()))
        .lock()
        .map(|mut noted| noted.insert(key))
        .unwrap_or(true);
    if first_time {
        // Nothing is lost but the note if stderr is closed.
        let _ = writeln!(std::io::stderr(), "{note}");
    }
}

/// Reads a URDF file and builds the chain from its root link to `tip_link`.
///
/// Bad input is an [`Error::Urdf`] (or [`Error::Io`]) naming the file, the
/// line and element, and the problem; see the [module documentation](self)
/// for what is checked and the ranges of numbers.
pub fn load_chain(urdf_path: &Path, tip_link: &str) -> Result<RobotModel> {
    let text = crate::files::read_text(urdf_path, crate::files::Input::Urdf)?;
    model_from_text(urdf_path, &text, tip_link)
}

/// [`load_chain`] of `text`, read from `urdf_path`.
fn model_from_text(urdf_path: &Path, text: &str, tip_link: &str) -> Result<RobotModel> {
    let fail = |message: String| Error::Urdf {
        path: urdf_path.to_path_buf(),
        message: one_line(&message),
    };
    let root = xml::parse(text).map_err(|message| fail(format!("not a readable URDF: {message}")))?;
    let scan = Scan::of(&root).map_err(|problem| fail(problem.message))?;
    let text = blank(text, &scan.drop);
    let robot = urdf_rs::read_from_string(&text)
        .map_err(|e| fail(format!("not a readable URDF: {}", first_line(&e.to_string()))))?;
    check_references(&robot, &scan.locations).map_err(&fail)?;
    let chain = chain_at(&robot, tip_link, &scan.locations).map_err(&fail)?;
    Ok(RobotModel {
        urdf_path: urdf_path.to_path_buf(),
        name: robot.name.clone(),
        chain,
        links: link_descriptions(&robot, &scan.inertia_problems),
        ur_kinematics: None,
    })
}

fn first_line(text: &str) -> &str {
    text.lines().next().unwrap_or("")
}

/// Builds the chain from the root link of `robot` to `tip_link`; the error is a message.
///
/// Checks what a parsed robot can show: unique names, joints between links,
/// a tree, supported joints on the chain, and the chain joints' numbers
/// (finite origins within [-100, 100] m and rad, finite non-zero axes, limits
/// in order). [`load_chain`] checks more (every number of every link and
/// joint, `<limit>` present on revolute and prismatic joints: urdf-rs reads
/// a missing one as 0, 0) and says on which line.
pub fn chain_from_urdf(robot: &urdf_rs::Robot, tip_link: &str) -> std::result::Result<Chain, Problem> {
    let locations = Locations::default();
    check_references(robot, &locations)?;
    Ok(chain_at(robot, tip_link, &locations)?)
}

/// Unique link and joint names, and joints between links.
fn check_references(robot: &urdf_rs::Robot, locations: &Locations) -> std::result::Result<(), String> {
    let mut links = HashSet::new();
    for link in &robot.links {
        if !links.insert(link.name.as_str()) {
            return Err(format!("link '{}' is defined twice; names must be unique", link.name));
        }
    }
    let mut joints = HashSet::new();
    for joint in &robot.joints {
        let owner = format!("joint '{}'", joint.name);
        if !joints.insert(joint.name.as_str()) {
            return Err(format!("{owner} is defined twice; names must be unique"));
        }
        for (end, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains(link.as_str()) {
                return Err(format!(
                    "{}{owner}: {end} link '{link}' is not a link of robot '{}'",
                    locations.at(&owner, end),
                    robot.name
                ));
            }
        }
    }
    Ok(())
}

/// The first of `values` out of `bounds`, as a message for `field` of `owner`.
fn check_values(
    values: &[f64],
    bounds: Bounds,
    locations: &Locations,
    owner: &str,
    element: &str,
    field: &str,
) -> std::result::Result<(), String> {
    match values.iter().find_map(|&value| out_of(value, bounds)) {
        Some(problem) => Err(format!("{}{owner}: {field}: {problem}", locations.at(owner, element))),
        None => Ok(()),
    }
}

/// The chain of `robot` from its root link to `tip_link`.
fn chain_at(robot: &urdf_rs::Robot, tip_link: &str, locations: &Locations) -> std::result::Result<Chain, String> {
    let (root_link, path) = path_to_tip(robot, tip_link, locations)?;
    let mut segments = Vec::with_capacity(path.len());
    let mut joints = Vec::new();
    for joint in path {
        let owner = format!("joint '{}'", joint.name);
        let at = |element: &str| locations.at(&owner, element);
        // Defence in depth for robots not read by `load_chain`: NaN or huge
        // origins make nalgebra's iterative routines never converge later.
        check_values(&joint.origin.xyz.0, POSITION, locations, &owner, "origin", "origin xyz")?;
        check_values(&joint.origin.rpy.0, ANGLE, locations, &owner, "origin", "origin rpy")?;
        let origin = pose_from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0);
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            ref other => {
                return Err(format!(
                    "{}{owner} is of type {other:?}, which basecal does not support \
                     (revolute, continuous, prismatic and fixed only)",
                    at("")
                ));
            }
        };
        let moving = match kind {
            // urdfdom ignores a mimic on a fixed joint; so does basecal.
            None => None,
            Some(kind) => {
                joints.push(chain_joint(joint, kind, locations, &owner)?);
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
        base_link: root_link.to_string(),
        tip_link: tip_link.to_string(),
        segments,
        joints,
    })
}

/// The root link of `robot` and the joints from it down to `tip_link`: the
/// tip must be a link, every link the child of at most one joint, one root.
fn path_to_tip<'r>(
    robot: &'r urdf_rs::Robot,
    tip_link: &'r str,
    locations: &Locations,
) -> std::result::Result<(&'r str, Vec<&'r urdf_rs::Joint>), String> {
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
            let owner = format!("joint '{}'", joint.name);
            return Err(format!(
                "{}link '{}' is the child of more than one joint: not a tree",
                locations.at(&owner, "child"),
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
    Ok((link, path))
}

/// A moving joint of the chain: no mimic, a non-zero axis, limits in range
/// and in order (a continuous joint's infinite).
fn chain_joint(
    joint: &urdf_rs::Joint,
    kind: JointKind,
    locations: &Locations,
    owner: &str,
) -> std::result::Result<ChainJoint, String> {
    let at = |element: &str| locations.at(owner, element);
    if joint.mimic.is_some() {
        return Err(format!(
            "{}{owner} is a mimic joint, which basecal does not support",
            at("mimic")
        ));
    }
    check_values(&joint.axis.xyz.0, DIRECTION, locations, owner, "axis", "axis xyz")?;
    let axis = Vector3::from(joint.axis.xyz.0);
    let Some(axis) = nalgebra::Unit::try_new(axis, 1e-12) else {
        return Err(format!("{}{owner} has a zero axis", at("axis")));
    };
    let (lower, upper) = if joint.joint_type == urdf_rs::JointType::Continuous {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (joint.limit.lower, joint.limit.upper)
    };
    let bounds = if kind == JointKind::Prismatic { POSITION } else { ANGLE };
    // Infinite is "no limit" (URDF 1.2, continuous joints).
    if lower != f64::NEG_INFINITY {
        check_values(&[lower], bounds, locations, owner, "limit", "limit lower")?;
    }
    if upper != f64::INFINITY {
        check_values(&[upper], bounds, locations, owner, "limit", "limit upper")?;
    }
    if lower > upper {
        return Err(format!(
            "{}{owner} has limits lower {} > upper {}",
            at("limit"),
            num(lower),
            num(upper)
        ));
    }
    Ok(ChainJoint {
        name: joint.name.clone(),
        kind,
        axis,
        lower,
        upper,
    })
}

#[cfg(test)]
mod tests {
    use std::borrow::Cow;
    use std::ops::Range;

    use super::precheck::SIZE;
    use super::*;

    #[test]
    fn xml_reader_finds_elements_lines_and_spans() {
        let text = "\u{feff}<?xml version=\"1.0\"?>\n<!DOCTYPE robot>\n<!-- <link name=\"no\"/> -->\n\
                    <robot name='r &amp; &#x41;&#66;'>\n  <link name=\"a\"><![CDATA[ <x> ]]></link >\n  <joint/>\n</robot>\n";
        let root = xml::parse(text).unwrap();
        assert_eq!((root.name, root.line), ("robot", 4));
        assert_eq!(root.attribute("name"), Some("r & AB"));
        let names: Vec<(&str, usize)> = root.children.iter().map(|c| (c.name, c.line)).collect();
        assert_eq!(names, [("link", 5), ("joint", 6)]);
        assert_eq!(
            &text[root.children[0].span.clone()],
            "<link name=\"a\"><![CDATA[ <x> ]]></link >"
        );
        assert_eq!(&text[root.children[1].span.clone()], "<joint/>");
        assert_eq!(root.text_line, None);
        assert_eq!(root.children[0].text_line, Some(5));
        let texty = xml::parse("<robot>\n <link/>\n x <joint/></robot>").unwrap();
        assert_eq!(texty.text_line, Some(3));
    }

    #[test]
    fn xml_reader_refuses_what_it_cannot_locate() {
        for (text, expected) in [
            (
                "<robot><link></robot>",
                "line 1: end tag </robot> does not close <link>",
            ),
            (
                "<robot>\n<link a=\"1\" a=\"2\"/></robot>",
                "line 2: <link>: attribute a appears twice",
            ),
            ("<robot>\n<link a/></robot>", "line 2: <link>: attribute a has no value"),
            (
                "<robot><link a=\"1/></robot>",
                "line 1: <link>: the value of attribute a is never closed",
            ),
            ("<robot>\n\n<link>", "line 3: <link> is never closed"),
            ("junk<robot/>", "line 1: text outside the root element"),
            ("<robot/>\n</robot>", "line 2: end tag </robot> without a start tag"),
            (
                "<robot><link/ ></robot>",
                "line 1: <link>: unexpected '/' in the start tag",
            ),
            ("<robot>\n<1ink/></robot>", "line 2: <1ink: not a valid element name"),
            (
                "<robot><link n&me=\"a\"/></robot>",
                "line 1: <link>: n&me is not a valid attribute name",
            ),
            (
                "<robot><link>\n</link <x/></robot>",
                "line 2: the end tag </link is not closed by '>'",
            ),
        ] {
            assert_eq!(
                xml::parse(text).unwrap_err().message.split(" (").next(),
                expected.split(" (").next(),
                "{text}"
            );
        }
    }

    #[test]
    fn blanking_keeps_lines_and_columns() {
        let text = "<a>\n<t x=\"é\">\n</t><b/>\n</a>";
        let start = text.find("<t").unwrap();
        let end = text.find("</t>").unwrap() + 4;
        let blanked = blank(text, &[Range { start, end }]);
        assert_eq!(blanked, "<a>\n         \n    <b/>\n</a>");
        assert!(matches!(blank(text, &[]), Cow::Borrowed(_)));
    }

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-0.25), "-0.25");
        assert_eq!(num(1e6), "1e6");
        assert_eq!(num(1.5e-7), "1.5e-7");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        assert_eq!(num6(0.1 + 0.2), "0.3");
        assert_eq!(out_of(0.0, SIZE).unwrap(), "0 is outside (0, 100] m");
        assert_eq!(out_of(100.0, SIZE), None);
        assert_eq!(out_of(-100.0, POSITION), None);
    }

    #[test]
    fn inertia_must_be_physical() {
        let ok = Matrix3::new(0.0106, 0.0, 0.0, 0.0, 0.0106, 0.0, 0.0, 0.0, 0.0162);
        assert_eq!(inertia_problem(&ok), None);
        // A thin rod (one moment zero) and a point mass (all zero) are fine.
        assert_eq!(
            inertia_problem(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0))),
            None
        );
        assert_eq!(inertia_problem(&Matrix3::zeros()), None);
        // Products of inertia that make it indefinite, though the diagonal is positive.
        let indefinite = Matrix3::new(1.0, 0.0, 2.0, 0.0, 1.0, 0.0, 2.0, 0.0, 1.0);
        assert!(
            inertia_problem(&indefinite)
                .unwrap()
                .message()
                .contains("not positive semi-definite")
        );
        let triangle = Matrix3::from_diagonal(&Vector3::new(0.1, 0.01, 0.01));
        assert!(
            inertia_problem(&triangle)
                .unwrap()
                .message()
                .contains("triangle inequality")
        );
    }

    /// A rotation that mixes every axis, for tensors not in their principal frame.
    fn tilted(moments: [f64; 3]) -> Matrix3<f64> {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1);
        let tensor =
            rotation.matrix() * Matrix3::from_diagonal(&Vector3::from(moments)) * rotation.matrix().transpose();
        (tensor + tensor.transpose()) / 2.0
    }

    fn sorted_moments(tensor: &Matrix3<f64>) -> [f64; 3] {
        principal(tensor).unwrap().0
    }

    #[test]
    fn balance_inertia_clamps_rounding_below_zero() {
        // TIAGo's antennas: one principal moment -3.5e-8 from rounding. Clamped
        // to 0, the other two (unequal) break the triangle inequality, so all
        // three become the mean of the clamped moments.
        let tensor = tilted([-3.5e-8, 3.5e-8, 9.1e-8]);
        assert!(
            inertia_problem(&tensor)
                .unwrap()
                .message()
                .contains("not positive semi-definite")
        );
        let repaired = balance_inertia(&tensor).unwrap();
        assert_eq!(inertia_problem(&repaired), None);
        let mean = (0.0 + 3.5e-8 + 9.1e-8) / 3.0;
        assert!((repaired - Matrix3::identity() * mean).norm() < 1e-20, "{repaired}");
        // Clamped, two equal moments keep the triangle (0 + b = c): only the
        // negative moment changes, about the same principal axes.
        let rod = tilted([-3.5e-8, 2.0e-5, 2.0e-5]);
        let repaired = balance_inertia(&rod).unwrap();
        let [a, b, c] = sorted_moments(&repaired);
        assert!(
            a.abs() < 1e-18 && (b - 2.0e-5).abs() < 1e-18 && (c - 2.0e-5).abs() < 1e-18,
            "{a} {b} {c}"
        );
        assert!((repaired - rod).norm() < 3.6e-8);
    }

    #[test]
    fn balance_inertia_averages_a_broken_triangle() {
        // MuJoCo's balanceinertia: all three moments become their mean.
        let tensor = tilted([0.01, 0.02, 0.05]);
        assert!(
            inertia_problem(&tensor)
                .unwrap()
                .message()
                .contains("triangle inequality")
        );
        let repaired = balance_inertia(&tensor).unwrap();
        let mean = 0.08 / 3.0;
        assert!((repaired - Matrix3::identity() * mean).norm() < 1e-15, "{repaired}");
        assert!((repaired.trace() - tensor.trace()).abs() < 1e-15);
        // Negative and broken: clamped first, then averaged.
        let both = balance_inertia(&tilted([-0.001, 0.01, 0.05])).unwrap();
        assert!((both - Matrix3::identity() * 0.02).norm() < 1e-15, "{both}");
        // Clamped, the triangle holds (0 + b = c): no averaging.
        let rod = balance_inertia(&tilted([-1e-4, 0.02, 0.02])).unwrap();
        let [a, b, c] = sorted_moments(&rod);
        assert!(a.abs() < 1e-15 && (b - 0.02).abs() < 1e-15 && (c - 0.02).abs() < 1e-15);
    }

    #[test]
    fn balance_inertia_keeps_a_physical_tensor() {
        for tensor in [tilted([0.01, 0.02, 0.025]), Matrix3::zeros(), tilted([0.0, 1.0, 1.0])] {
            assert_eq!(balance_inertia(&tensor), Some(tensor));
        }
        // Within the tolerance (1e-6 of the trace) counts as physical, as the check does.
        let rounding = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.020_000_01));
        assert_eq!(balance_inertia(&rounding), Some(rounding));
    }

    /// Random damage to the shipped URDFs: an error or a model with finite
    /// forward kinematics, never a panic.
    #[test]
    fn damaged_urdfs_never_panic() {
        let shipped = [
            include_str!("../../assets/robots/paper-6r/robot.urdf"),
            include_str!("../../assets/robots/paper-scara/robot.urdf"),
            include_str!("../../assets/robots/scara-650/robot.urdf"),
            include_str!("../../assets/robots/ur5e/robot.urdf"),
        ];
        const PIECES: [&str; 16] = [
            "<", ">", "/>", "\"", "'", "=", "&", " ", "\n", "nan", "1e308", "-", "0", "<!--", "<limit/>", "é",
        ];
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = move |below: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % below as u64) as usize
        };
        let (mut loaded, mut refused) = (0, 0);
        for round in 0..2000 {
            let original = shipped[round % shipped.len()];
            let mut text = original.to_string();
            for _ in 0..1 + next(3) {
                let mut at = next(text.len());
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                let mut end = (at + next(8)).min(text.len());
                while !text.is_char_boundary(end) {
                    end -= 1;
                }
                match next(3) {
                    0 => text.replace_range(at..end, ""),
                    1 => text.insert_str(at, PIECES[next(PIECES.len())]),
                    _ => text.replace_range(at..end, PIECES[next(PIECES.len())]),
                }
            }
            match model_from_text(Path::new("fuzz.urdf"), &text, "needle_tip") {
                Ok(model) => {
                    let pose = model.chain.forward(&vec![0.0; model.chain.dof()]).unwrap();
                    assert!(pose.translation.vector.iter().all(|x| x.is_finite()), "{text}");
                    loaded += 1;
                }
                Err(error) => {
                    let message = error.to_string();
                    assert!(
                        message.starts_with("fuzz.urdf: ") && !message.contains('\n'),
                        "{message}"
                    );
                    refused += 1;
                }
            }
        }
        assert!(loaded > 50 && refused > 500, "loaded {loaded}, refused {refused}");
    }

    #[test]
    fn chain_from_a_parsed_robot_refuses_non_finite_numbers() {
        let text = |origin: &str, limit: &str| {
            format!(
                r#"<robot name="r"><link name="base"/><link name="tip"/>
                <joint name="j" type="revolute"><origin {origin}/><parent link="base"/><child link="tip"/>
                <axis xyz="0 0 1"/><limit {limit} effort="1" velocity="1"/></joint></robot>"#
            )
        };
        let chain = |origin: &str, limit: &str| {
            chain_from_urdf(&urdf_rs::read_from_string(&text(origin, limit)).unwrap(), "tip").map_err(String::from)
        };
        assert!(chain(r#"xyz="0 0 1""#, r#"lower="-1" upper="1""#).is_ok());
        assert_eq!(
            chain(r#"xyz="0 0 inf""#, r#"lower="-1" upper="1""#).unwrap_err(),
            "joint 'j': origin xyz: inf is not a finite number"
        );
        assert_eq!(
            chain(r#"rpy="0 nan 0""#, r#"lower="-1" upper="1""#).unwrap_err(),
            "joint 'j': origin rpy: NaN is not a finite number"
        );
        assert_eq!(
            chain(r#"xyz="0 0 1""#, r#"lower="nan" upper="1""#).unwrap_err(),
            "joint 'j': limit lower: NaN is not a finite number"
        );
        assert_eq!(
            chain(r#"xyz="0 0 1""#, r#"lower="2" upper="1""#).unwrap_err(),
            "joint 'j' has limits lower 2 > upper 1"
        );
    }
}
