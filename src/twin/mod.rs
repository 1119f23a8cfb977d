//! The twin: a calibration episode simulated in rapier, from which the
//! readings come.
//!
//! An episode runs the scene's contact plan in order. For each contact:
//! 1. the stand drives to the planned pose and locks;
//! 2. teaching: the physical (as-built) robot is jogged until the needle is
//!    at the true seat point plus the teaching offset, and its joints are
//!    stored; the controller, which knows only its nominal model, plans from
//!    them: it moves above the cup, comes to rest and presses in force mode
//!    (an impedance law in the cup frame, compliant across the axis with a
//!    force setpoint along it) or, for `mode = "position"`, drives its joint
//!    servo target past the taught point by force / nominal tip stiffness;
//! 3. when the windowed means of the tip, the joints and the contact force
//!    have been steady for `settle_time_s` (the arm kept awake), the
//!    recorder reads every joint and stand coordinate through the sensor
//!    models, each source from its own random stream;
//! 4. the robot lifts off from where it is and retracts (home, when the next
//!    contact is another robot's or needs the stand to move).
//!
//! The needle ends wherever the physics puts it (press mode and stiffness,
//! friction, cone, as-built model); that is the seating error, measured
//! against the cup after the settle, reported per contact but never given
//! to the solvers. A watchdog ends any phase that
//! does not finish, and an arm link touching the stand is an error.

mod contact;
mod converge;
mod episode;
mod motion;
mod outcome;
mod press;
pub mod profile;
mod settle;
mod stand_move;
mod stepping;
pub mod world;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{EpisodeFailure, Error};
use crate::scene::{PressMode, Scene};
use crate::stand::CupReading;
pub use episode::{episode_limit_s, rehearse_stand_moves, run_episode, run_episode_profiled};
use outcome::readings_file;
pub use outcome::{ContactOutcome, Episode, HELD_OFF_SEAT_M, StandMoveOverlap, largest_joint_difference};
pub use profile::Profile;
use stand_move::{StandGoal, stand_goal};
use world::TwinWorld;

/// What the controller is doing, for observers (progress, recording).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// The stand drives to a contact's pose and locks.
    StandMove,
    /// A robot moves above its taught cup position.
    Approach,
    /// It descends along the cup axis and presses.
    Descend,
    /// It waits for the needle to be still.
    Settle,
    /// The recorder reads the sensors.
    Record,
    /// It retracts.
    Retract,
}

impl Phase {
    /// A short name.
    pub fn name(&self) -> &'static str {
        match self {
            Phase::StandMove => "stand move",
            Phase::Approach => "approach",
            Phase::Descend => "descend",
            Phase::Settle => "settle",
            Phase::Record => "record",
            Phase::Retract => "retract",
        }
    }
}

/// Receives the world after every physics step.
pub trait Observer {
    /// Called after each step with the current contact index and phase.
    fn on_step(&mut self, world: &TwinWorld, contact: usize, phase: Phase);
    /// Called once per recorded contact.
    fn on_contact(&mut self, _world: &TwinWorld, _outcome: &ContactOutcome) {}
}

/// An observer that does nothing.
pub struct NoObserver;

impl Observer for NoObserver {
    fn on_step(&mut self, _world: &TwinWorld, _contact: usize, _phase: Phase) {}
}

/// An episode's failure at contact `index` of `scene`.
fn contact_error(index: usize, scene: &Scene, failure: EpisodeFailure, message: impl Into<String>) -> Error {
    Error::episode(&scene.path, index, failure, message)
}

