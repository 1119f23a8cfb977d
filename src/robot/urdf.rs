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

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap, HashSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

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

/// Longest error message, in characters (a hostile name could make it huge).
const MAX_MESSAGE_CHARS: usize = 1000;

/// Relative tolerance (of the trace) of the inertia checks: rounding in the file.
const INERTIA_TOLERANCE: f64 = 1e-6;

/// A closed (or, for sizes, left-open) range of a number read from a URDF, and its unit.
#[derive(Debug, Clone, Copy)]
struct Bounds {
    low: f64,
    high: f64,
    /// `(low, high]` instead of `[low, high]`.
    low_open: bool,
    unit: &'static str,
}

impl Bounds {
    const fn closed(low: f64, high: f64, unit: &'static str) -> Self {
        Bounds {
            low,
            high,
            low_open: false,
            unit,
        }
    }
}

/// Positions: origins' `xyz`, prismatic limits.
const POSITION: Bounds = Bounds::closed(-100.0, 100.0, " m");
/// Angles: origins' `rpy`, revolute and continuous limits.
const ANGLE: Bounds = Bounds::closed(-100.0, 100.0, " rad");
/// Unitless directions: `<axis xyz>`, `quat_xyzw`.
const DIRECTION: Bounds = Bounds::closed(-1e6, 1e6, "");
/// Geometry sizes.
const SIZE: Bounds = Bounds {
    low: 0.0,
    high: 100.0,
    low_open: true,
    unit: " m",
};
/// Link masses.
const MASS: Bounds = Bounds::closed(0.0, 1e6, " kg");
/// Moments of inertia (the diagonal).
const MOMENT: Bounds = Bounds::closed(0.0, 1e10, " kg·m²");
/// Products of inertia (off the diagonal).
const PRODUCT: Bounds = Bounds::closed(-1e10, 1e10, " kg·m²");
/// Joint effort limits, N or N·m.
const EFFORT: Bounds = Bounds::closed(0.0, 1e9, "");
/// Joint velocity limits, m/s or rad/s.
const VELOCITY: Bounds = Bounds::closed(0.0, 1e9, "");
/// Colour components.
const COLOUR: Bounds = Bounds::closed(0.0, 1.0, "");

/// A number for a message: short, `1e308` rather than 309 digits.
fn num(value: f64) -> String {
    if value == 0.0 || (1e-4..1e6).contains(&value.abs()) || !value.is_finite() {
        // Display gives "NaN", "inf", "-inf" and the shortest round-trip decimal.
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// A computed number for a message, to 6 significant digits.
fn num6(value: f64) -> String {
    num(format!("{value:.5e}").parse().unwrap_or(value))
}

/// Why `value` is out of `bounds`, if it is.
fn out_of(value: f64, bounds: Bounds) -> Option<String> {
    if !value.is_finite() {
        return Some(format!("{} is not a finite number", num(value)));
    }
    let above_low = if bounds.low_open {
        value > bounds.low
    } else {
        value >= bounds.low
    };
    if above_low && value <= bounds.high {
        return None;
    }
    Some(format!(
        "{} is outside {}{}, {}]{}",
        num(value),
        if bounds.low_open { "(" } else { "[" },
        num(bounds.low),
        num(bounds.high),
        bounds.unit
    ))
}

/// `path` and `name` joined by a space (`name` alone for an empty path).
fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path} {name}")
    }
}

/// A problem with an attribute: `line N: owner: field: problem`.
fn fault(line: usize, owner: &str, field: &str, problem: impl std::fmt::Display) -> String {
    format!("line {line}: {owner}: {field}: {problem}")
}

/// A problem with an element: `line N: owner: path problem` (`owner problem` for the owner itself).
fn fault_element(line: usize, owner: &str, path: &str, problem: impl std::fmt::Display) -> String {
    if path.is_empty() {
        format!("line {line}: {owner} {problem}")
    } else {
        format!("line {line}: {owner}: {path} {problem}")
    }
}

/// One line, at most [`MAX_MESSAGE_CHARS`]: control and bidi characters escaped.
fn one_line(message: &str) -> String {
    let cut: String = message.chars().take(MAX_MESSAGE_CHARS).collect();
    let mut out = crate::names::text_escape(&cut);
    if message.chars().nth(MAX_MESSAGE_CHARS).is_some() {
        out.push('…');
    }
    out
}

/// A piece of the file quoted in a message, shortened.
fn quoted(text: &str) -> String {
    const MAX: usize = 40;
    if text.chars().count() <= MAX {
        format!("'{text}'")
    } else {
        format!("'{}…'", text.chars().take(MAX).collect::<String>())
    }
}

