//! Scene files (`scenes/*.toml`): the one boundary for the twin's input.
//! Strict: unknown keys are errors naming file, line and key. Every key, its
//! unit and its default is documented here and in `scenes/README.md`.
//! Degrees appear only in keys ending in `_deg` and are converted at load.
//! The tables have their own modules (`simulation`, `robots`, `stand` with
//! the cup and needle, `sensors`, `contacts`), re-exported here; this module
//! holds the file as a whole, the validated [`Scene`] and its limits.

mod contacts;
mod robots;
mod sensors;
mod simulation;
mod stand;

pub use contacts::*;
pub use robots::*;
pub use sensors::*;
pub use simulation::*;
pub use stand::*;

use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::{Error, Result, show_number};
use crate::pose::{Pose, pose_from_xyz_rpy};
use crate::robot::urdf::{RobotModel, load_chain, note_inertia_problems};
use crate::robot::{Chain, KinematicCorrection};
use crate::stand::compliance::{RodCompliance, StandCompliance};
use crate::stand::{CupReading, RailBow, StandChain, StandGeometry};

/// A pose in a scene file: translation and RPY in radians or degrees (one of them).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenePose {
    /// Translation, m (default 0).
    #[serde(default)]
    pub xyz_m: [f64; 3],
    /// `[roll, pitch, yaw]`, rad.
    pub rpy_rad: Option<[f64; 3]>,
    /// `[roll, pitch, yaw]`, degrees.
    pub rpy_deg: Option<[f64; 3]>,
}

/// Largest 1σ a scene's sensor model or a readings file may state, m or rad
/// (defined here, used by `readings` too: `scene` does not import `readings`).
pub const MAX_SIGMA: f64 = 0.1;

/// `[design]`: what the no-physics predictions assume (`--fast` sweeps,
/// `basecal budget`, `basecal design`) and the targets `basecal design` checks.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DesignFile {
    /// Seating error of the needle in the cup, 1σ per axis, m (default 2e-5,
    /// the solver's default seating repeatability). Fast sweeps draw it from
    /// a Gaussian; the solver weights use it.
    pub seating_sigma_m: f64,
    /// Accuracy target: predicted RMS `e_tran` at most this, m (default: none).
    pub target_e_tran_m: Option<f64>,
    /// Accuracy target: predicted RMS `e_rot` at most this, rad (default: none).
    pub target_e_rot_rad: Option<f64>,
    /// Smallest allowed singular value of the tip position Jacobian at a
    /// contact pose, m/rad (m/m for prismatic joints) (default 0.05).
    pub min_singular_value_m: f64,
    /// Smallest allowed distance of every joint from its limits at a contact
    /// pose, rad or m (default 0.02).
    pub min_joint_margin: f64,
    /// Needle tilts `basecal plan` offers besides the untilted needle: ± this
    /// about the stand's x and about its y, degrees (default 0: untilted only).
    pub plan_needle_tilt_deg: f64,
}

impl Default for DesignFile {
    fn default() -> Self {
        DesignFile {
            seating_sigma_m: 2e-5,
            target_e_tran_m: None,
            target_e_rot_rad: None,
            min_singular_value_m: 0.05,
            min_joint_margin: 0.02,
            plan_needle_tilt_deg: 0.0,
        }
    }
}

/// A scene file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name (default: the file stem).
    pub name: Option<String>,
    /// Seed of every random draw (default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The reference robot.
    pub reference: String,
    /// Distance of each taught point from the true seat point, perpendicular
    /// to the cup axis, in a seeded random direction, m (default 0).
    #[serde(default)]
    pub teaching_error_m: f64,
    /// Integration and controller timing.
    #[serde(default)]
    pub simulation: SimulationFile,
    /// The robots.
    pub robots: Vec<RobotFile>,
    /// The stand.
    pub stand: StandFile,
    /// The needle (both robots alike).
    #[serde(default)]
    pub needle: NeedleFile,
    /// Sensor models.
    #[serde(default)]
    pub sensors: SensorsFile,
    /// The contact plan, in order.
    pub contacts: Vec<ContactFile>,
    /// Design-study assumptions and targets.
    #[serde(default)]
    pub design: DesignFile,
}

fn default_seed() -> u64 {
    1
}