/// The controller of one episode: the scene, its world, the observer, and
/// the state its phases share.
struct Runner<'a> {
    scene: &'a Scene,
    world: &'a mut TwinWorld,
    observer: &'a mut dyn Observer,
    /// Current servo targets per robot.
    targets: Vec<Vec<f64>>,
    /// The whole episode may not simulate longer than this, s.
    episode_limit_s: f64,
    /// Where the wall time goes.
    profile: Profile,
    /// The next step's time step has been chosen (by [`Runner::plan_step`]).
    step_planned: bool,
    /// A rehearsal ([`rehearse_stand_moves`]) logs arm–stand overlaps here,
    /// the first per contact, instead of failing the episode.
    overlaps: Option<Vec<StandMoveOverlap>>,
    /// Per robot, the solver substeps of its contact steps: from
    /// `simulation.solver_iterations`, doubled by the settle's force-balance
    /// check (up to `simulation.max_solver_iterations`), kept for the
    /// robot's later contacts.
    contact_substeps: Vec<usize>,
    /// The contact substeps of the robot touching now.
    substeps_now: usize,
    /// Per robot, the solver's Gauss-Seidel iterations per substep of its
    /// contact steps: 1, doubled by the settle where its needle chatters
    /// (up to [`SETTLE_MAX_PGS_ITERATIONS`]), kept for the robot's later
    /// contacts.
    contact_pgs_iterations: Vec<usize>,
    /// The contact Gauss-Seidel iterations of the robot touching now.
    pgs_iterations_now: usize,
    /// Halvings of the time steps (`dt_s`, `free_motion_dt_s`) the runner
    /// steps at: 0, or the convergence check's re-press ([`Runner::sim`]).
    refinement: u32,
    /// Steps reach the observer (not while the convergence check presses again).
    observing: bool,
    /// The convergence check's press again may not simulate past this, s:
    /// its first press's time plus [`SETTLE_MAX_WATCHDOGS`] × `watchdog_s`
    /// from the same start.
    press_deadline_s: Option<f64>,
}

/// What the settle ends with: the means over its last window.
struct Settled {
    /// The wrist sensor's force along the cup axis (the cups' push on the
    /// needle, normal and friction), mean over the last settle window, N.
    force_n: f64,
    /// The same force across the cup axis, N.
    lateral_force_n: f64,
    /// The needle tip centre, world, m.
    tip_world_m: Vector3<f64>,
    /// The arm's joints (rad, m), in chain order.
    joints: Vec<f64>,
    /// Force mode: the needle tip centre when the cup first pushed back
    /// (world, m).
    landing_world_m: Option<Vector3<f64>>,
    /// The contact substeps the reading was settled at.
    substeps: usize,
    /// The Gauss-Seidel iterations per substep the reading was settled at.
    pgs_iterations: usize,
    /// The contact time step the reading was settled at, s.
    dt_s: f64,
    /// The convergence check's change of the reading from the same press
    /// at twice this time step: the largest joint (rad or m) and the tip
    /// (m); `None` when not checked.
    convergence_change: Option<(f64, f64)>,
}

/// One seeded random stream per source, so that changing one source's
/// model leaves every other source's draws as they were (common random
/// numbers in sweeps): the teaching directions, each robot's encoders, and
/// each stand sensor. All derive from the episode seed.
struct Streams {
    teaching: ChaCha8Rng,
    joints: Vec<ChaCha8Rng>,
    laser: ChaCha8Rng,
    angle: ChaCha8Rng,
    displacement: ChaCha8Rng,
}

impl Streams {
    fn new(seed: u64, robots: usize) -> Streams {
        let stream = |k: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(k);
            rng
        };
        Streams {
            teaching: stream(0),
            laser: stream(1),
            angle: stream(2),
            displacement: stream(3),
            joints: (0..robots as u64).map(|r| stream(16 + r)).collect(),
        }
    }
}

/// Standard gravity, m/s² (the world's gravity is along −z).
pub use crate::scene::GRAVITY_M_PER_S2;

/// Steps over which the settling speed is measured from tip positions.
const SETTLE_WINDOW_STEPS: usize = 50;

/// A settled needle's joints move slower than this, rad/s or m/s. An arm
/// turning about its seated ball comes to rest with a time constant of
/// about 0.1 s (the kincal scene's UR5e): at 2e-5 rad/s it still had 1-2
/// µrad to go, and its readings were 1.4 µrad from a converged reference's.
pub const SETTLE_JOINT_SPEED: f64 = 5e-6;
/// A settled contact force's window mean changes by less than this fraction
/// of the press force (or of the mean, if larger) from one window to the
/// next: a ball pressed into a faceted cone chatters by about 5 % of the
/// force (paper-exp2's SCARA), so a tighter band never holds for long.
pub const SETTLE_FORCE_TOLERANCE: f64 = 0.1;
/// Force mode: the joint servos keep this fraction of their damping.
pub const FORCE_MODE_JOINT_DAMPING_FRACTION: f64 = 0.05;
/// Settled means at rest: the window means' drift times the press's
/// slowest time constant τ bounds the distance an exponential approach
/// still has to go, so the drift limits (`settle_speed_m_per_s`,
/// [`SETTLE_JOINT_SPEED`]) hold for τ up to this and shrink as `1/τ`
/// beyond it, s: the joint limit is 0.25 µrad still to go. The shipped
/// presses' τ (`lateral_damping / lateral_stiffness`, 100 / 2000) is this.
pub const SETTLE_TIME_CONSTANT_FLOOR_S: f64 = 0.05;