/// A small XML reader: just enough to locate URDF elements, read their
/// attributes and find the ones to drop before urdf-rs parses the text. It
/// never recurses, and it refuses nesting deeper than [`xml::MAX_DEPTH`].
mod xml {
    use std::ops::Range;

    /// Elements nested deeper than this are refused (urdf-rs recurses on the
    /// nesting and would overflow the stack; URDFs nest about 5 deep).
    pub(super) const MAX_DEPTH: usize = 64;
    /// Most attributes one element may carry (URDF elements have a handful;
    /// the duplicate check is linear in them).
    pub(super) const MAX_ATTRIBUTES: usize = 64;

    /// An element of the document.
    #[derive(Debug)]
    pub(super) struct Element<'t> {
        /// Its name as written (`link`, `xacro:property`).
        pub(super) name: &'t str,
        /// Its attributes in order, values with the XML entities decoded.
        pub(super) attributes: Vec<(&'t str, String)>,
        /// The 1-based line of its start tag.
        pub(super) line: usize,
        /// Its child elements in order.
        pub(super) children: Vec<Element<'t>>,
        /// Its bytes in the text, from `<` to the end of its end tag.
        pub(super) span: Range<usize>,
        /// The line of the first text (not white space; CDATA included) directly inside it.
        pub(super) text_line: Option<usize>,
    }

    impl<'t> Element<'t> {
        /// The value of an attribute.
        pub(super) fn attribute(&self, name: &str) -> Option<&str> {
            self.attributes
                .iter()
                .find(|(key, _)| *key == name)
                .map(|(_, value)| value.as_str())
        }

        /// The child elements called `name`.
        pub(super) fn children_named<'s, 'n>(&'s self, name: &'n str) -> impl Iterator<Item = &'s Element<'t>> {
            self.children.iter().filter(move |child| child.name == name)
        }
    }

    /// Byte offsets → 1-based lines.
    struct Lines(Vec<usize>);

    impl Lines {
        fn new(text: &str) -> Self {
            Lines(
                text.bytes()
                    .enumerate()
                    .filter(|(_, byte)| *byte == b'\n')
                    .map(|(offset, _)| offset)
                    .collect(),
            )
        }

        fn of(&self, offset: usize) -> usize {
            self.0.partition_point(|&newline| newline < offset) + 1
        }
    }

    fn find(bytes: &[u8], from: usize, needle: &[u8]) -> Option<usize> {
        bytes
            .get(from..)?
            .windows(needle.len())
            .position(|window| window == needle)
            .map(|offset| offset + from)
    }

    fn is_delimiter(byte: u8) -> bool {
        byte.is_ascii_whitespace() || matches!(byte, b'>' | b'/' | b'<' | b'"' | b'\'' | b'=')
    }