/// A validated scene, in SI units.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file it came from.
    pub path: PathBuf,
    /// Scene name.
    pub name: String,
    /// Seed.
    pub seed: u64,
    /// Index of the reference robot.
    pub reference: usize,
    /// Teaching error magnitude, m.
    pub teaching_error_m: f64,
    /// Simulation parameters.
    pub simulation: SimulationFile,
    /// Robots.
    pub robots: Vec<SceneRobot>,
    /// Stand geometry (offsets) as the readings give it: nominal.
    pub stand: StandGeometry,
    /// The stand as built: what the physics builds.
    pub stand_as_built: StandGeometry,
    /// The rod is this much longer than its sensor reads, m.
    pub rod_length_zero_m: f64,
    /// The laser reads `slide · cos(laser_cosine_error_rad)`.
    pub laser_cosine_error_rad: f64,
    /// The pivot axis as built: `[about x, about y]` from the stand's z, rad.
    pub pivot_tilt_rad: [f64; 2],
    /// The rail as built: its bow at mid-travel `[lateral, vertical]`, m.
    pub rail_bow_m: [f64; 2],
    /// The locked stand's compliance as built (rod, pivot bearing, table carriage; default rigid).
    pub stand_compliance: StandCompliance,
    /// True pose of the stand.
    pub world_from_stand: Pose,
    /// Rail travel, m.
    pub rail_travel_m: [f64; 2],
    /// Rod length range, m.
    pub rod_length_range_m: [f64; 2],
    /// Rod angle range, rad.
    pub rod_angle_range_rad: [f64; 2],
    /// Cups: half-angle (rad), rim radius (m), friction, segments.
    pub cup: CupFile,
    /// Cone half-angle, rad.
    pub cup_half_angle_rad: f64,
    /// Needle.
    pub needle: NeedleFile,
    /// Sensor models.
    pub sensors: SensorsFile,
    /// The plan.
    pub contacts: Vec<PlannedContact>,
    /// Design-study assumptions and targets.
    pub design: DesignFile,
}

impl Scene {
    /// What the scene's cup cannot do, in words: a cup whose friction is at
    /// least cot(half angle) cannot slide a ball pressed along its axis down
    /// its wall (the press's push along the wall is at most what friction
    /// holds), so the ball rests where it first touches, and another time
    /// step or approach gives another rest. Empty for any other cup.
    pub fn cup_notes(&self) -> Vec<String> {
        let holding_friction = 1.0 / self.cup_half_angle_rad.tan();
        if !self.friction_holds_without_pull() {
            return Vec::new();
        }
        let (friction, key) = self.holding_friction();
        vec![format!(
            "{key} {friction} is at least cot(stand.cup.half_angle_deg {}) = {:.3}: a ball pressed along \
             the cup axis cannot slide down the cup wall, so it rests where it first touches and the cup does \
             not centre it; another time step or approach gives another rest (below {:.3} it slides)",
            self.cup.half_angle_deg, holding_friction, holding_friction
        )]
    }

    /// The largest pull across the cup axis, N, that still lets the cup
    /// centre a ball pressed along the axis by `press_force_n`: a ball on
    /// the cone's wall (half angle α, friction μ), pressed by F and pulled
    /// outward by L, slides down the wall while `F·cos α − L·sin α >
    /// μ·(F·sin α + L·cos α)`, so friction holds it off its seat point once
    /// `L ≥ F·(cos α − μ·sin α)/(sin α + μ·cos α) = F·cot(α + atan μ)`.
    /// `None` where friction holds a ball with no pull at all (μ ≥ cot α;
    /// [`Scene::cup_notes`]).
    /// 18.1 N for `ur5e-scara-6m` (45°, μ 0.05, 20 N), where the twin's
    /// balls seated within 0.35 µm at 17 500 N/m of lateral stiffness and 1
    /// mm of teaching error (a 17.5 N pull) and rested up to 31 µm off at
    /// 18 500 (028d214, docs/validation.md).
    pub fn centring_pull_limit_n(&self, press_force_n: f64) -> Option<f64> {
        if self.friction_holds_without_pull() {
            return None;
        }
        let (sin, cos) = self.cup_half_angle_rad.sin_cos();
        let friction = self.holding_friction().0;
        Some(press_force_n * (cos - friction * sin) / (sin + friction * cos))
    }

    /// What the force-mode press of robot `robot` pulls across the cup axis
    /// at the seat point, N: its lateral spring stretched by the teaching
    /// error (`lateral_stiffness_n_per_m · teaching_error_m`, towards the
    /// taught point). `None` for a position press (its servos' pull is not
    /// a spring the scene states).
    pub fn seat_pull_n(&self, robot: usize) -> Option<f64> {
        let press = &self.robots[robot].press;
        (press.mode == PressMode::Force).then_some(press.lateral_stiffness_n_per_m * self.teaching_error_m)
    }

