//! Scene files (`scenes/*.toml`): the one boundary for the twin's input.
//! Strict: unknown keys are errors naming file, line and key. Every key, its
//! unit and its default is documented here and in `scenes/README.md`.
//! Degrees appear only in keys ending in `_deg` and are converted at load.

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

/// `[simulation]`: integration and controller timing.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationFile {
    /// Physics time step, s (default 0.001).
    pub dt_s: f64,
    /// Solver substeps per contact step to start from (default 2): the
    /// settle doubles them while the wrist sensor's axial force at rest is
    /// off the press setpoint (the twin's convergence check), up to
    /// `max_solver_iterations`.
    pub solver_iterations: usize,
    /// The most solver substeps per contact step the convergence check may
    /// raise `solver_iterations` to (default 16, or `solver_iterations` if
    /// more); equal to `solver_iterations`, it forces them.
    pub max_solver_iterations: Option<usize>,
    /// Press every reading again from the same state (the arm at rest above
    /// its cup) at half the time steps (`dt_s` and the free-motion step)
    /// and keep halving until it moves less than 0.5 µrad and 0.5 µm, at
    /// most [`MAX_REFINEMENTS`] times; the finest reading stands (default
    /// false: each halving costs about twice the press before it).
    pub convergence_check: bool,
    /// Contact stiffness as a natural frequency, Hz (default 2000).
    pub contact_frequency_hz: f64,
    /// Contact damping ratio (default 5).
    pub contact_damping_ratio: f64,
    /// The needle counts as still below this tip speed, m/s (default 1e-3).
    pub settle_speed_m_per_s: f64,
    /// ... for this long, s (default 0.05).
    pub settle_time_s: f64,
    /// Longest time any controller phase may take, s (default 5).
    pub watchdog_s: f64,
    /// Height above the taught point where the descent starts, m (default 0.015).
    pub approach_height_m: f64,
    /// Descent speed along the cup axis, m/s (default 0.05).
    pub descent_speed_m_per_s: f64,
    /// Force the controller presses the needle into the cup with, N (default
    /// 20): the servo target goes `press_force_n / k_axis` past the taught
    /// point, `k_axis` being the nominal tip stiffness along the cup axis.
    pub press_force_n: f64,
    /// Duration of a joint-space move between poses, s (default 0.4).
    pub move_time_s: f64,
    /// Time step while every needle is clear of every cup, s (default
    /// `4 · dt_s`, at most 0.01). See [`SimulationFile::free_motion_dt_s`].
    pub free_motion_dt_s: Option<f64>,
    /// Solver substeps of an arm's free-motion step (default 1). Stand moves
    /// take substeps no longer than `dt_s` ([`SimulationFile::stand_move_substeps`]).
    pub free_motion_substeps: usize,
    /// A stand move locks once every joint is within this of its goal, m or
    /// rad, and slower than ten times it per second (at most 1e-5) (default
    /// 1e-5, or 1e-7 with `convergence_check`, so that where the stand locks
    /// does not depend on the step it moved at).
    pub stand_lock_tolerance: Option<f64>,
}

/// Largest 1σ a scene's sensor model or a readings file may state, m or rad
/// (defined here, used by `readings` too: `scene` does not import `readings`).
pub const MAX_SIGMA: f64 = 0.1;

/// The twin steps at `dt_s` when a needle is closer to a cup than this plus
/// twice the distance the fastest needle covers in a free-motion step, m.
pub const FINE_STEP_CLEARANCE_M: f64 = 0.001;

impl SimulationFile {
    /// The time step while every needle is clear of the cups, s.
    pub fn free_motion_dt_s(&self) -> f64 {
        self.free_motion_dt_s
            .unwrap_or((FREE_MOTION_STEPS_PER_STEP * self.dt_s).min(MAX_FREE_MOTION_DT_S))
            .max(self.dt_s)
    }

    /// The most solver substeps of a contact step (`max_solver_iterations`,
    /// or its default).
    pub fn max_substeps(&self) -> usize {
        self.max_solver_iterations
            .unwrap_or(DEFAULT_MAX_SOLVER_ITERATIONS.max(self.solver_iterations))
    }

    /// How close to its goal a stand move locks, m or rad
    /// (`stand_lock_tolerance`, or its default).
    pub fn stand_lock_tolerance(&self) -> f64 {
        self.stand_lock_tolerance.unwrap_or(if self.convergence_check {
            CHECKED_STAND_LOCK_TOLERANCE
        } else {
            DEFAULT_STAND_LOCK_TOLERANCE
        })
    }

    /// Solver substeps of a free-motion step while the stand moves: each no
    /// longer than `dt_s` (the stand's stiff motors converge to their
    /// targets as they would at `dt_s`).
    pub fn stand_move_substeps(&self) -> usize {
        (self.free_motion_dt_s() / self.dt_s - 1e-9).ceil().max(1.0) as usize
    }
}

/// The most solver substeps an episode may take ([`episode_substeps_bound`]).
pub const MAX_EPISODE_SUBSTEPS: f64 = 1e8;

/// The most times `simulation.convergence_check` halves the time steps of
/// a press (down to an eighth of `dt_s`).
pub const MAX_REFINEMENTS: u32 = 3;

/// An episode with `simulation.convergence_check` may take this many times
/// [`MAX_EPISODE_SUBSTEPS`] ([`episode_substeps_limit`]): it presses again
/// at up to 8 times the step density.
pub const CHECKED_EPISODE_SUBSTEPS_FACTOR: f64 = 10.0;

/// The most solver substeps a scene's episode may take: [`MAX_EPISODE_SUBSTEPS`],
/// times [`CHECKED_EPISODE_SUBSTEPS_FACTOR`] with `convergence_check`.
pub fn episode_substeps_limit(simulation: &SimulationFile) -> f64 {
    if simulation.convergence_check {
        MAX_EPISODE_SUBSTEPS * CHECKED_EPISODE_SUBSTEPS_FACTOR
    } else {
        MAX_EPISODE_SUBSTEPS
    }
}

/// The longest an episode may simulate, s: `watchdog_s` for every phase it
/// can run (per contact: the arms home (one per robot), the stand move,
/// approach, descent, settle, retract; and one more).
pub fn episode_limit_s(simulation: &SimulationFile, robots: usize, contacts: usize) -> f64 {
    let phases_per_contact = robots as f64 + 5.0;
    simulation.watchdog_s * (phases_per_contact * contacts as f64 + 1.0)
}