    /// Whether `name` is an XML name (simplified: non-ASCII characters are allowed anywhere).
    fn is_name(name: &str) -> bool {
        let mut chars = name.chars();
        chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_' || c == ':' || !c.is_ascii())
            && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | ':' | '-' | '.') || !c.is_ascii())
    }

    fn skip_whitespace(bytes: &[u8], mut at: usize) -> usize {
        while bytes.get(at).is_some_and(u8::is_ascii_whitespace) {
            at += 1;
        }
        at
    }

    /// The offset after the `>` that ends a `<!…>` declaration (quotes and `[…]` skipped).
    fn declaration_end(bytes: &[u8], from: usize) -> Option<usize> {
        let mut quote = None;
        let mut depth = 0usize;
        for (offset, &byte) in bytes.iter().enumerate().skip(from) {
            match quote {
                Some(q) if byte == q => quote = None,
                Some(_) => {}
                None => match byte {
                    b'"' | b'\'' => quote = Some(byte),
                    b'[' => depth += 1,
                    b']' => depth = depth.saturating_sub(1),
                    b'>' if depth == 0 => return Some(offset + 1),
                    _ => {}
                },
            }
        }
        None
    }

    /// Decodes the five XML entities and character references; anything else
    /// is kept as written (urdf-rs's XML parser then says what is wrong).
    fn decode(raw: &str) -> String {
        if !raw.contains('&') {
            return raw.to_string();
        }
        let mut out = String::with_capacity(raw.len());
        let mut rest = raw;
        while let Some(amp) = rest.find('&') {
            out.push_str(&rest[..amp]);
            rest = &rest[amp..];
            let decoded = rest.get(1..).and_then(|after| {
                let semi = after.find(';').filter(|&semi| semi <= 10)?;
                let c = match &after[..semi] {
                    "lt" => '<',
                    "gt" => '>',
                    "amp" => '&',
                    "quot" => '"',
                    "apos" => '\'',
                    reference => {
                        let number = reference.strip_prefix('#')?;
                        let code = match number.strip_prefix(['x', 'X']) {
                            Some(hex) => u32::from_str_radix(hex, 16).ok()?,
                            None => number.parse().ok()?,
                        };
                        char::from_u32(code)?
                    }
                };
                Some((c, semi + 2))
            });
            match decoded {
                Some((c, length)) => {
                    out.push(c);
                    rest = &rest[length..];
                }
                None => {
                    out.push('&');
                    rest = &rest[1..];
                }
            }
        }
        out.push_str(rest);
        out
    }

    /// Reads the start tag at `lt`: the element, whether it closed itself
    /// (`/>`), and the offset after the tag. The error is a message.
    fn start_tag(text: &str, lt: usize, line: usize) -> Result<(Element<'_>, bool, usize), String> {
        let bytes = text.as_bytes();
        let name_end = (lt + 1..bytes.len())
            .find(|&at| is_delimiter(bytes[at]))
            .unwrap_or(bytes.len());
        let name = &text[lt + 1..name_end];
        if name.is_empty() {
            return Err("'<' is not followed by an element name".to_string());
        }
        if !is_name(name) {
            return Err(format!("<{name}: not a valid element name"));
        }
        let mut element = Element {
            name,
            attributes: Vec::new(),
            line,
            children: Vec::new(),
            span: lt..lt,
            text_line: None,
        };
        let mut at = name_end;
        loop {
            at = skip_whitespace(bytes, at);
            match bytes.get(at) {
                None => return Err(format!("the start tag <{name}> is not closed (no '>')")),
                Some(b'>') => {
                    element.span.end = at + 1;
                    return Ok((element, false, at + 1));
                }
                Some(b'/') if bytes.get(at + 1) == Some(&b'>') => {
                    element.span.end = at + 2;
                    return Ok((element, true, at + 2));
                }
                Some(_) => {
                    let start = at;
                    while bytes.get(at).is_some_and(|&byte| !is_delimiter(byte)) {
                        at += 1;
                    }
                    let attribute = &text[start..at];
                    if attribute.is_empty() {
                        let c = text[at..].chars().next().unwrap_or(' ');
                        return Err(format!("<{name}>: unexpected '{c}' in the start tag"));
                    }
                    if !is_name(attribute) {
                        return Err(format!("<{name}>: {attribute} is not a valid attribute name"));
                    }
                    at = skip_whitespace(bytes, at);
                    if bytes.get(at) != Some(&b'=') {
                        return Err(format!(
                            "<{name}>: attribute {attribute} has no value (expected {attribute}=\"…\")"
                        ));
                    }
                    at = skip_whitespace(bytes, at + 1);
                    let quote = match bytes.get(at) {
                        Some(&quote @ (b'"' | b'\'')) => quote,
                        _ => return Err(format!("<{name}>: the value of attribute {attribute} is not in quotes")),
                    };
                    let value_end = find(bytes, at + 1, &[quote])
                        .ok_or_else(|| format!("<{name}>: the value of attribute {attribute} is never closed"))?;
                    if element.attributes.len() >= MAX_ATTRIBUTES {
                        return Err(format!(
                            "<{name}>: more than {MAX_ATTRIBUTES} attributes: not a URDF element"
                        ));
                    }
                    if element.attribute(attribute).is_some() {
                        return Err(format!("<{name}>: attribute {attribute} appears twice"));
                    }
                    element.attributes.push((attribute, decode(&text[at + 1..value_end])));
                    at = value_end + 1;
                }
            }
        }
    }

    fn attach<'t>(element: Element<'t>, open: &mut [Element<'t>], root: &mut Option<Element<'t>>) {
        match open.last_mut() {
            Some(parent) => parent.children.push(element),
            None => *root = Some(element),
        }
    }

    /// Reads `text` into its root element. The error is a message starting
    /// `line N: `.
    pub(super) fn parse(text: &str) -> Result<Element<'_>, String> {
        let bytes = text.as_bytes();
        let lines = Lines::new(text);
        let at = |offset: usize, message: &str| format!("line {}: {message}", lines.of(offset));
        let mut pos = if text.starts_with('\u{feff}') { 3 } else { 0 };
        let mut open: Vec<Element<'_>> = Vec::new();
        let mut root: Option<Element<'_>> = None;
        while pos < bytes.len() {
            let lt = find(bytes, pos, b"<").unwrap_or(bytes.len());
            if let Some(offset) = text[pos..lt].find(|c: char| !c.is_whitespace()) {
                match open.last_mut() {
                    None => return Err(at(pos + offset, "text outside the root element")),
                    Some(parent) => {
                        parent.text_line.get_or_insert(lines.of(pos + offset));
                    }
                }
            }
            if lt == bytes.len() {
                break;
            }
            let rest = &bytes[lt..];
            if rest.starts_with(b"<!--") {
                pos = find(bytes, lt + 4, b"-->").ok_or_else(|| at(lt, "comment is not closed (no -->)"))? + 3;
            } else if rest.starts_with(b"<![CDATA[") {
                match open.last_mut() {
                    None => return Err(at(lt, "CDATA outside the root element")),
                    Some(parent) => {
                        parent.text_line.get_or_insert(lines.of(lt));
                    }
                }
                pos = find(bytes, lt + 9, b"]]>").ok_or_else(|| at(lt, "CDATA section is not closed (no ]]>)"))? + 3;
            } else if rest.starts_with(b"<?") {
                pos = find(bytes, lt + 2, b"?>")
                    .ok_or_else(|| at(lt, "processing instruction is not closed (no ?>)"))?
                    + 2;
            } else if rest.starts_with(b"<!") {
                if !open.is_empty() || root.is_some() {
                    return Err(at(lt, "a <!…> declaration inside or after the root element"));
                }
                pos = declaration_end(bytes, lt + 2)
                    .ok_or_else(|| at(lt, "a <!…> declaration is not closed (no '>')"))?;
            } else if rest.starts_with(b"</") {
                let name_end = (lt + 2..bytes.len())
                    .find(|&offset| is_delimiter(bytes[offset]))
                    .unwrap_or(bytes.len());
                let name = &text[lt + 2..name_end];
                let gt = skip_whitespace(bytes, name_end);
                if bytes.get(gt) != Some(&b'>') {
                    return Err(at(lt, &format!("the end tag </{name} is not closed by '>'")));
                }
                let Some(mut element) = open.pop() else {
                    return Err(at(lt, &format!("end tag </{name}> without a start tag")));
                };
                if element.name != name {
                    return Err(at(
                        lt,
                        &format!(
                            "end tag </{name}> does not close <{}> (opened at line {})",
                            element.name, element.line
                        ),
                    ));
                }
                element.span.end = gt + 1;
                pos = gt + 1;
                attach(element, &mut open, &mut root);
            } else {
                if open.is_empty()
                    && let Some(first) = &root
                {
                    return Err(at(
                        lt,
                        &format!("a second root element after <{}> (line {})", first.name, first.line),
                    ));
                }
                if open.len() >= MAX_DEPTH {
                    return Err(at(lt, &format!("elements are nested more than {MAX_DEPTH} deep")));
                }
                let (element, closed, end) = start_tag(text, lt, lines.of(lt)).map_err(|message| at(lt, &message))?;
                pos = end;
                if closed {
                    attach(element, &mut open, &mut root);
                } else {
                    open.push(element);
                }
            }
        }
        if let Some(element) = open.last() {
            return Err(format!("line {}: <{}> is never closed", element.line, element.name));
        }
        root.ok_or_else(|| "no XML element in the file".to_string())
    }
}

