//! The bounded pre-check of a URDF text, before urdf-rs reads it: a small
//! XML reader ([`xml`]), the check of every element and number against the
//! ranges of the [module documentation](super) ([`Scan`]), the elements to
//! blank out ([`blank`]), and the one-line messages that name the line, the
//! owner, the element and the problem.

use crate::problem::{Problem, problem};
use std::borrow::Cow;
use std::collections::HashMap;
use std::ops::Range;

use nalgebra::Matrix3;

use super::{InertiaProblem, inertia_problem};

/// Longest error message, in characters (a hostile name could make it huge).
const MAX_MESSAGE_CHARS: usize = 1000;

/// Relative tolerance (of the trace) of the inertia checks: rounding in the file.
pub(super) const INERTIA_TOLERANCE: f64 = 1e-6;

/// A closed (or, for sizes, left-open) range of a number read from a URDF, and its unit.
#[derive(Debug, Clone, Copy)]
pub(super) struct Bounds {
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
pub(super) const POSITION: Bounds = Bounds::closed(-100.0, 100.0, " m");
/// Angles: origins' `rpy`, revolute and continuous limits.
pub(super) const ANGLE: Bounds = Bounds::closed(-100.0, 100.0, " rad");
/// Unitless directions: `<axis xyz>`, `quat_xyzw`.
pub(super) const DIRECTION: Bounds = Bounds::closed(-1e6, 1e6, "");
/// Geometry sizes.
pub(super) const SIZE: Bounds = Bounds {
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
pub(super) fn num(value: f64) -> String {
    if value == 0.0 || (1e-4..1e6).contains(&value.abs()) || !value.is_finite() {
        // Display gives "NaN", "inf", "-inf" and the shortest round-trip decimal.
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// A computed number for a message, to 6 significant digits.
pub(super) fn num6(value: f64) -> String {
    num(format!("{value:.5e}").parse().unwrap_or(value))
}

/// Why `value` is out of `bounds`, if it is.
pub(super) fn out_of(value: f64, bounds: Bounds) -> Option<String> {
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
pub(super) fn join(path: &str, name: &str) -> String {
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
pub(super) fn one_line(message: &str) -> String {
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

pub(super) mod xml;

/// Where the elements of a URDF are, for messages.
#[derive(Debug, Default)]
pub(super) struct Locations {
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
    pub(super) fn at(&self, owner: &str, path: &str) -> String {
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
pub(super) struct Scan {
    /// The URDF version, (major, minor); 1.0 if not given or malformed, like urdf-rs.
    version: (u32, u32),
    pub(super) locations: Locations,
    /// Link and joint owners (`link 'a'`) → the line that defines them.
    defined: HashMap<String, usize>,
    /// Byte ranges of elements to blank out before urdf-rs reads the text.
    pub(super) drop: Vec<Range<usize>>,
    /// Link name → why its inertia is not physical (`line N: link 'a': inertial inertia …`).
    pub(super) inertia_problems: HashMap<String, String>,
}

impl Scan {
    /// Checks the document whose root is `root`.
    pub(super) fn of(root: &xml::Element<'_>) -> std::result::Result<Scan, Problem> {
        if root.name != "robot" {
            return Err(problem!(
                "line {}: the root element is <{}>, not <robot>: not a URDF",
                root.line,
                root.name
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

/// `text` with the byte ranges `drop` blanked out: every character but line
/// breaks becomes a space, so lines and columns of the rest do not move.
pub(super) fn blank<'t>(text: &'t str, drop: &[Range<usize>]) -> Cow<'t, str> {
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