/// The most solver substeps an episode can take: [`episode_limit_s`] at the
/// densest stepping, `max(max_solver_iterations / dt_s, free_motion_substeps /
/// free_motion_dt_s, stand_move_substeps / free_motion_dt_s)` substeps per
/// simulated second; with `convergence_check`, plus the presses again at
/// 2, 4 and 8 times that density, each simulating at most its first press's
/// time plus `watchdog_s` (the first presses take at most the episode).
pub fn episode_substeps_bound(simulation: &SimulationFile, robots: usize, contacts: usize) -> f64 {
    let free_dt_s = simulation.free_motion_dt_s();
    let per_s = (simulation.max_substeps() as f64 / simulation.dt_s)
        .max(simulation.free_motion_substeps as f64 / free_dt_s)
        .max(simulation.stand_move_substeps() as f64 / free_dt_s);
    let presses_again = if simulation.convergence_check {
        let density: f64 = (1..=MAX_REFINEMENTS).map(|k| 2.0_f64.powi(k as i32)).sum();
        (episode_limit_s(simulation, robots, contacts) + contacts as f64 * simulation.watchdog_s) * per_s * density
    } else {
        0.0
    };
    episode_limit_s(simulation, robots, contacts) * per_s + presses_again
}

/// The default `simulation.stand_lock_tolerance`, m or rad.
pub const DEFAULT_STAND_LOCK_TOLERANCE: f64 = 1e-5;
/// The default `simulation.stand_lock_tolerance` with `convergence_check`:
/// with 1e-5 the kincal scene's stand locked 0.38 µrad and 0.10 µm apart at
/// the 4 ms and the 1 ms free-motion steps, and a cup moved that much
/// turns the SCARA's first two joints by µrad near its straight elbow.
pub const CHECKED_STAND_LOCK_TOLERANCE: f64 = 1e-7;

/// The default `simulation.max_solver_iterations`.
pub const DEFAULT_MAX_SOLVER_ITERATIONS: usize = 16;

/// The default free-motion time step in contact steps `dt_s`.
pub const FREE_MOTION_STEPS_PER_STEP: f64 = 4.0;

/// The longest free-motion time step, s.
pub const MAX_FREE_MOTION_DT_S: f64 = 0.01;

impl Default for SimulationFile {
    fn default() -> Self {
        SimulationFile {
            dt_s: 1e-3,
            solver_iterations: 2,
            max_solver_iterations: None,
            convergence_check: false,
            contact_frequency_hz: 2000.0,
            contact_damping_ratio: 5.0,
            settle_speed_m_per_s: 1e-3,
            settle_time_s: 0.05,
            watchdog_s: 5.0,
            approach_height_m: 0.015,
            descent_speed_m_per_s: 0.05,
            press_force_n: 20.0,
            move_time_s: 0.4,
            free_motion_dt_s: None,
            free_motion_substeps: 1,
            stand_lock_tolerance: None,
        }
    }
}

/// `[robots.servo]`: the joint position servos (rapier force-based motors).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoFile {
    /// Stiffness, N·m/rad (revolute) or N/m (prismatic).
    pub stiffness: f64,
    /// Damping, N·m·s/rad or N·s/m.
    pub damping: f64,
    /// Largest torque or force, N·m or N.
    pub max_force: f64,
    /// Reflected motor inertia added to every joint, kg·m² or kg (default 0).
    #[serde(default)]
    pub armature: f64,
    /// Soft-servo stiffness used from the start of the descent until the
    /// reading (like a controller's soft-float mode), N·m/rad or N/m; damping
    /// scales with its square root (default: `stiffness`, no soft mode).
    pub soft_stiffness: Option<f64>,
}

impl ServoFile {
    /// Stiffness and damping in normal (`soft = false`) or soft mode.
    pub fn gains(&self, soft: bool) -> (f64, f64) {
        match (soft, self.soft_stiffness) {
            (true, Some(soft)) => (soft, self.damping * (soft / self.stiffness).sqrt()),
            _ => (self.stiffness, self.damping),
        }
    }
}

/// How a robot's controller seats the needle in a cup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressMode {
    /// Cartesian force mode (like a UR's `force_mode`): in the cup's frame,
    /// compliant across the axis with `lateral_stiffness_n_per_m`, pressing
    /// along it with `simulation.press_force_n`; an impedance law on top of
    /// the joint servos, from the nominal model and the joint readings.
    #[default]
    Force,
    /// Joint position servo driven `press_force_n / k_axis` past the taught
    /// point (for robots without force control).
    Position,
}

/// `[robots.press]`: how the controller presses the needle into a cup.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PressFile {
    /// `force` (default) or `position`.
    pub mode: PressMode,
    /// Force mode: tip stiffness across the cup axis, N/m (default 2000).
    pub lateral_stiffness_n_per_m: f64,
    /// Force mode: damping across the cup axis, N·s/m (default 100).
    pub lateral_damping_n_s_per_m: f64,
    /// Force mode: stiffness holding the needle's orientation, N·m/rad (default 20 000).
    pub rotational_stiffness_nm_per_rad: f64,
    /// Force mode: damping of the needle's angular velocity, N·m·s/rad (default 0).
    pub rotational_damping_nm_s_per_rad: f64,
    /// Force mode: damping along the cup axis, N·s/m (default
    /// `press_force_n / descent_speed_m_per_s`: the free descent runs at
    /// `descent_speed_m_per_s`).
    pub axial_damping_n_s_per_m: Option<f64>,
    /// Force mode: once seated at `simulation.press_force_n`, the press
    /// relaxes to this force and settles again before the reading, N
    /// (default: read at the press force). A compliant stand bends less.
    pub read_force_n: Option<f64>,
}

impl Default for PressFile {
    fn default() -> Self {
        PressFile {
            mode: PressMode::Force,
            lateral_stiffness_n_per_m: 2000.0,
            lateral_damping_n_s_per_m: 100.0,
            rotational_stiffness_nm_per_rad: 20000.0,
            rotational_damping_nm_s_per_rad: 0.0,
            axial_damping_n_s_per_m: None,
            read_force_n: None,
        }
    }
}