/// Where the elements of a URDF are, for messages.
#[derive(Debug, Default)]
struct Locations {
    /// `(owner, element path)` → 1-based line. The owner is `link 'a'`,
    /// `joint 'j'` or `material 'm'`; the path e.g. `collision 2 geometry`,
    /// `origin`, or "" for the owner's own element.
    lines: HashMap<(String, String), usize>,
}

impl Locations {
    fn record(&mut self, owner: &str, path: &str, line: usize) {
        self.lines.entry((owner.to_string(), path.to_string())).or_insert(line);
    }

    /// `line N: ` of the element at `path` of `owner` (or of its nearest
    /// recorded ancestor); "" if not known.
    fn at(&self, owner: &str, path: &str) -> String {
        let mut path = path;
        loop {
            if let Some(line) = self.lines.get(&(owner.to_string(), path.to_string())) {
                return format!("line {line}: ");
            }
            if path.is_empty() {
                return String::new();
            }
            path = path.rfind(' ').map_or("", |space| &path[..space]);
        }
    }
}

/// URDF joint types.
const JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// The check of a URDF's elements and numbers, before urdf-rs reads it.
#[derive(Debug, Default)]
struct Scan {
    /// The URDF version, (major, minor); 1.0 if not given or malformed, like urdf-rs.
    version: (u32, u32),
    locations: Locations,
    /// Link and joint owners (`link 'a'`) → the line that defines them.
    defined: HashMap<String, usize>,
    /// Byte ranges of elements to blank out before urdf-rs reads the text.
    drop: Vec<Range<usize>>,
    /// Link name → why its inertia is not physical (`line N: link 'a': inertial inertia …`).
    inertia_problems: HashMap<String, String>,
}