    /// Whether the cup's holding friction ([`Scene::holding_friction`]) is
    /// at least cot(half angle) (within 1e-12): a ball pressed along the
    /// axis cannot slide down its wall.
    pub fn friction_holds_without_pull(&self) -> bool {
        self.holding_friction().0 + 1e-12 >= 1.0 / self.cup_half_angle_rad.tan()
    }

    /// The friction that holds a ball where it comes to rest, and its key:
    /// `stand.cup.static_friction` where it exceeds `stand.cup.friction`
    /// (a ball that slows sticks), else `stand.cup.friction`.
    pub fn holding_friction(&self) -> (f64, &'static str) {
        let stick = self.cup.static_friction();
        if stick > self.cup.friction {
            (stick, "stand.cup.static_friction")
        } else {
            (self.cup.friction, "stand.cup.friction")
        }
    }

    /// Every file the scene was read from: the scene and each robot's URDF
    /// (what a command's outputs must not be, [`crate::output::check_paths`]).
    pub fn input_files(&self) -> Vec<&Path> {
        let mut files = vec![self.path.as_path()];
        files.extend(self.robots.iter().map(|r| r.nominal.urdf_path.as_path()));
        files
    }

    /// The physical stand coordinates `[slide, angle, length]` at which the
    /// as-built stand's sensors (before their noise models) read `sensed`:
    /// the laser reads `slide · cos(laser_cosine_error_rad)`, the rod's
    /// sensor `length − rod_length_zero_m`.
    pub fn physical_stand(&self, sensed: [f64; 3]) -> [f64; 3] {
        [
            sensed[0] / self.laser_cosine_error_rad.cos(),
            sensed[1],
            sensed[2] + self.rod_length_zero_m,
        ]
    }

    /// The direction the needle points out of the cup (from the tip up its
    /// shank) for a contact, in `robot`'s base frame: the cup axis, tilted by
    /// the contact's `needle_tilt_rad`.
    pub fn needle_axis_base(&self, robot: usize, planned: &PlannedContact) -> Vector3<f64> {
        let tilt = tilt_rotation(planned.needle_tilt_rad);
        self.base_from_stand(robot).rotation * (tilt * Vector3::z())
    }

    /// `base_from_stand` of `robot`: where the stand truly is in its base frame.
    pub fn base_from_stand(&self, robot: usize) -> Pose {
        self.robots[robot].world_from_base.inverse() * self.world_from_stand
    }

    /// The seat point of a reading on the stand as drawn (`stand`, pivot
    /// vertical), m, and the cup axis (out of the cup), both in `robot`'s
    /// base frame: where the fast studies, the design check and the plan put
    /// the needle.
    pub fn seat_in_base(&self, robot: usize, reading: &CupReading) -> (Vector3<f64>, Vector3<f64>) {
        let base_from_stand = self.base_from_stand(robot);
        let seat = self.stand.seat_point_in(&base_from_stand, reading, None);
        (seat, base_from_stand.rotation * Vector3::z())
    }

    /// Builds the stand exactly as drawn: every `[stand.as_built]` error off.
    pub fn build_stand_as_drawn(&mut self) {
        self.stand_as_built = self.stand;
        self.rod_length_zero_m = 0.0;
        self.laser_cosine_error_rad = 0.0;
        self.pivot_tilt_rad = [0.0; 2];
        self.rail_bow_m = [0.0; 2];
        self.stand_compliance = StandCompliance::default();
    }

    /// Builds the stand as `other` builds it (every `[stand.as_built]` value).
    pub fn build_stand_as(&mut self, other: &Scene) {
        self.stand_as_built = other.stand_as_built;
        self.rod_length_zero_m = other.rod_length_zero_m;
        self.laser_cosine_error_rad = other.laser_cosine_error_rad;
        self.pivot_tilt_rad = other.pivot_tilt_rad;
        self.rail_bow_m = other.rail_bow_m;
        self.stand_compliance = other.stand_compliance;
    }

    /// The scene with every robot's inertias that no rigid body has repaired
    /// as `robots[i].balance_inertia = true` would: for the checks that pose
    /// the arms (design's and plan's overlap tests, the stand-move
    /// rehearsal), which test where an arm is, not how its masses move it.
    pub fn with_balanced_inertias(&self) -> Scene {
        let mut scene = self.clone();
        for robot in &mut scene.robots {
            robot.nominal.balance_inertias();
        }
        scene
    }