/// `[robots.as_built]`: how the physical robot differs from its nominal URDF.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsBuiltFile {
    /// Per moving joint: the physical joint sits this far from where its encoder reads zero, rad or m (default 0).
    #[serde(default)]
    pub joint_zero_error: Vec<f64>,
    /// Per moving joint: its origin offset from the previous joint is longer by this much, m (default 0).
    #[serde(default)]
    pub link_length_error_m: Vec<f64>,
}

/// `[[robots]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Name used in the readings file.
    pub name: String,
    /// Nominal URDF, relative to the scene file.
    pub urdf: String,
    /// Link whose origin is the needle tip centre (default `needle_tip`).
    #[serde(default = "default_tip_link")]
    pub tip_link: String,
    /// A UR kinematics file (ur_description's `default_kinematics.yaml`
    /// layout: the robot's own calibration) whose joint origins replace the
    /// URDF's in the nominal model, relative to the scene file (default none).
    #[serde(default)]
    pub ur_kinematics: Option<String>,
    /// True pose of the base in the world.
    pub world_from_base: ScenePose,
    /// Joint values at the start and between contacts (default all 0).
    #[serde(default)]
    pub home_joints: Vec<f64>,
    /// The servos.
    pub servo: ServoFile,
    /// How the controller presses (default: force mode).
    #[serde(default)]
    pub press: PressFile,
    /// As-built deviations (default none).
    #[serde(default)]
    pub as_built: AsBuiltFile,
    /// Repair the URDF's inertias that no rigid body has, as MuJoCo's
    /// `balanceinertia` does ([`crate::robot::urdf::balance_inertia`]);
    /// default false: the twin refuses them.
    #[serde(default)]
    pub balance_inertia: bool,
}

fn default_tip_link() -> String {
    "needle_tip".to_string()
}

/// `[stand.cup]`: the cone-bottomed cups (both cups alike).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CupFile {
    /// Cone half-angle from the axis, degrees (default 45).
    pub half_angle_deg: f64,
    /// Rim radius, m (default 0.008).
    pub rim_radius_m: f64,
    /// Coulomb friction coefficient between needle and cup (default 0.15).
    pub friction: f64,
    /// Facets around the cone, each tangent to the true cone along its
    /// centre line (default 24). With [`CupContact::Cone`] they only find
    /// the needle ball's contacts; with [`CupContact::Facets`] the ball
    /// rests on them (`examples/cone_facets.rs`).
    pub segments: usize,
    /// What the needle ball touches: the true cone (default) or the facets.
    pub contact: CupContact,
}

/// `stand.cup.contact`: the surface a needle ball meets in a cup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CupContact {
    /// The true cone: the facets only find the ball's contacts, which a
    /// contact hook moves onto the smooth cone (the facets turned about the
    /// cup axis so that the ball sits on a facet's centre line, where the
    /// facet touches the cone; the others the cone's tangent planes at the
    /// facet spacing), so the ball rests where it would in a smooth cone
    /// for any facet count.
    #[default]
    Cone,
    /// The facets themselves, a polygonal cup (the reference of
    /// `examples/cone_facets.rs`).
    Facets,
}

impl Default for CupFile {
    fn default() -> Self {
        CupFile {
            half_angle_deg: 45.0,
            rim_radius_m: 0.008,
            friction: 0.15,
            segments: 24,
            contact: CupContact::Cone,
        }
    }
}

/// `[stand]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StandFile {
    /// True pose of the stand frame S in the world.
    pub world_from_stand: ScenePose,
    /// As-built offsets (docs/model.md section 3.2; default 0).
    #[serde(default)]
    pub slide_cup_m: [f64; 3],
    /// Rod pivot offset, m (default 0).
    #[serde(default)]
    pub rod_pivot_m: [f64; 3],
    /// Rod cup rise, m (default 0).
    #[serde(default)]
    pub rod_cup_rise_m: f64,
    /// Rail travel `[min, max]` of `slide_m`, m.
    pub rail_travel_m: [f64; 2],
    /// Rod length range, m.
    pub rod_length_range_m: [f64; 2],
    /// Rod angle range, rad (or `rod_angle_range_deg`; default ±180°).
    pub rod_angle_range_rad: Option<[f64; 2]>,
    /// Rod angle range, degrees.
    pub rod_angle_range_deg: Option<[f64; 2]>,
    /// The cups.
    #[serde(default)]
    pub cup: CupFile,
    /// How the built stand differs from this nominal geometry (default: not at all).
    #[serde(default)]
    pub as_built: StandAsBuiltFile,
}

/// `[stand.as_built]`: the stand as built. The readings carry the nominal
/// geometry above; the physics builds this one, and its sensors read
/// through these errors.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StandAsBuiltFile {
    /// True slide-cup offset, m (default: the nominal `slide_cup_m`).
    pub slide_cup_m: Option<[f64; 3]>,
    /// True rod pivot offset, m (default: the nominal `rod_pivot_m`).
    pub rod_pivot_m: Option<[f64; 3]>,
    /// True rod cup rise, m (default: the nominal `rod_cup_rise_m`).
    pub rod_cup_rise_m: Option<f64>,
    /// The rod is this much longer than its displacement sensor reads, m (default 0).
    pub rod_length_zero_m: f64,
    /// Angle of the laser beam against the rail, rad: the laser reads
    /// `slide · cos(angle)` (default 0).
    pub laser_cosine_error_rad: f64,
    /// Tilt of the pivot axis from the stand's z, rad: `[about x, about y]`,
    /// applied as `Ry(y)·Rx(x)` (default 0). The rod and its cup turn in the
    /// tilted plane; the readings assume a vertical pivot.
    pub pivot_tilt_rad: [f64; 2],
    /// The rail's straightness error: a parabolic bow, the table's deviation
    /// from the straight line between the travel ends at mid-travel, m,
    /// `[lateral (+y), vertical (+z)]`; the table turns with the rail's
    /// slope (default 0: straight). The readings assume a straight rail.
    pub rail_bow_m: [f64; 2],
    /// The telescopic rod as a tube that bends under the press (default:
    /// rigid). Exclusive with `rod_bending_stiffness_n_m2`.
    pub rod: Option<RodSectionFile>,
    /// The rod's bending stiffness EI in both planes, N·m², weightless
    /// (default: rigid). Exclusive with `rod`.
    pub rod_bending_stiffness_n_m2: Option<f64>,
    /// The pivot bearing's tilt stiffness about the axes across the pivot
    /// axis, N·m/rad (default: rigid).
    pub pivot_tilt_stiffness_n_m_per_rad: Option<f64>,
    /// The table's tilt stiffness on its carriage about the axes across the
    /// stand's z, N·m/rad (default: rigid).
    pub table_tilt_stiffness_n_m_per_rad: Option<f64>,
}