impl Scan {
    /// Checks the document whose root is `root`.
    fn of(root: &xml::Element<'_>) -> std::result::Result<Scan, String> {
        if root.name != "robot" {
            return Err(format!(
                "line {}: the root element is <{}>, not <robot>: not a URDF",
                root.line, root.name
            ));
        }
        let version = root
            .attribute("version")
            .and_then(|v| {
                let (major, minor) = v.trim().split_once('.')?;
                Some((major.parse().ok()?, minor.parse().ok()?))
            })
            .unwrap_or((1, 0));
        let mut scan = Scan {
            version,
            ..Scan::default()
        };
        for child in &root.children {
            match child.name {
                "link" => scan.link(child)?,
                "joint" => scan.joint(child)?,
                "material" => {
                    let owner = scan.owner("material", child, false)?;
                    scan.material(&owner, "", child)?;
                }
                _ => {}
            }
        }
        Ok(scan)
    }

    /// The owner string (`link 'a'`) of a named element; links and joints must be unique.
    fn owner(&mut self, kind: &str, element: &xml::Element<'_>, unique: bool) -> std::result::Result<String, String> {
        let name = match element.attribute("name") {
            None => return Err(format!("line {}: <{kind}> has no name attribute", element.line)),
            Some("") => return Err(format!("line {}: <{kind}> has an empty name", element.line)),
            Some(name) => name,
        };
        let owner = format!("{kind} '{name}'");
        if unique {
            if let Some(first) = self.defined.get(&owner) {
                return Err(format!(
                    "line {}: {owner} is defined twice (first at line {first}); names must be unique",
                    element.line
                ));
            }
            self.defined.insert(owner.clone(), element.line);
        }
        self.locations.record(&owner, "", element.line);
        Ok(owner)
    }

    /// The one child `name` of `parent` (at `path` of `owner`), if any; two are an error.
    fn single<'e, 't>(
        &mut self,
        owner: &str,
        path: &str,
        parent: &'e xml::Element<'t>,
        name: &str,
    ) -> std::result::Result<Option<&'e xml::Element<'t>>, String> {
        let mut found = parent.children_named(name);
        let Some(first) = found.next() else {
            return Ok(None);
        };
        if let Some(second) = found.next() {
            return Err(fault_element(
                second.line,
                owner,
                &join(path, name),
                format!("appears twice (first at line {}); URDF allows one", first.line),
            ));
        }
        self.locations.record(owner, &join(path, name), first.line);
        Ok(Some(first))
    }

    /// Like [`Scan::single`], but the child must be there.
    fn required<'e, 't>(
        &mut self,
        owner: &str,
        path: &str,
        parent: &'e xml::Element<'t>,
        name: &str,
    ) -> std::result::Result<&'e xml::Element<'t>, String> {
        self.single(owner, path, parent, name)?
            .ok_or_else(|| fault_element(parent.line, owner, path, format!("has no <{name}>")))
    }

    /// The `count` numbers of attribute `name` of `element` (at `path` of
    /// `owner`), each within `bounds` unless `bounds` is `None`; `None` if
    /// the attribute is absent and not `required`.
    #[allow(clippy::too_many_arguments)]
    fn numbers(
        &self,
        owner: &str,
        path: &str,
        element: &xml::Element<'_>,
        name: &str,
        count: usize,
        required: bool,
        bounds: Option<Bounds>,
    ) -> std::result::Result<Option<Vec<f64>>, String> {
        let field = join(path, name);
        let expected = if count == 1 {
            "a number".to_string()
        } else {
            format!("{count} numbers")
        };
        let Some(text) = element.attribute(name) else {
            if required {
                return Err(fault(
                    element.line,
                    owner,
                    &field,
                    format!("missing (expected {expected})"),
                ));
            }
            return Ok(None);
        };
        let mut values = Vec::with_capacity(count);
        for token in text.split_whitespace() {
            match token.parse::<f64>() {
                Ok(value) => values.push(value),
                Err(_) => {
                    return Err(fault(
                        element.line,
                        owner,
                        &field,
                        format!("{} is not a number", quoted(token)),
                    ));
                }
            }
        }
        if values.len() != count {
            return Err(fault(
                element.line,
                owner,
                &field,
                format!("expected {expected}, found {} in {}", values.len(), quoted(text)),
            ));
        }
        if let Some(bounds) = bounds
            && let Some(problem) = values.iter().find_map(|&value| out_of(value, bounds))
        {
            return Err(fault(element.line, owner, &field, problem));
        }
        Ok(Some(values))
    }