    /// Whether a robot's URDF has a link inertia no rigid body has (not repaired).
    pub fn has_unphysical_inertias(&self) -> bool {
        self.robots
            .iter()
            .any(|r| r.nominal.links.values().any(|l| l.inertia_problem.is_some()))
    }

    /// The as-built pivot's rotation from the stand frame (`Ry(y)·Rx(x)`).
    pub fn pivot_tilt(&self) -> UnitQuaternion<f64> {
        tilt_rotation(self.pivot_tilt_rad)
    }

    /// The as-built rail's bow over the rail travel.
    pub fn rail_bow(&self) -> RailBow {
        RailBow {
            bow_m: self.rail_bow_m,
            travel_m: self.rail_travel_m,
        }
    }

    /// The seat point of a cup on the stand as built, at physical stand
    /// coordinates (see [`Scene::physical_stand`]), in the frame of
    /// `frame_from_stand` (the world, or a robot's base), m: the as-built
    /// offsets, the rod turning about the tilted pivot, the table carried by
    /// the bowed rail.
    pub fn physical_seat_point_in(&self, frame_from_stand: &Pose, physical: &CupReading) -> Vector3<f64> {
        let in_stand = self.stand_chain().seat_point(physical);
        frame_from_stand.transform_point(&in_stand.into()).coords
    }

    /// The stand as built as a chain of bodies ([`StandChain`]): the
    /// as-built seat point and the physics' stand both take their poses from it.
    pub fn stand_chain(&self) -> StandChain {
        StandChain {
            geometry: self.stand_as_built,
            pivot_tilt: self.pivot_tilt(),
            rail_bow: self.rail_bow(),
        }
    }

    /// What the as-built stand's sensors read (before their noise models) at
    /// physical coordinates `[slide, angle, length]`: the inverse of
    /// [`Scene::physical_stand`].
    pub fn sensed_stand(&self, physical: [f64; 3]) -> [f64; 3] {
        [
            physical[0] * self.laser_cosine_error_rad.cos(),
            physical[1],
            physical[2] - self.rod_length_zero_m,
        ]
    }
}

struct Located<'a> {
    path: &'a Path,
}

impl Located<'_> {
    fn err(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        Error::invalid(self.path, key, message)
    }

    /// `value` is finite and in `[low, high]` (`unit` names the unit in the message).
    fn within(&self, key: &str, value: f64, low: f64, high: f64, unit: &str) -> Result<()> {
        if value.is_finite() && value >= low && value <= high {
            Ok(())
        } else {
            Err(self.err(
                key,
                format!(
                    "{} is outside [{}, {}]{unit}",
                    show_number(value),
                    show_number(low),
                    show_number(high)
                ),
            ))
        }
    }

    /// `value` is finite, above 0 and at most `high`.
    fn positive_up_to(&self, key: &str, value: f64, high: f64, unit: &str) -> Result<()> {
        if value.is_finite() && value > 0.0 && value <= high {
            Ok(())
        } else {
            Err(self.err(
                key,
                format!("{} is outside (0, {}]{unit}", show_number(value), show_number(high)),
            ))
        }
    }

    /// Every element within `[-bound, bound]`.
    fn all_within(&self, key: &str, values: &[f64], bound: f64, unit: &str) -> Result<()> {
        for (i, value) in values.iter().enumerate() {
            self.within(&format!("{key}[{i}]"), *value, -bound, bound, unit)?;
        }
        Ok(())
    }

    /// `count` in `[low, high]`.
    fn count(&self, key: &str, count: usize, low: usize, high: usize) -> Result<()> {
        if (low..=high).contains(&count) {
            Ok(())
        } else {
            Err(self.err(key, format!("{count} is outside [{low}, {high}]")))
        }
    }

    fn pose(&self, key: &str, pose: &ScenePose) -> Result<Pose> {
        let rpy = match (pose.rpy_rad, pose.rpy_deg) {
            (Some(_), Some(_)) => return Err(self.err(key, "give rpy_rad or rpy_deg, not both")),
            (Some(rad), None) => rad,
            (None, Some(deg)) => deg.map(f64::to_radians),
            (None, None) => [0.0; 3],
        };
        self.all_within(&format!("{key}.xyz_m"), &pose.xyz_m, MAX_DISTANCE_M, " m")?;
        self.all_within(&format!("{key}.rpy"), &rpy, MAX_ANGLE_RAD, " rad")?;
        Ok(pose_from_xyz_rpy(pose.xyz_m, rpy))
    }

    fn range(&self, key: &str, range: [f64; 2], bound: f64, unit: &str) -> Result<()> {
        self.all_within(key, &range, bound, unit)?;
        if range[0] < range[1] {
            Ok(())
        } else {
            Err(self.err(key, format!("[{}, {}] must have min < max", range[0], range[1])))
        }
    }
}