/// `[stand.as_built] rod = { … }`: the telescopic rod as a round tube.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RodSectionFile {
    /// Young's modulus, Pa (aluminium 69e9, steel 200e9).
    pub young_modulus_pa: f64,
    /// Outer diameter, m.
    pub outer_diameter_m: f64,
    /// Wall thickness, m (at most half the outer diameter: a solid bar).
    pub wall_m: f64,
    /// Density, kg/m³ (aluminium 2700); 0 is weightless (default 0).
    #[serde(default)]
    pub density_kg_per_m3: f64,
}

/// Standard gravity, m/s² (the twin's, and the rod's own weight in the budget).
pub const GRAVITY_M_PER_S2: f64 = 9.81;

/// Poisson's ratio assumed for the rod's torsion (aluminium and steel are 0.3-0.33).
pub const ROD_POISSON_RATIO: f64 = 0.33;

/// The rod's section and material as its stiffness and mass.
fn rod_from_section(section: &RodSectionFile) -> RodCompliance {
    let outer = section.outer_diameter_m;
    let inner = (outer - 2.0 * section.wall_m).max(0.0);
    let second_moment_m4 = std::f64::consts::PI / 64.0 * (outer.powi(4) - inner.powi(4));
    let area_m2 = std::f64::consts::PI / 4.0 * (outer * outer - inner * inner);
    let bending_n_m2 = section.young_modulus_pa * second_moment_m4;
    RodCompliance {
        bending_n_m2,
        torsion_n_m2: bending_n_m2 / (1.0 + ROD_POISSON_RATIO),
        mass_per_length_kg_per_m: section.density_kg_per_m3 * area_m2,
    }
}

/// `[needle]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NeedleFile {
    /// Radius of the ball at the needle tip, m (default 0.0015).
    pub tip_radius_m: f64,
}

impl Default for NeedleFile {
    fn default() -> Self {
        NeedleFile { tip_radius_m: 1.5e-3 }
    }
}

/// A sensor model: `model` is `none`, `gaussian` (`sigma`), `uniform`
/// (`half_width`) or `eq12` (the paper's `u = t + λ·1e-3·t·(U − 0.5)`,
/// `lambda`); then `bias` is added and the value rounded to `resolution`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFile {
    /// `none`, `gaussian`, `uniform` or `eq12`.
    pub model: SensorKind,
    /// 1σ for `gaussian`, in the sensor's unit (rad or m).
    #[serde(default)]
    pub sigma: f64,
    /// Half width for `uniform`, in the sensor's unit.
    #[serde(default)]
    pub half_width: f64,
    /// λ for `eq12`.
    #[serde(default)]
    pub lambda: f64,
    /// Quantisation step, in the sensor's unit (default 0: none).
    #[serde(default)]
    pub resolution: f64,
    /// Constant bias, in the sensor's unit (default 0).
    #[serde(default)]
    pub bias: f64,
}

/// The kind of a sensor model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// Exact reading.
    None,
    /// Gaussian noise.
    Gaussian,
    /// Uniform noise.
    Uniform,
    /// The paper's Eq. 12.
    Eq12,
}

impl Default for SensorFile {
    fn default() -> Self {
        SensorFile {
            model: SensorKind::None,
            sigma: 0.0,
            half_width: 0.0,
            lambda: 0.0,
            resolution: 0.0,
            bias: 0.0,
        }
    }
}

impl SensorFile {
    /// The 1σ of the noise that does not scale with the value: Gaussian,
    /// uniform and quantisation (counted as uniform).
    pub fn absolute_sigma(&self) -> f64 {
        self.sigma_of(0.0)
    }

    /// The 1σ per unit of the value of the noise that scales with it (Eq. 12: `λ·1e-3/√12`; else 0).
    pub fn relative_sigma(&self) -> f64 {
        match self.model {
            SensorKind::Eq12 => self.lambda * 1e-3 / 12f64.sqrt(),
            _ => 0.0,
        }
    }

    /// The 1σ this model adds to a reading near `typical_value`, for
    /// weighting the solver (quantisation counted as uniform).
    pub fn sigma_of(&self, typical_value: f64) -> f64 {
        let noise = match self.model {
            SensorKind::None => 0.0,
            SensorKind::Gaussian => self.sigma,
            SensorKind::Uniform => self.half_width / 3f64.sqrt(),
            SensorKind::Eq12 => self.lambda * 1e-3 * typical_value.abs() / 12f64.sqrt(),
        };
        let quantisation = self.resolution / 12f64.sqrt();
        (noise * noise + quantisation * quantisation).sqrt()
    }
}

/// `[sensors]`: one model per kind of sensor (default: exact).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsFile {
    /// Every joint encoder of every robot.
    pub joint: SensorFile,
    /// The laser range finder (`slide_m`).
    pub laser: SensorFile,
    /// The pivot angle sensor (`rod_angle_rad`).
    pub angle: SensorFile,
    /// The rod's displacement sensor (`rod_length_m`).
    pub displacement: SensorFile,
}

/// `[[contacts]]`: one planned touch.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFile {
    /// Which robot.
    pub robot: String,
    /// `rod` or `slide`.
    pub cup: crate::stand::CupName,
    /// Table position, m.
    pub slide_m: f64,
    /// Rod angle, rad (rod cup).
    pub rod_angle_rad: Option<f64>,
    /// Rod angle, degrees (rod cup).
    pub rod_angle_deg: Option<f64>,
    /// Rod length, m (rod cup).
    pub rod_length_m: Option<f64>,
    /// The needle tilted from the cup axis, degrees: `[about x, about y]` of
    /// the stand frame, applied as `Ry(y)·Rx(x)` (default `[0, 0]`: along the
    /// axis). The ball seats where it would untilted; tilted contacts pose the
    /// wrist differently, which tells wrist parameters apart (`--calibrate`).
    #[serde(default)]
    pub needle_tilt_deg: [f64; 2],
}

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