/// Settled means at rest, extrapolated: the joints' drift `v` and its decay
/// over the last [`SETTLE_REST_LOOKBACK_S`] (or the press's time constant,
/// if longer), `L`, bound the distance still to travel as
/// `v·L / ln(v_then / v)` (exact for an exponential approach); a settled
/// needle's joints have less than this to go, rad or m (the decay is
/// measured over two windows at least). A ball creeping along the edge of
/// its friction band slows with a time constant of seconds, not the
/// press's (the kincal scene at friction 0.9: about 6.5 s at
/// `contacts[1]`), and the drift limit alone called it at rest 20-30 µrad
/// early.
pub const SETTLE_REST_JOINT: f64 = 1e-6;
/// See [`SETTLE_REST_JOINT`], s.
pub const SETTLE_REST_LOOKBACK_S: f64 = 0.25;
/// A joint drift under this counts as rest whatever its decay (1 µrad in
/// 10 s), rad/s or m/s.
pub const SETTLE_REST_FLOOR: f64 = 1e-7;
/// A joint drift within this many standard errors of the difference of two
/// window means (from the scatter of the last window's samples about their
/// straight line: a pressed ball chatters, more so at finer steps) counts
/// as rest whatever its decay.
pub const SETTLE_REST_NOISE_SIGMAS: f64 = 10.0;

/// The convergence check (`simulation.convergence_check`): a reading is
/// pressed again from the same state (the arm above its cup) at half the
/// time steps, contact and free-motion, and the finer reading stands when
/// no joint moved more than this, rad or m, and the tip no more than
/// [`CONVERGED_TIP_CHANGE_M`]; else the steps halve again, at most
/// [`crate::scene::MAX_REFINEMENTS`] times. The step's error is about first
/// order, so the reading is then within about this of the converged one.
pub const CONVERGED_JOINT_CHANGE: f64 = 5e-7;
/// See [`CONVERGED_JOINT_CHANGE`], m.
pub const CONVERGED_TIP_CHANGE_M: f64 = 5e-7;

/// A settle's watchdog (`watchdog_s`) counts the time in which the needle
/// makes no progress: its tip's window mean moves less than this between
/// two progress checks (m). A ball that still slides into its cup keeps
/// settling: a folded arm's drives drag it (the kincal scene's ur5e at
/// `contacts[11]` with a 5 N press slides its 1 mm teaching error in at
/// 0.12 mm/s, for 8 s).
pub const SETTLE_PROGRESS_M: f64 = 10e-6;
/// Progress checks per `watchdog_s` (see [`SETTLE_PROGRESS_M`]).
pub const SETTLE_PROGRESS_CHECKS: usize = 5;
/// A settle whose joints' drift fell below this fraction of its drift at
/// the last progress (checked every fifth of `watchdog_s`), and by more
/// than the drift's noise, while it is not still, makes progress too: a
/// ball creeping along the edge of its friction band, too slowly for
/// [`SETTLE_PROGRESS_M`], comes to rest (a creep whose drift falls 10 %
/// in several checks still counts).
pub const SETTLE_PROGRESS_DECAY: f64 = 0.9;
pub use crate::scene::SETTLE_MAX_WATCHDOGS;
/// A settle that has not come to rest after this fraction of `watchdog_s`
/// without progress doubles the contact substeps (up to `max_solver_iterations`) and goes
/// on (the kincal scene's longest settle takes 2.4 of its 5 s).
pub const SETTLE_ESCALATE_AFTER: f64 = 0.6;
/// A needle chatters when, over a whole window, the solver leaves its tip
/// moving faster than [`SETTLE_CHATTER_SPEED`] of the settle's tip limit
/// and than this many times the tip's drift: the velocity the solve ends
/// with is not the one that moved the tip (the kincal scene's UR5e at
/// friction 1 in a 45° cup, 5 N and 10 000 N/m, left its tip at 45 mm/s
/// while it drifted 0.16 mm/s, and never rested; its SCARA in a 60° cup at
/// 50 N crept at 15 µm/s, its tip at 0.15 mm/s). The settle then doubles
/// its Gauss-Seidel iterations and starts again.
pub const SETTLE_CHATTER_RATIO: f64 = 10.0;
/// The fraction of the settle's tip limit (`settle_speed_m_per_s`, lower
/// for a slow press) a chattering tip's solver speed exceeds (see
/// [`SETTLE_CHATTER_RATIO`]).
pub const SETTLE_CHATTER_SPEED: f64 = 0.1;
/// The most Gauss-Seidel iterations per substep a chattering settle raises
/// its solver to (rapier's default is 1).
pub const SETTLE_MAX_PGS_ITERATIONS: usize = 8;