    /// One number within `bounds` (see [`Scan::numbers`]).
    fn scalar(
        &self,
        owner: &str,
        path: &str,
        element: &xml::Element<'_>,
        name: &str,
        required: bool,
        bounds: Bounds,
    ) -> std::result::Result<Option<f64>, String> {
        Ok(self
            .numbers(owner, path, element, name, 1, required, Some(bounds))?
            .and_then(|values| values.first().copied()))
    }

    /// A string attribute that must be present.
    fn text(&self, owner: &str, path: &str, element: &xml::Element<'_>, name: &str) -> std::result::Result<(), String> {
        match element.attribute(name) {
            Some(_) => Ok(()),
            None => Err(fault(element.line, owner, &join(path, name), "missing")),
        }
    }

    /// The `<origin>` of `parent`, if any.
    fn origin(&mut self, owner: &str, path: &str, parent: &xml::Element<'_>) -> std::result::Result<(), String> {
        let Some(origin) = self.single(owner, path, parent, "origin")? else {
            return Ok(());
        };
        let path = join(path, "origin");
        self.numbers(owner, &path, origin, "xyz", 3, false, Some(POSITION))?;
        self.numbers(owner, &path, origin, "rpy", 3, false, Some(ANGLE))?;
        if self.version >= (1, 1) && origin.attribute("quat_xyzw").is_some() {
            if origin.attribute("rpy").is_some() {
                return Err(fault_element(
                    origin.line,
                    owner,
                    &path,
                    "has both rpy and quat_xyzw; give one",
                ));
            }
            self.numbers(owner, &path, origin, "quat_xyzw", 4, false, Some(DIRECTION))?;
        }
        Ok(())
    }

    fn link(&mut self, link: &xml::Element<'_>) -> std::result::Result<(), String> {
        let owner = self.owner("link", link, true)?;
        if let Some(inertial) = self.single(&owner, "", link, "inertial")?
            && let Some(problem) = self.inertial(&owner, inertial)?
        {
            let name = link.attribute("name").unwrap_or_default().to_string();
            self.inertia_problems.insert(name, problem);
        }
        for kind in ["visual", "collision"] {
            for (index, placed) in link.children_named(kind).enumerate() {
                let path = format!("{kind} {}", index + 1);
                self.locations.record(&owner, &path, placed.line);
                self.origin(&owner, &path, placed)?;
                self.geometry(&owner, &path, placed)?;
                if kind == "visual"
                    && let Some(material) = self.single(&owner, &path, placed, "material")?
                {
                    self.text(&owner, &join(&path, "material"), material, "name")?;
                    self.material(&owner, &join(&path, "material"), material)?;
                }
            }
        }
        Ok(())
    }