/// Largest distance a scene may state (poses, stand travel), m.
pub const MAX_DISTANCE_M: f64 = 1000.0;
/// Largest angle a scene may state, rad.
pub const MAX_ANGLE_RAD: f64 = 4.0 * std::f64::consts::PI;
/// Largest rod angle a scene may plan or give its range, rad: a full turn
/// either way reaches every pivot pose. Readings allow twice that
/// ([`crate::readings::MAX_ROD_ANGLE_READING_RAD`]), more than the largest
/// error the angle sensor's models can add (noise, bias and resolution each
/// at most 0.1 rad, Eq. 12 at most 5 % of the angle).
pub const MAX_ROD_ANGLE_RAD: f64 = std::f64::consts::TAU;
/// Largest stand offset or as-built length error, m.
pub const MAX_OFFSET_M: f64 = 10.0;
/// Largest as-built joint zero or link length error, rad or m.
pub const MAX_AS_BUILT_ERROR: f64 = 0.1;
/// Largest rail bow (`stand.as_built.rail_bow_m`), m: a straightness error,
/// not a curved rail.
pub const MAX_RAIL_BOW_M: f64 = 0.01;

/// Reads, parses and validates a scene file.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let text = crate::files::read_text(path, crate::files::Input::Scene)?;
    let file = parse_scene(&text, path)?;
    validate(&file, path)
}

/// Parses the TOML of a scene; errors name the file, line and key.
pub fn parse_scene(text: &str, path: &Path) -> Result<SceneFile> {
    let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
    let to_error = |key: String, error: &toml::de::Error| {
        let line = error.span().map(|span| line_of(span.start)).unwrap_or(1);
        let message = error.message().trim().to_string();
        let key = if key.is_empty() || key == "." {
            String::new()
        } else {
            format!("{key}: ")
        };
        Error::invalid(path, format!("line {line}"), format!("{key}{message}"))
    };
    let deserializer = toml::de::Deserializer::parse(text).map_err(|e| to_error(String::new(), &e))?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let key = e.path().to_string();
        to_error(key, e.inner())
    })
}

/// Validates a parsed scene (URDF paths resolve against the scene's folder).
pub fn validate(file: &SceneFile, path: &Path) -> Result<Scene> {
    validate_with(file, path, PlanRanges::Check)
}

/// Whether validation rejects planned contacts outside the stand's ranges.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanRanges {
    /// A contact outside the rail travel, rod angle or rod length range is an error.
    Check,
    /// Accept them (`basecal design` reports them as a failed check; the twin still refuses them).
    Accept,
}