/// A robot of a validated scene.
#[derive(Debug, Clone)]
pub struct SceneRobot {
    /// Name.
    pub name: String,
    /// The nominal model (what the controller and solver use).
    pub nominal: RobotModel,
    /// The as-built chain (what the physics builds).
    pub as_built: Chain,
    /// How the as-built chain differs from the nominal one (`as_built = nominal.corrected(..)`).
    pub as_built_correction: KinematicCorrection,
    /// True pose of the base.
    pub world_from_base: Pose,
    /// Home joint values.
    pub home_joints: Vec<f64>,
    /// Servo gains.
    pub servo: ServoFile,
    /// How the controller presses.
    pub press: PressFile,
    /// The URDF path as written in the scene (for readings files).
    pub urdf_in_scene: String,
}

/// A planned contact of a validated scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedContact {
    /// Index into [`Scene::robots`].
    pub robot: usize,
    /// The cup and the stand pose to drive to.
    pub reading: CupReading,
    /// The needle's tilt from the cup axis, rad: `[about x, about y]` of the
    /// stand frame (`Ry(y)·Rx(x)`).
    pub needle_tilt_rad: [f64; 2],
}

/// A tilt `[about x, about y]` (rad) of the stand frame as `Ry(y)·Rx(x)`:
/// the convention of the pivot's and the needle's tilts.
pub fn tilt_rotation([about_x, about_y]: [f64; 2]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(0.0, about_y, 0.0) * UnitQuaternion::from_euler_angles(about_x, 0.0, 0.0)
}

/// The largest needle tilt from the cup axis a contact may plan, degrees.
pub const MAX_NEEDLE_TILT_DEG: f64 = 30.0;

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