    /// Checks an `<inertial>`; `Ok(Some(problem))`: its numbers are in
    /// range but no rigid body has the tensor.
    fn inertial(&mut self, owner: &str, inertial: &xml::Element<'_>) -> std::result::Result<Option<String>, String> {
        let path = "inertial";
        self.origin(owner, path, inertial)?;
        let mass = self.required(owner, path, inertial, "mass")?;
        self.scalar(owner, "inertial mass", mass, "value", true, MASS)?;
        let inertia = self.required(owner, path, inertial, "inertia")?;
        let path = "inertial inertia";
        let mut entries = [0.0; 6];
        for (entry, name) in entries.iter_mut().zip(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]) {
            let bounds = if matches!(name, "ixx" | "iyy" | "izz") {
                MOMENT
            } else {
                PRODUCT
            };
            *entry = self.scalar(owner, path, inertia, name, true, bounds)?.unwrap_or(0.0);
        }
        let [ixx, ixy, ixz, iyy, iyz, izz] = entries;
        let tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
        match inertia_problem(&tensor) {
            None => Ok(None),
            Some(InertiaProblem::Unphysical(problem)) => Ok(Some(fault_element(inertia.line, owner, path, problem))),
            Some(InertiaProblem::NoEigen(problem)) => Err(fault_element(inertia.line, owner, path, problem)),
        }
    }

    fn geometry(&mut self, owner: &str, path: &str, placed: &xml::Element<'_>) -> std::result::Result<(), String> {
        let geometry = self.required(owner, path, placed, "geometry")?;
        let path = join(path, "geometry");
        const SHAPES: &str = "box, cylinder, capsule, sphere or mesh";
        if let Some(line) = geometry.text_line {
            // urdf-rs would take the text for the name of a shape.
            return Err(fault_element(
                line,
                owner,
                &path,
                format!("holds text; it holds one shape ({SHAPES})"),
            ));
        }
        let mut shapes = geometry.children.iter();
        let Some(shape) = shapes.next() else {
            return Err(fault_element(
                geometry.line,
                owner,
                &path,
                format!("has no shape ({SHAPES})"),
            ));
        };
        if let Some(extra) = shapes.next() {
            return Err(fault_element(
                extra.line,
                owner,
                &path,
                format!("has more than one shape (<{}> and <{}>)", shape.name, extra.name),
            ));
        }
        let shape_path = join(&path, shape.name);
        self.locations.record(owner, &shape_path, shape.line);
        match shape.name {
            "box" => {
                self.numbers(owner, &shape_path, shape, "size", 3, true, Some(SIZE))?;
            }
            "cylinder" | "capsule" => {
                self.scalar(owner, &shape_path, shape, "radius", true, SIZE)?;
                self.scalar(owner, &shape_path, shape, "length", true, SIZE)?;
            }
            "sphere" => {
                self.scalar(owner, &shape_path, shape, "radius", true, SIZE)?;
            }
            "mesh" => {
                self.text(owner, &shape_path, shape, "filename")?;
                self.numbers(owner, &shape_path, shape, "scale", 3, false, None)?;
            }
            other => {
                return Err(fault_element(
                    shape.line,
                    owner,
                    &path,
                    format!("has a <{other}>, which is not a URDF shape ({SHAPES})"),
                ));
            }
        }
        Ok(())
    }

    /// A `<material>` (top-level or in a visual): its colour, and textures
    /// without a file to drop.
    fn material(&mut self, owner: &str, path: &str, material: &xml::Element<'_>) -> std::result::Result<(), String> {
        if let Some(color) = self.single(owner, path, material, "color")? {
            self.numbers(owner, &join(path, "color"), color, "rgba", 4, true, Some(COLOUR))?;
        }
        let mut kept: Option<&xml::Element<'_>> = None;
        for texture in material.children_named("texture") {
            if texture.attribute("filename").is_none() {
                // urdfdom and pinocchio accept it; urdf-rs refuses the whole file.
                self.drop.push(texture.span.clone());
            } else if let Some(first) = kept {
                return Err(fault_element(
                    texture.line,
                    owner,
                    &join(path, "texture"),
                    format!("appears twice (first at line {}); URDF allows one", first.line),
                ));
            } else {
                kept = Some(texture);
            }
        }
        Ok(())
    }

    fn joint(&mut self, joint: &xml::Element<'_>) -> std::result::Result<(), String> {
        let owner = self.owner("joint", joint, true)?;
        let kind = joint
            .attribute("type")
            .ok_or_else(|| fault(joint.line, &owner, "type", "missing"))?;
        if !JOINT_TYPES.contains(&kind) {
            return Err(fault(
                joint.line,
                &owner,
                "type",
                format!("{} is not a URDF joint type ({})", quoted(kind), JOINT_TYPES.join(", ")),
            ));
        }
        self.origin(&owner, "", joint)?;
        for end in ["parent", "child"] {
            let element = self.required(&owner, "", joint, end)?;
            self.text(&owner, end, element, "link")?;
        }
        if let Some(axis) = self.single(&owner, "", joint, "axis")? {
            self.numbers(&owner, "axis", axis, "xyz", 3, true, Some(DIRECTION))?;
        }
        self.limit(&owner, kind, joint)?;
        if let Some(mimic) = self.single(&owner, "", joint, "mimic")? {
            self.text(&owner, "mimic", mimic, "joint")?;
            for name in ["multiplier", "offset"] {
                self.numbers(&owner, "mimic", mimic, name, 1, false, None)?;
            }
        }
        // Read by urdf-rs, not used by basecal: only well-formed numbers.
        for (element, names, required) in [
            ("calibration", &["rising", "falling"][..], ""),
            ("dynamics", &["damping", "friction"][..], ""),
            (
                "safety_controller",
                &["soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"][..],
                "k_velocity",
            ),
        ] {
            if let Some(child) = self.single(&owner, "", joint, element)? {
                for &name in names {
                    self.numbers(&owner, element, child, name, 1, name == required, None)?;
                }
            }
        }
        Ok(())
    }

    /// The `<limit>` of a joint of type `kind`.
    fn limit(&mut self, owner: &str, kind: &str, joint: &xml::Element<'_>) -> std::result::Result<(), String> {
        let bounded = matches!(kind, "revolute" | "prismatic");
        let Some(limit) = self.single(owner, "", joint, "limit")? else {
            if bounded {
                return Err(fault_element(
                    joint.line,
                    owner,
                    "",
                    format!(
                        "is {kind} but has no <limit> (URDF requires one on revolute and prismatic joints; \
                         use a continuous joint for an unlimited rotation)"
                    ),
                ));
            }
            return Ok(());
        };
        // URDF 1.2 makes velocity optional (omitted limits are infinite).
        let before_1_2 = self.version < (1, 2);
        if !(bounded || kind == "continuous") {
            // Not used by basecal: only well-formed numbers.
            for name in ["lower", "upper", "effort", "velocity"] {
                self.numbers(owner, "limit", limit, name, 1, name == "velocity" && before_1_2, None)?;
            }
            return Ok(());
        }
        let position = if kind == "prismatic" { POSITION } else { ANGLE };
        let lower = self.scalar(owner, "limit", limit, "lower", false, position)?;
        let upper = self.scalar(owner, "limit", limit, "upper", false, position)?;
        self.scalar(owner, "limit", limit, "effort", false, EFFORT)?;
        self.scalar(owner, "limit", limit, "velocity", before_1_2, VELOCITY)?;
        if bounded {
            let (default_lower, default_upper) = if before_1_2 {
                (0.0, 0.0)
            } else {
                (f64::NEG_INFINITY, f64::INFINITY)
            };
            let (lower, upper) = (lower.unwrap_or(default_lower), upper.unwrap_or(default_upper));
            if lower > upper {
                return Err(fault(
                    limit.line,
                    owner,
                    "limit",
                    format!("lower {} > upper {}", num(lower), num(upper)),
                ));
            }
        }
        Ok(())
    }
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