/// [`validate`], optionally accepting planned contacts outside the stand's ranges.
///
/// Every number is finite and within the range scenes/README.md states, or
/// an error naming the key and the range.
pub fn validate_with(file: &SceneFile, path: &Path, ranges: PlanRanges) -> Result<Scene> {
    let at = Located { path };
    validate_simulation(&at, &file.simulation)?;
    at.within("teaching_error_m", file.teaching_error_m, 0.0, 0.1, " m")?;
    if file.robots.len() < 2 {
        return Err(at.err("robots", "at least two robots are needed"));
    }
    at.count("robots", file.robots.len(), 2, MAX_ROBOTS)?;
    let folder = path.parent().unwrap_or(Path::new("."));
    let mut robots: Vec<SceneRobot> = Vec::with_capacity(file.robots.len());
    for (i, robot) in file.robots.iter().enumerate() {
        if robots.iter().any(|r| r.name == robot.name) {
            return Err(at.err(format!("robots[{i}].name"), format!("'{}' is used twice", robot.name)));
        }
        robots.push(validate_robot(&at, i, robot, folder)?);
    }
    if file.simulation.press_force_n <= 0.0
        && let Some(i) = robots.iter().position(|r| r.press.mode == PressMode::Force)
    {
        return Err(at.err(
            "simulation.press_force_n",
            format!(
                "0 N, but robots[{i}] presses in force mode, which needs a force to press with \
                 (or set its press.mode = \"position\")"
            ),
        ));
    }
    let reference = robots
        .iter()
        .position(|r| r.name == file.reference)
        .ok_or_else(|| at.err("reference", format!("'{}' is not one of the robots", file.reference)))?;
    let stand = validate_stand(&at, &file.stand)?;
    at.positive_up_to("needle.tip_radius_m", file.needle.tip_radius_m, 0.05, " m")?;
    if file.needle.tip_radius_m >= stand.cup.rim_radius_m {
        return Err(at.err("needle.tip_radius_m", "the needle tip must be smaller than the cup rim"));
    }
    validate_sensors(&at, &file.sensors)?;
    validate_design(&at, &file.design)?;
    at.count("contacts", file.contacts.len(), 0, MAX_CONTACTS)?;
    let contacts = file
        .contacts
        .iter()
        .enumerate()
        .map(|(i, contact)| validate_contact(&at, i, contact, &robots, &stand, ranges))
        .collect::<Result<Vec<_>>>()?;
    for (index, robot) in robots.iter().enumerate() {
        if contacts.iter().filter(|c| c.robot == index).count() < 2 {
            return Err(at.err("contacts", format!("robot '{}' needs at least 2 contacts", robot.name)));
        }
    }
    check_episode_bound(&at, &file.simulation, robots.len(), contacts.len())?;

    Ok(Scene {
        path: path.to_path_buf(),
        name: file.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        }),
        seed: file.seed,
        reference,
        teaching_error_m: file.teaching_error_m,
        simulation: file.simulation,
        robots,
        stand: stand.geometry,
        stand_as_built: stand.as_built,
        rod_length_zero_m: file.stand.as_built.rod_length_zero_m,
        laser_cosine_error_rad: file.stand.as_built.laser_cosine_error_rad,
        pivot_tilt_rad: file.stand.as_built.pivot_tilt_rad,
        rail_bow_m: file.stand.as_built.rail_bow_m,
        stand_compliance: stand.compliance,
        world_from_stand: stand.world_from_stand,
        rail_travel_m: file.stand.rail_travel_m,
        rod_length_range_m: file.stand.rod_length_range_m,
        rod_angle_range_rad: stand.rod_angle_range_rad,
        cup: stand.cup,
        cup_half_angle_rad: stand.cup.half_angle_deg.to_radians(),
        needle: file.needle,
        sensors: file.sensors,
        contacts,
        design: file.design,
    })
}

/// Most robots a scene may hold.
pub const MAX_ROBOTS: usize = 16;
/// Most contacts a scene may plan.
pub const MAX_CONTACTS: usize = 1000;
/// Most triangles around a cup's cone.
pub const MAX_CUP_SEGMENTS: usize = 512;

fn validate_design(at: &Located, design: &DesignFile) -> Result<()> {
    at.within("design.seating_sigma_m", design.seating_sigma_m, 0.0, 0.01, " m")?;
    at.within(
        "design.plan_needle_tilt_deg",
        design.plan_needle_tilt_deg,
        0.0,
        MAX_NEEDLE_TILT_DEG,
        "°",
    )?;
    at.within(
        "design.min_singular_value_m",
        design.min_singular_value_m,
        0.0,
        10.0,
        " m/rad",
    )?;
    at.within(
        "design.min_joint_margin",
        design.min_joint_margin,
        0.0,
        1.0,
        " rad or m",
    )?;
    if let Some(target) = design.target_e_tran_m {
        at.positive_up_to("design.target_e_tran_m", target, 1.0, " m")?;
    }
    if let Some(target) = design.target_e_rot_rad {
        at.positive_up_to("design.target_e_rot_rad", target, 1.0, " rad")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::SimulationFile;

    /// Stand moves are integrated in substeps no longer than `dt_s`.
    #[test]
    fn stand_moves_take_substeps_no_longer_than_a_contact_step() {
        let with = |free: Option<f64>| SimulationFile {
            free_motion_dt_s: free,
            ..SimulationFile::default()
        };
        let cases = [
            (None, 0.004, 4),
            (Some(0.01), 0.01, 10),
            (Some(0.0025), 0.0025, 3),
            (Some(0.001), 0.001, 1),
        ];
        for (free, dt_s, substeps) in cases {
            let sim = with(free);
            assert!((sim.free_motion_dt_s() - dt_s).abs() < 1e-15, "{free:?}");
            assert_eq!(sim.stand_move_substeps(), substeps, "{free:?}");
        }
    }
}