/// The as-built errors of a robot as a correction of its nominal chain:
/// `link_length_error_m[j]` moves joint `j`'s origin along its offset from
/// the parent joint (parent link frame), `joint_zero_error[j]` adds to its reading.
fn as_built_correction(chain: &Chain, as_built: &AsBuiltFile) -> KinematicCorrection {
    let mut correction = KinematicCorrection::zeros(chain.dof());
    for segment in &chain.segments {
        let Some(index) = segment.moving else { continue };
        if let Some(error) = as_built.link_length_error_m.get(index) {
            let offset = segment.parent_from_joint.translation.vector;
            if let Some(direction) = offset.try_normalize(1e-12) {
                correction.origin_m[index] = direction * *error;
            }
        }
        if let Some(zero) = as_built.joint_zero_error.get(index) {
            correction.zero[index] = *zero;
        }
    }
    correction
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

/// Smallest non-zero sensor resolution, rad or m.
pub const MIN_RESOLUTION: f64 = 1e-12;
/// Most robots a scene may hold.
pub const MAX_ROBOTS: usize = 16;
/// Most contacts a scene may plan.
pub const MAX_CONTACTS: usize = 1000;
/// Most solver iterations per step.
pub const MAX_SOLVER_ITERATIONS: usize = 64;
/// Most triangles around a cup's cone.
pub const MAX_CUP_SEGMENTS: usize = 512;

/// An episode's solver substeps within [`episode_substeps_limit`], or an error naming the keys.
fn check_episode_bound(at: &Located, sim: &SimulationFile, robots: usize, contacts: usize) -> Result<()> {
    let bound = episode_substeps_bound(sim, robots, contacts);
    let limit = episode_substeps_limit(sim);
    if bound <= limit {
        return Ok(());
    }
    Err(at.err(
        "simulation",
        format!(
            "an episode may take {} solver substeps, more than the limit {}: {} s of simulated time \
             (simulation.watchdog_s {} · ((robots {robots} + 5) · contacts {contacts} + 1)) at up to {} substeps \
             per simulated second (simulation.max_solver_iterations {} / simulation.dt_s {}, or \
             simulation.free_motion_substeps {} / simulation.free_motion_dt_s {}){}; lower watchdog_s or \
             max_solver_iterations, raise dt_s, or plan fewer contacts",
            show_number(bound.round()),
            show_number(limit),
            show_number(episode_limit_s(sim, robots, contacts)),
            show_number(sim.watchdog_s),
            show_number((bound / episode_limit_s(sim, robots, contacts)).round()),
            sim.max_substeps(),
            show_number(sim.dt_s),
            sim.free_motion_substeps,
            show_number(sim.free_motion_dt_s()),
            if sim.convergence_check {
                ", and the convergence check's presses again at 2, 4 and 8 times that"
            } else {
                ""
            },
        ),
    ))
}

fn validate_simulation(at: &Located, sim: &SimulationFile) -> Result<()> {
    at.within("simulation.dt_s", sim.dt_s, 1e-5, 0.01, " s")?;
    if let Some(free) = sim.free_motion_dt_s {
        at.within(
            "simulation.free_motion_dt_s",
            free,
            sim.dt_s,
            MAX_FREE_MOTION_DT_S,
            " s (at least dt_s)",
        )?;
    }
    at.count(
        "simulation.free_motion_substeps",
        sim.free_motion_substeps,
        1,
        MAX_SOLVER_ITERATIONS,
    )?;
    at.count(
        "simulation.solver_iterations",
        sim.solver_iterations,
        1,
        MAX_SOLVER_ITERATIONS,
    )?;
    if let Some(tolerance) = sim.stand_lock_tolerance {
        at.within("simulation.stand_lock_tolerance", tolerance, 1e-9, 1e-3, " (m or rad)")?;
    }
    if let Some(most) = sim.max_solver_iterations {
        if most < sim.solver_iterations {
            return Err(at.err(
                "simulation.max_solver_iterations",
                format!("{most} is below simulation.solver_iterations {}", sim.solver_iterations),
            ));
        }
        at.count("simulation.max_solver_iterations", most, 1, MAX_SOLVER_ITERATIONS)?;
    }
    at.within(
        "simulation.contact_frequency_hz",
        sim.contact_frequency_hz,
        1.0,
        1e5,
        " Hz",
    )?;
    at.positive_up_to("simulation.contact_damping_ratio", sim.contact_damping_ratio, 100.0, "")?;
    at.positive_up_to("simulation.settle_speed_m_per_s", sim.settle_speed_m_per_s, 1.0, " m/s")?;
    at.positive_up_to("simulation.watchdog_s", sim.watchdog_s, 60.0, " s")?;
    at.positive_up_to(
        "simulation.settle_time_s",
        sim.settle_time_s,
        sim.watchdog_s,
        " s (watchdog_s)",
    )?;
    at.positive_up_to(
        "simulation.move_time_s",
        sim.move_time_s,
        sim.watchdog_s,
        " s (watchdog_s)",
    )?;
    at.positive_up_to("simulation.approach_height_m", sim.approach_height_m, 1.0, " m")?;
    at.within(
        "simulation.descent_speed_m_per_s",
        sim.descent_speed_m_per_s,
        1e-4,
        1.0,
        " m/s",
    )?;
    at.within("simulation.press_force_n", sim.press_force_n, 0.0, 1e4, " N")
}

fn validate_robot(at: &Located, i: usize, robot: &RobotFile, folder: &Path) -> Result<SceneRobot> {
    let key = |k: &str| format!("robots[{i}].{k}");
    crate::names::check_frame_name(&robot.name).map_err(|e| at.err(key("name"), e))?;
    let nominal =
        load_chain(&folder.join(&robot.urdf), &robot.tip_link).map_err(|e| at.err(key("urdf"), e.to_string()))?;
    let mut nominal = match &robot.ur_kinematics {
        Some(file) => crate::robot::ur::with_kinematics_file(nominal, &folder.join(file))
            .map_err(|e| at.err(key("ur_kinematics"), e.to_string()))?,
        None => nominal,
    };
    if robot.balance_inertia {
        nominal.balance_inertias();
    } else {
        note_inertia_problems(&nominal);
    }
    let dof = nominal.chain.dof();
    let home_joints = if robot.home_joints.is_empty() {
        vec![0.0; dof]
    } else {
        robot.home_joints.clone()
    };
    for (name, values) in [
        ("home_joints", &home_joints),
        ("as_built.joint_zero_error", &robot.as_built.joint_zero_error),
        ("as_built.link_length_error_m", &robot.as_built.link_length_error_m),
    ] {
        if !(values.is_empty() || values.len() == dof) {
            return Err(at.err(
                key(name),
                format!("{} values, but the chain has {dof} joints", values.len()),
            ));
        }
    }
    at.all_within(&key("home_joints"), &home_joints, MAX_DISTANCE_M, "")?;
    at.all_within(
        &key("as_built.joint_zero_error"),
        &robot.as_built.joint_zero_error,
        MAX_AS_BUILT_ERROR,
        " rad or m",
    )?;
    at.all_within(
        &key("as_built.link_length_error_m"),
        &robot.as_built.link_length_error_m,
        MAX_AS_BUILT_ERROR,
        " m",
    )?;
    if let Some((j, value)) = nominal.chain.first_out_of_limits(&home_joints) {
        let joint = &nominal.chain.joints[j];
        return Err(at.err(
            format!("robots[{i}].home_joints[{j}]"),
            format!(
                "{value} is outside the limits [{}, {}] of joint '{}'",
                joint.lower, joint.upper, joint.name
            ),
        ));
    }
    let servo = &robot.servo;
    at.positive_up_to(&key("servo.stiffness"), servo.stiffness, 1e9, " N·m/rad or N/m")?;
    at.within(&key("servo.damping"), servo.damping, 0.0, 1e9, " N·m·s/rad or N·s/m")?;
    at.positive_up_to(&key("servo.max_force"), servo.max_force, 1e7, " N·m or N")?;
    at.within(&key("servo.armature"), servo.armature, 0.0, 1e4, " kg·m² or kg")?;
    if let Some(soft) = servo.soft_stiffness {
        at.positive_up_to(&key("servo.soft_stiffness"), soft, 1e9, " N·m/rad or N/m")?;
    }
    let press = &robot.press;
    at.positive_up_to(
        &key("press.lateral_stiffness_n_per_m"),
        press.lateral_stiffness_n_per_m,
        1e6,
        " N/m",
    )?;
    at.within(
        &key("press.lateral_damping_n_s_per_m"),
        press.lateral_damping_n_s_per_m,
        0.0,
        1e5,
        " N·s/m",
    )?;
    at.positive_up_to(
        &key("press.rotational_stiffness_nm_per_rad"),
        press.rotational_stiffness_nm_per_rad,
        1e5,
        " N·m/rad",
    )?;
    at.within(
        &key("press.rotational_damping_nm_s_per_rad"),
        press.rotational_damping_nm_s_per_rad,
        0.0,
        1e4,
        " N·m·s/rad",
    )?;
    if let Some(damping) = press.axial_damping_n_s_per_m {
        at.positive_up_to(&key("press.axial_damping_n_s_per_m"), damping, 1e6, " N·s/m")?;
    }
    if let Some(force) = press.read_force_n {
        if press.mode != PressMode::Force {
            return Err(at.err(
                key("press.read_force_n"),
                "a reading force needs the force-mode press (press.mode = \"force\")",
            ));
        }
        at.within(&key("press.read_force_n"), force, 0.5, 1e3, " N")?;
    }
    let as_built_correction = as_built_correction(&nominal.chain, &robot.as_built);
    let as_built = nominal.chain.corrected(&as_built_correction);
    Ok(SceneRobot {
        name: robot.name.clone(),
        world_from_base: at.pose(&key("world_from_base"), &robot.world_from_base)?,
        nominal,
        as_built,
        as_built_correction,
        home_joints,
        servo: robot.servo,
        press: robot.press,
        urdf_in_scene: robot.urdf.clone(),
    })
}

/// The stand of a validated scene.
struct ValidStand {
    geometry: StandGeometry,
    as_built: StandGeometry,
    compliance: StandCompliance,
    world_from_stand: Pose,
    rod_angle_range_rad: [f64; 2],
    rail_travel_m: [f64; 2],
    rod_length_range_m: [f64; 2],
    cup: CupFile,
}

/// `stand.as_built.rod` or `stand.as_built.rod_bending_stiffness_n_m2` (not
/// both), each number in its stated range.
fn validate_rod_compliance(at: &Located, built: &StandAsBuiltFile) -> Result<Option<RodCompliance>> {
    match (&built.rod, built.rod_bending_stiffness_n_m2) {
        (Some(_), Some(_)) => Err(at.err(
            "stand.as_built.rod_bending_stiffness_n_m2",
            "give either stand.as_built.rod (the tube's section and material) or its EI, not both",
        )),
        (None, None) => Ok(None),
        (None, Some(bending)) => {
            at.within("stand.as_built.rod_bending_stiffness_n_m2", bending, 1.0, 1e7, " N·m²")?;
            Ok(Some(RodCompliance {
                bending_n_m2: bending,
                torsion_n_m2: bending / (1.0 + ROD_POISSON_RATIO),
                mass_per_length_kg_per_m: 0.0,
            }))
        }
        (Some(rod), None) => {
            at.within(
                "stand.as_built.rod.young_modulus_pa",
                rod.young_modulus_pa,
                1e8,
                1e12,
                " Pa",
            )?;
            at.within(
                "stand.as_built.rod.outer_diameter_m",
                rod.outer_diameter_m,
                1e-3,
                0.5,
                " m",
            )?;
            at.within(
                "stand.as_built.rod.wall_m",
                rod.wall_m,
                1e-4,
                rod.outer_diameter_m / 2.0,
                " m (at most half the outer diameter)",
            )?;
            at.within(
                "stand.as_built.rod.density_kg_per_m3",
                rod.density_kg_per_m3,
                0.0,
                3e4,
                " kg/m³",
            )?;
            let compliance = rod_from_section(rod);
            at.within(
                "stand.as_built.rod (its EI)",
                compliance.bending_n_m2,
                1.0,
                1e7,
                " N·m²",
            )?;
            Ok(Some(compliance))
        }
    }
}

/// The stand offsets under `prefix` are within ±[`MAX_OFFSET_M`].
fn check_offsets(at: &Located, prefix: &str, geometry: &StandGeometry) -> Result<()> {
    at.all_within(
        &format!("{prefix}.slide_cup_m"),
        &geometry.slide_cup_m,
        MAX_OFFSET_M,
        " m",
    )?;
    at.all_within(
        &format!("{prefix}.rod_pivot_m"),
        &geometry.rod_pivot_m,
        MAX_OFFSET_M,
        " m",
    )?;
    at.within(
        &format!("{prefix}.rod_cup_rise_m"),
        geometry.rod_cup_rise_m,
        -MAX_OFFSET_M,
        MAX_OFFSET_M,
        " m",
    )
}

fn validate_stand(at: &Located, stand: &StandFile) -> Result<ValidStand> {
    let world_from_stand = at.pose("stand.world_from_stand", &stand.world_from_stand)?;
    let geometry = StandGeometry {
        slide_cup_m: stand.slide_cup_m,
        rod_pivot_m: stand.rod_pivot_m,
        rod_cup_rise_m: stand.rod_cup_rise_m,
    };
    check_offsets(at, "stand", &geometry)?;
    at.range("stand.rail_travel_m", stand.rail_travel_m, MAX_DISTANCE_M, " m")?;
    at.range("stand.rod_length_range_m", stand.rod_length_range_m, 100.0, " m")?;
    if stand.rod_length_range_m[0] <= 0.0 {
        return Err(at.err("stand.rod_length_range_m", "the shortest rod must be longer than 0"));
    }
    let rod_angle_range_rad = match (stand.rod_angle_range_rad, stand.rod_angle_range_deg) {
        (Some(_), Some(_)) => return Err(at.err("stand.rod_angle_range_rad", "give _rad or _deg, not both")),
        (Some(rad), None) => rad,
        (None, Some(deg)) => deg.map(f64::to_radians),
        (None, None) => [-std::f64::consts::PI, std::f64::consts::PI],
    };
    at.range(
        "stand.rod_angle_range_rad",
        rod_angle_range_rad,
        MAX_ROD_ANGLE_RAD,
        " rad",
    )?;
    let cup = stand.cup;
    if !(cup.half_angle_deg > 5.0 && cup.half_angle_deg < 85.0) {
        return Err(at.err(
            "stand.cup.half_angle_deg",
            format!("{} must be between 5 and 85 degrees", cup.half_angle_deg),
        ));
    }
    at.positive_up_to("stand.cup.rim_radius_m", cup.rim_radius_m, 0.1, " m")?;
    at.within("stand.cup.friction", cup.friction, 0.0, 2.0, "")?;
    at.count("stand.cup.segments", cup.segments, 8, MAX_CUP_SEGMENTS)?;
    let built = &stand.as_built;
    let as_built = StandGeometry {
        slide_cup_m: built.slide_cup_m.unwrap_or(stand.slide_cup_m),
        rod_pivot_m: built.rod_pivot_m.unwrap_or(stand.rod_pivot_m),
        rod_cup_rise_m: built.rod_cup_rise_m.unwrap_or(stand.rod_cup_rise_m),
    };
    check_offsets(at, "stand.as_built", &as_built)?;
    at.within(
        "stand.as_built.rod_length_zero_m",
        built.rod_length_zero_m,
        -MAX_AS_BUILT_ERROR,
        MAX_AS_BUILT_ERROR,
        " m",
    )?;
    at.within(
        "stand.as_built.laser_cosine_error_rad",
        built.laser_cosine_error_rad,
        0.0,
        MAX_AS_BUILT_ERROR,
        " rad",
    )?;
    for (axis, tilt) in ["x", "y"].iter().zip(built.pivot_tilt_rad) {
        at.within(
            &format!("stand.as_built.pivot_tilt_rad (about {axis})"),
            tilt,
            -MAX_AS_BUILT_ERROR,
            MAX_AS_BUILT_ERROR,
            " rad",
        )?;
    }
    for (direction, bow) in ["lateral", "vertical"].iter().zip(built.rail_bow_m) {
        at.within(
            &format!("stand.as_built.rail_bow_m ({direction})"),
            bow,
            -MAX_RAIL_BOW_M,
            MAX_RAIL_BOW_M,
            " m",
        )?;
    }
    let compliance = StandCompliance {
        rod: validate_rod_compliance(at, built)?,
        pivot_tilt_n_m_per_rad: built
            .pivot_tilt_stiffness_n_m_per_rad
            .map(|k| {
                at.within(
                    "stand.as_built.pivot_tilt_stiffness_n_m_per_rad",
                    k,
                    10.0,
                    1e9,
                    " N·m/rad",
                )
                .map(|()| k)
            })
            .transpose()?,
        table_tilt_n_m_per_rad: built
            .table_tilt_stiffness_n_m_per_rad
            .map(|k| {
                at.within(
                    "stand.as_built.table_tilt_stiffness_n_m_per_rad",
                    k,
                    10.0,
                    1e9,
                    " N·m/rad",
                )
                .map(|()| k)
            })
            .transpose()?,
    };
    Ok(ValidStand {
        geometry,
        as_built,
        compliance,
        world_from_stand,
        rod_angle_range_rad,
        rail_travel_m: stand.rail_travel_m,
        rod_length_range_m: stand.rod_length_range_m,
        cup,
    })
}

fn validate_sensors(at: &Located, sensors: &SensorsFile) -> Result<()> {
    for (name, sensor, bound) in [
        ("joint", &sensors.joint, 0.1),
        ("laser", &sensors.laser, 0.1),
        ("angle", &sensors.angle, 0.1),
        ("displacement", &sensors.displacement, 0.1),
    ] {
        for (field, value) in [
            ("sigma", sensor.sigma),
            ("half_width", sensor.half_width),
            ("resolution", sensor.resolution),
        ] {
            at.within(&format!("sensors.{name}.{field}"), value, 0.0, bound, " (rad or m)")?;
        }
        // A resolution is 0 (none) or a step a reading can be divided by.
        if sensor.resolution != 0.0 && sensor.resolution < MIN_RESOLUTION {
            return Err(at.err(
                format!("sensors.{name}.resolution"),
                format!(
                    "{} is neither 0 (no quantisation) nor at least {}",
                    show_number(sensor.resolution),
                    show_number(MIN_RESOLUTION)
                ),
            ));
        }
        at.within(&format!("sensors.{name}.lambda"), sensor.lambda, 0.0, 100.0, "")?;
        // The readings file states this 1σ (`sensors::solver_sigma`); it
        // must be one a readings file may state.
        let sigma = sensor.sigma_of(1.0);
        if sigma > MAX_SIGMA {
            return Err(at.err(
                format!("sensors.{name}"),
                format!(
                    "its noise and resolution give a 1σ of {}, more than {} (the largest a readings file \
                     states); lower sigma, half_width or resolution",
                    show_number(sigma),
                    show_number(MAX_SIGMA)
                ),
            ));
        }
        at.within(
            &format!("sensors.{name}.bias"),
            sensor.bias,
            -bound,
            bound,
            " (rad or m)",
        )?;
    }
    Ok(())
}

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

fn validate_contact(
    at: &Located,
    i: usize,
    contact: &ContactFile,
    robots: &[SceneRobot],
    stand: &ValidStand,
    ranges: PlanRanges,
) -> Result<PlannedContact> {
    let strict = ranges == PlanRanges::Check;
    let key = |k: &str| format!("contacts[{i}].{k}");
    let name = contact.robot.as_str();
    let robot = robots
        .iter()
        .position(|r| r.name == name)
        .ok_or_else(|| at.err(key("robot"), format!("unknown robot '{name}'")))?;
    let slide_m = contact.slide_m;
    at.within(&key("slide_m"), slide_m, -MAX_DISTANCE_M, MAX_DISTANCE_M, " m")?;
    let in_range = |value: f64, range: [f64; 2]| value >= range[0] && value <= range[1];
    if strict && !in_range(slide_m, stand.rail_travel_m) {
        return Err(at.err(
            key("slide_m"),
            format!(
                "{slide_m} m is outside the rail travel [{}, {}]",
                stand.rail_travel_m[0], stand.rail_travel_m[1]
            ),
        ));
    }
    let reading = match contact.cup {
        crate::stand::CupName::Slide => {
            if contact.rod_angle_rad.is_some() || contact.rod_angle_deg.is_some() || contact.rod_length_m.is_some() {
                return Err(at.err(key("cup"), "the slide cup takes no rod angle or length"));
            }
            CupReading::Slide { slide_m }
        }
        crate::stand::CupName::Rod => {
            let rod_angle_rad = match (contact.rod_angle_rad, contact.rod_angle_deg) {
                (Some(rad), None) => rad,
                (None, Some(deg)) => deg.to_radians(),
                _ => {
                    return Err(at.err(
                        key("rod_angle_rad"),
                        "the rod cup needs exactly one of rod_angle_rad, rod_angle_deg",
                    ));
                }
            };
            let rod_length_m = contact
                .rod_length_m
                .ok_or_else(|| at.err(key("rod_length_m"), "required for the rod cup"))?;
            at.within(
                &key("rod_angle_rad"),
                rod_angle_rad,
                -MAX_ROD_ANGLE_RAD,
                MAX_ROD_ANGLE_RAD,
                " rad",
            )?;
            at.within(&key("rod_length_m"), rod_length_m, 0.0, 100.0, " m")?;
            if strict && !in_range(rod_angle_rad, stand.rod_angle_range_rad) {
                return Err(at.err(
                    key("rod_angle_rad"),
                    format!("{rod_angle_rad} rad is outside the rod angle range"),
                ));
            }
            if strict && !in_range(rod_length_m, stand.rod_length_range_m) {
                return Err(at.err(
                    key("rod_length_m"),
                    format!(
                        "{rod_length_m} m is outside the rod length range [{}, {}]",
                        stand.rod_length_range_m[0], stand.rod_length_range_m[1]
                    ),
                ));
            }
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            }
        }
    };
    for (axis, tilt_deg) in ["x", "y"].iter().zip(contact.needle_tilt_deg) {
        at.within(
            &format!("{} (about {axis})", key("needle_tilt_deg")),
            tilt_deg,
            -MAX_NEEDLE_TILT_DEG,
            MAX_NEEDLE_TILT_DEG,
            "°",
        )?;
    }
    let axes = robots[robot].nominal.chain.dof();
    if contact.needle_tilt_deg != [0.0, 0.0] && axes < 6 {
        return Err(at.err(
            key("needle_tilt_deg"),
            format!(
                "robot '{}' has {axes} axes and holds its needle vertical: a needle tilt needs 6 or more",
                crate::names::text_escape(name)
            ),
        ));
    }
    Ok(PlannedContact {
        robot,
        reading,
        needle_tilt_rad: contact.needle_tilt_deg.map(f64::to_radians),
    })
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