/// `text` with the byte ranges `drop` blanked out: every character but line
/// breaks becomes a space, so lines and columns of the rest do not move.
fn blank<'t>(text: &'t str, drop: &[Range<usize>]) -> Cow<'t, str> {
    if drop.is_empty() {
        return Cow::Borrowed(text);
    }
    let mut ranges = drop.to_vec();
    ranges.sort_by_key(|range| range.start);
    let mut out = String::with_capacity(text.len());
    let mut done = 0;
    for range in ranges {
        if range.start < done {
            continue;
        }
        out.push_str(&text[done..range.start]);
        out.extend(
            text[range.clone()]
                .chars()
                .map(|c| if c == '\n' || c == '\r' { c } else { ' ' }),
        );
        done = range.end;
    }
    out.push_str(&text[done..]);
    Cow::Owned(out)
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
    let scan = Scan::of(&root).map_err(&fail)?;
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
pub fn chain_from_urdf(robot: &urdf_rs::Robot, tip_link: &str) -> std::result::Result<Chain, String> {
    let locations = Locations::default();
    check_references(robot, &locations)?;
    chain_at(robot, tip_link, &locations)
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

fn chain_at(robot: &urdf_rs::Robot, tip_link: &str, locations: &Locations) -> std::result::Result<Chain, String> {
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
                if joint.mimic.is_some() {
                    return Err(format!(
                        "{}{owner} is a mimic joint, which basecal does not support",
                        at("mimic")
                    ));
                }
                check_values(&joint.axis.xyz.0, DIRECTION, locations, &owner, "axis", "axis xyz")?;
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
                    check_values(&[lower], bounds, locations, &owner, "limit", "limit lower")?;
                }
                if upper != f64::INFINITY {
                    check_values(&[upper], bounds, locations, &owner, "limit", "limit upper")?;
                }
                if lower > upper {
                    return Err(format!(
                        "{}{owner} has limits lower {} > upper {}",
                        at("limit"),
                        num(lower),
                        num(upper)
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

#[cfg(test)]
mod tests {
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
                xml::parse(text).unwrap_err().split(" (").next(),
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
            chain_from_urdf(&urdf_rs::read_from_string(&text(origin, limit)).unwrap(), "tip")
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