/// The settle's force-balance check: at rest the wrist sensor's axial force
/// is the force-mode press's setpoint; a solver that has not converged
/// reads off it (23.5-26 N for a 20 N press at 3 substeps, issue 21), and
/// the settle doubles the contact substeps and settles again while it is
/// further than this fraction of the setpoint.
pub const FORCE_BALANCE_TOLERANCE: f64 = 0.01;

/// A compliant stand is at rest under a settled needle once the load's
/// deflection moves its cup by less than this, m, or than
/// [`CUP_REST_FRACTION`] of the deflection (see `Runner::stand_follows`).
pub const CUP_REST_SHIFT_M: f64 = 1e-7;
/// See [`CUP_REST_SHIFT_M`]: the window-mean force's noise (10-30 mN on a
/// seated needle) moves a soft rod's cup by more than 0.1 µm (0.6-2 µm for
/// EI 332 N·m² at 0.4 m), so the cup rests once it moves less than this
/// fraction of its deflection.
pub const CUP_REST_FRACTION: f64 = 0.01;
/// See [`CUP_REST_SHIFT_M`], rad: the cup turns about its seat, and a turn
/// θ moves the rest of a ball of radius r by about `r·θ/sin α` (0.02 µm
/// for 1.5 mm at 45°), while the window's force noise (1 mN) turns a
/// 0.4 m, EI 664 N·m² rod by 0.1 µrad.
pub const CUP_REST_TURN_RAD: f64 = 1e-5;
/// The most cup moves a settle takes on a compliant stand before it gives up.
pub const MAX_CUP_MOVES: usize = 30;

/// A robot's press's slowest time constant, s: force mode, the lateral
/// impedance's `d/k` (an overdamped spring's slow pole) or the rotational
/// one's; position mode, the servo's.
fn press_time_constant_s(scene: &Scene, robot: usize) -> f64 {
    let robot = &scene.robots[robot];
    let press = robot.press;
    match press.mode {
        PressMode::Force => (press.lateral_damping_n_s_per_m / press.lateral_stiffness_n_per_m)
            .max(press.rotational_damping_nm_s_per_rad / press.rotational_stiffness_nm_per_rad),
        PressMode::Position => robot.servo.damping / robot.servo.stiffness,
    }
}

/// The index of a reading's cup in the world's cups (0: slide, 1: rod).
fn cup_index(cup: &CupReading) -> usize {
    match cup {
        CupReading::Slide { .. } => 0,
        CupReading::Rod { .. } => 1,
    }
}

/// Force mode: the needle is in contact once the cup pushes back with this fraction of the press force.
const CONTACT_FRACTION: f64 = 0.5;

/// Where a contact was taught.
struct Taught {
    /// The taught point (seat point plus teaching error), world, m.
    world_m: Vector3<f64>,
    /// The same point as the controller's nominal model has it (FK of the
    /// taught joints), base frame, m.
    base_m: Vector3<f64>,
    /// The cup axis in the base frame (approach, press and lift-off run along it).
    axis_base: Vector3<f64>,
    /// The needle's direction in the base frame (the cup axis, tilted as planned).
    needle_base: Vector3<f64>,
}
