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

mod press;
pub mod profile;
mod settle;
pub mod world;

use std::time::Instant;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{EpisodeFailure, Error, Result};
use crate::readings::build::scene_document;
use crate::readings::{Contact, Measurement, ReadingsFile};
use crate::robot::needle_joints;
use crate::scene::{FINE_STEP_CLEARANCE_M, PressMode, Scene, SimulationFile};
use crate::sensors::{self, solver_sigma};
use crate::stand::CupReading;
use crate::stand::compliance::CupLoad;
pub use profile::Profile;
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

/// What happened at one contact.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactOutcome {
    /// Index in the plan.
    pub index: usize,
    /// Robot index in the scene.
    pub robot: usize,
    /// The needle tip centre after settling (world, m): its mean over the
    /// settle's last window.
    pub tip_world_m: Vector3<f64>,
    /// Force mode: the needle tip centre when the cup first pushed back
    /// (world, m); `None` for the position press.
    pub landing_world_m: Option<Vector3<f64>>,
    /// The cup's seat point (world, m), from the stand's physical state.
    pub seat_world_m: Vector3<f64>,
    /// The point the robot was taught (world, m).
    pub taught_world_m: Vector3<f64>,
    /// The wrist force sensor's reading along the cup axis: the cup's push
    /// on the needle (normal and friction forces, as vectors), N, mean over
    /// the last settle window (the contact chatters from step to step).
    pub contact_force_n: f64,
    /// The same sensor's force across the cup axis, N.
    pub lateral_force_n: f64,
    /// Time from the start of the descent to the reading, s.
    pub settle_time_s: f64,
    /// True joint coordinates at the reading.
    pub joints_true: Vec<f64>,
    /// Joint readings (through the sensor model).
    pub joints_read: Vec<f64>,
    /// True stand coordinates (slide, angle, length) at the reading.
    pub stand_true: [f64; 3],
    /// Largest contact force on the needle while it lifts off, N.
    pub retract_peak_force_n: f64,
    /// Stand readings (through the sensor models).
    pub stand_read: [f64; 3],
    /// Solver substeps of the contact steps at the reading (the settle's
    /// force-balance check may raise `simulation.solver_iterations`).
    pub solver_substeps: usize,
    /// The contact time step the reading was settled at, s (`dt_s`, or
    /// finer where the convergence check halved it).
    pub contact_dt_s: f64,
    /// The convergence check's change of the reading from the same press
    /// at twice the time steps: the largest joint (rad or m) and the tip
    /// (m); `None` when not checked.
    pub convergence_change: Option<(f64, f64)>,
}

impl ContactOutcome {
    /// Seating error: tip centre minus seat point, m.
    pub fn seating_error_m(&self) -> f64 {
        (self.tip_world_m - self.seat_world_m).norm()
    }
}

/// The result of an episode.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The readings, as a readings file (URDF paths absolute).
    pub readings: ReadingsFile,
    /// Per contact.
    pub contacts: Vec<ContactOutcome>,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Physics steps.
    pub steps: u64,
}

/// An episode's failure at contact `index` of `scene`.
fn contact_error(index: usize, scene: &Scene, failure: EpisodeFailure, message: impl Into<String>) -> Error {
    Error::episode(&scene.path, index, failure, message)
}

/// Rehearses a scene's stand moves in physics as an episode makes them
/// (every arm sent home first, then the stand driven to the contact's pose
/// and locked), without touching: every contact whose stand move makes an arm
/// link overlap the stand, the first overlap of each. Errors are those of the
/// moves themselves (a pose outside the stand's ranges, the watchdog).
///
/// The arms only hold their home poses, so inertias the twin would refuse
/// are balanced for the rehearsal ([`Scene::with_balanced_inertias`]).
pub fn rehearse_stand_moves(scene: &Scene) -> Result<Vec<StandMoveOverlap>> {
    let balanced;
    let scene = if scene.has_unphysical_inertias() {
        balanced = scene.with_balanced_inertias();
        &balanced
    } else {
        scene
    };
    let mut world = TwinWorld::build(scene)?;
    let mut observer = NoObserver;
    let mut runner = Runner {
        scene,
        world: &mut world,
        observer: &mut observer,
        targets: scene.robots.iter().map(|r| r.home_joints.clone()).collect(),
        episode_limit_s: episode_limit_s(scene),
        profile: Profile::default(),
        step_planned: false,
        contact_substeps: vec![scene.simulation.solver_iterations; scene.robots.len()],
        substeps_now: scene.simulation.solver_iterations,
        refinement: 0,
        observing: true,
        press_deadline_s: None,
        overlaps: Some(Vec::new()),
    };
    let mut stand_pose: Option<StandGoal> = None;
    for index in 0..scene.contacts.len() {
        stand_pose = Some(runner.stand_for(index, stand_pose)?);
    }
    Ok(runner.overlaps.unwrap_or_default())
}

/// Runs the episode of `scene` with random draws seeded by `seed`.
pub fn run_episode(scene: &Scene, seed: u64, observer: &mut dyn Observer) -> Result<Episode> {
    run_episode_profiled(scene, seed, observer).map(|(episode, _)| episode)
}

/// [`run_episode`], with where its wall time went, per phase.
pub fn run_episode_profiled(scene: &Scene, seed: u64, observer: &mut dyn Observer) -> Result<(Episode, Profile)> {
    let mut world = TwinWorld::build(scene)?;
    let mut streams = Streams::new(seed, scene.robots.len());
    let mut runner = Runner {
        scene,
        world: &mut world,
        observer,
        targets: Vec::new(),
        episode_limit_s: episode_limit_s(scene),
        profile: Profile::default(),
        step_planned: false,
        contact_substeps: vec![scene.simulation.solver_iterations; scene.robots.len()],
        substeps_now: scene.simulation.solver_iterations,
        refinement: 0,
        observing: true,
        press_deadline_s: None,
        overlaps: None,
    };
    runner.profile.start();
    runner.targets = scene.robots.iter().map(|r| r.home_joints.clone()).collect();
    let mut outcomes = Vec::with_capacity(scene.contacts.len());
    let mut stand_pose: Option<StandGoal> = None;
    for (index, planned) in scene.contacts.iter().enumerate() {
        let goal = runner.stand_for(index, stand_pose)?;
        stand_pose = Some(goal);
        let outcome = runner.touch(index, &mut streams)?;
        runner.observer.on_contact(runner.world, &outcome);
        outcomes.push(outcome);
        let next_same = scene
            .contacts
            .get(index + 1)
            .is_some_and(|next| next.robot == planned.robot && stand_goal(&next.reading, stand_pose) == goal);
        if !next_same {
            let home = scene.robots[planned.robot].home_joints.clone();
            runner.move_joints(index, planned.robot, &home, Phase::Retract)?;
        }
    }
    let profile = runner.profile;
    let readings = readings_file(scene, &outcomes, seed);
    let episode = Episode {
        readings,
        contacts: outcomes,
        sim_time_s: world.time_s,
        steps: world.steps,
    };
    Ok((episode, profile))
}

/// The longest an episode may simulate: `watchdog_s` for every phase it can
/// run (per contact: the arms home, the stand move, approach, descent,
/// settle, retract), s ([`crate::scene::episode_limit_s`]; the scene keeps
/// its solver substeps within [`crate::scene::MAX_EPISODE_SUBSTEPS`]).
pub fn episode_limit_s(scene: &Scene) -> f64 {
    crate::scene::episode_limit_s(&scene.simulation, scene.robots.len(), scene.contacts.len())
}

/// Where the stand is sent for a contact, in what its sensors read.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StandGoal {
    /// Table along the rail, m.
    slide_m: f64,
    /// Pivot angle, rad.
    rod_angle_rad: f64,
    /// Rod length, m; `None`: keep the rod as it is (a slide-cup contact
    /// before any rod contact fixed it).
    rod_length_m: Option<f64>,
}

/// The stand pose a contact needs; a slide-cup contact keeps the rod where it is.
fn stand_goal(reading: &CupReading, current: Option<StandGoal>) -> StandGoal {
    match *reading {
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => StandGoal {
            slide_m,
            rod_angle_rad,
            rod_length_m: Some(rod_length_m),
        },
        CupReading::Slide { slide_m } => StandGoal {
            slide_m,
            ..current.unwrap_or(StandGoal {
                slide_m,
                rod_angle_rad: 0.0,
                rod_length_m: None,
            })
        },
    }
}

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
    /// Halvings of the time steps (`dt_s`, `free_motion_dt_s`) the runner
    /// steps at: 0, or the convergence check's re-press ([`Runner::sim`]).
    refinement: u32,
    /// Steps reach the observer (not while the convergence check presses again).
    observing: bool,
    /// The convergence check's press again may not simulate past this, s:
    /// its first press's time plus `watchdog_s` from the same start.
    press_deadline_s: Option<f64>,
}

/// An arm link overlapping the stand while the stand moved for a contact.
#[derive(Debug, Clone, PartialEq)]
pub struct StandMoveOverlap {
    /// The contact whose stand move it was.
    pub contact: usize,
    /// What overlapped, where and when.
    pub message: String,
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

/// A settled needle's joints move slower than this, rad/s or m/s.
pub const SETTLE_JOINT_SPEED: f64 = 2e-5;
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
/// beyond it, s: the joint limit is 1 µrad still to go. The shipped
/// presses' τ (`lateral_damping / lateral_stiffness`, 100 / 2000) is this.
pub const SETTLE_TIME_CONSTANT_FLOOR_S: f64 = 0.05;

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
/// A settle that makes progress ends in the watchdog after this many
/// `watchdog_s` in all (the episode's own bound, `watchdog_s` per phase,
/// holds too).
pub const SETTLE_MAX_WATCHDOGS: usize = 6;
/// A settle that has not come to rest after this fraction of `watchdog_s`
/// doubles the contact substeps (up to `max_solver_iterations`) and goes
/// on (the kincal scene's longest settle takes 2.4 of its 5 s).
pub const SETTLE_ESCALATE_AFTER: f64 = 0.6;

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

/// A stand move ends once every joint is within `simulation.stand_lock_tolerance`
/// of its goal and moves slower than this, m/s or rad/s, or ten times the
/// tolerance per second if less (or the stand sleeps).
const STAND_REST_SPEED: f64 = 1e-5;

/// A stand move stalled short of its tolerance, slower than this (m/s or
/// rad/s) for [`STAND_STALL_S`], moves its motors' targets by the remaining error over
/// [`STAND_INTEGRAL_TIME_S`]: the motors' springs (200 rad/s, critically
/// damped) approach a goal at about 200 × the remaining error, so a stand
/// on its way is faster than this until it is within its tolerance.
const STAND_INTEGRAL_SPEED: f64 = 1e-3;
/// The stand's integral action's time constant, s.
const STAND_INTEGRAL_TIME_S: f64 = 0.05;
/// A stand move stalls once slower than [`STAND_INTEGRAL_SPEED`] short of
/// its tolerance for this long, s; then the integral action starts.
const STAND_STALL_S: f64 = 1.0;

/// Force mode: the needle is in contact once the cup pushes back with this fraction of the press force.
const CONTACT_FRACTION: f64 = 0.5;

/// How often (in steps) arm-stand overlaps are checked: every step, as a
/// graze shorter than a few steps would otherwise go unseen.
const OVERLAP_CHECK_EVERY: u64 = 1;

impl Runner<'_> {
    fn step(&mut self, contact: usize, phase: Phase) -> Result<()> {
        if self.world.time_s > self.episode_limit_s {
            return Err(contact_error(
                contact,
                self.scene,
                EpisodeFailure::Watchdog,
                format!(
                    "watchdog: the episode ran past {:.1} s of simulated time (watchdog_s for each of its phases) during {}",
                    self.episode_limit_s,
                    phase.name()
                ),
            ));
        }
        if let Some(deadline_s) = self.press_deadline_s.filter(|&d| self.world.time_s > d) {
            return Err(contact_error(
                contact,
                self.scene,
                EpisodeFailure::Watchdog,
                format!(
                    "watchdog: the convergence check's press ran past {deadline_s:.3} s of simulated time (the \
                     first press's time plus watchdog_s) during {}",
                    phase.name()
                ),
            ));
        }
        if !self.step_planned {
            self.plan_step(phase);
        }
        self.step_planned = false;
        let step_started = Instant::now();
        self.world.step();
        let physics = step_started.elapsed();
        let stages = self.world.stage_times();
        let observer_started = Instant::now();
        if self.observing {
            self.observer.on_step(self.world, contact, phase);
        }
        let observer = observer_started.elapsed();
        let overlap_started = Instant::now();
        let overlap = if self.world.steps.is_multiple_of(OVERLAP_CHECK_EVERY) {
            self.world.arm_stand_overlap()
        } else {
            None
        };
        self.profile.book_step(&profile::StepTimes {
            phase,
            dt_s: self.world.dt_s(),
            started: step_started,
            physics,
            stages,
            overlap: overlap_started.elapsed(),
            observer,
            awake_bodies: self.world.awake_bodies(),
        });
        if let Some((arm, link, part)) = overlap {
            let message = format!(
                "robot '{}' link '{link}' collides with the stand ({part}) during {} at t = {:.3} s",
                self.scene.robots[arm].name,
                phase.name(),
                self.world.time_s
            );
            match &mut self.overlaps {
                Some(log) if log.last().is_some_and(|o| o.contact == contact) => {}
                Some(log) => log.push(StandMoveOverlap { contact, message }),
                None => return Err(contact_error(contact, self.scene, EpisodeFailure::Collision, message)),
            }
        }
        Ok(())
    }

    /// Sets a robot's servo targets to `q` plus gravity compensation from its
    /// nominal model (the controller's feedforward: `q + τ_gravity / k`).
    fn command(&mut self, robot: usize, q: &[f64]) -> Result<()> {
        let torques = self.gravity_torques(robot, q)?;
        let (stiffness, _) = self.world.arms[robot].gains;
        let command: Vec<f64> = q.iter().zip(&torques).map(|(q, tau)| q + tau / stiffness).collect();
        self.world.set_arm_targets(robot, &command);
        Ok(())
    }

    /// The nominal tip stiffness along `axis_base` at `q`, N/m:
    /// `1 / (aᵀ·J·K⁻¹·Jᵀ·a)` with the servo stiffness K on every joint.
    fn axis_stiffness(&self, robot: usize, q: &[f64], axis_base: &Vector3<f64>) -> Result<f64> {
        let robot_scene = &self.scene.robots[robot];
        let (_, jacobian) = robot_scene.nominal.chain.position_jacobian(q)?;
        let (stiffness, _) = robot_scene.servo.gains(true);
        let compliance = &jacobian * jacobian.transpose() / stiffness;
        Ok(1.0 / axis_base.dot(&(compliance * axis_base)).max(1e-12))
    }

    /// The scene's simulation settings with the time steps (`dt_s`,
    /// `free_motion_dt_s`) halved [`Runner::refinement`] times.
    fn sim(&self) -> SimulationFile {
        let sim = self.scene.simulation;
        if self.refinement == 0 {
            return sim;
        }
        let scale = 0.5_f64.powi(self.refinement as i32);
        SimulationFile {
            dt_s: sim.dt_s * scale,
            free_motion_dt_s: Some(sim.free_motion_dt_s() * scale),
            ..sim
        }
    }

    /// Steps of `seconds` at the contact time step `dt_s`.
    fn steps_for(&self, seconds: f64) -> usize {
        (seconds / self.sim().dt_s).ceil().max(1.0) as usize
    }

    /// Chooses the next step's length and returns it, s: `dt_s` (in
    /// `solver_iterations` substeps) while a needle settles and while one is
    /// near a cup (closer than [`FINE_STEP_CLEARANCE_M`] plus twice what the
    /// fastest needle covers in a free-motion step), `free_motion_dt_s`
    /// otherwise: in `free_motion_substeps` substeps for the arms (their
    /// servos are implicit, stable at any step), in substeps no longer than
    /// `dt_s` while the stand moves. The controllers run once per step, so a
    /// force-mode descent far above the cup runs its law at
    /// `1/free_motion_dt_s`; contacts always see `dt_s`.
    fn plan_step(&mut self, phase: Phase) -> f64 {
        let sim = self.sim();
        let free_dt = sim.free_motion_dt_s();
        let fine = (sim.dt_s, self.substeps_now);
        let (dt, substeps) = if free_dt <= sim.dt_s || matches!(phase, Phase::Settle) {
            fine
        } else {
            let fastest = (0..self.world.arms.len())
                .map(|arm| self.world.tip_speed(arm))
                .fold(0.0, f64::max);
            let margin = FINE_STEP_CLEARANCE_M + 2.0 * fastest * free_dt;
            if self.world.needle_cup_clearance_m() < margin {
                fine
            } else if matches!(phase, Phase::StandMove) {
                (free_dt, sim.stand_move_substeps())
            } else {
                (free_dt, sim.free_motion_substeps)
            }
        };
        self.world.set_step(dt, substeps);
        self.step_planned = true;
        dt
    }

    /// The stand pose of contact `index` from the current one: where it
    /// differs, every arm goes home first and the stand moves there.
    fn stand_for(&mut self, index: usize, current: Option<StandGoal>) -> Result<StandGoal> {
        let goal = stand_goal(&self.scene.contacts[index].reading, current);
        if current != Some(goal) {
            for robot in 0..self.scene.robots.len() {
                let home = self.scene.robots[robot].home_joints.clone();
                self.move_joints(index, robot, &home, Phase::Retract)?;
            }
            self.move_stand(index, goal)?;
        }
        Ok(goal)
    }

    fn move_stand(&mut self, contact: usize, goal: StandGoal) -> Result<()> {
        // The plan is in what the sensors read; the stand drives its physical
        // joints to where they read it (as-built laser and rod zero). The
        // readings are whatever the locked stand reads. Without a rod length,
        // the rod stays where it is.
        let now = self.world.stand_coordinates();
        let sensed_length = goal.rod_length_m.unwrap_or_else(|| self.scene.sensed_stand(now)[2]);
        let mut physical = self
            .scene
            .physical_stand([goal.slide_m, goal.rod_angle_rad, sensed_length]);
        if goal.rod_length_m.is_none() {
            // The rod stays where it is; a rod resting on its stop sits a few
            // fm past it (the joint limit is a constraint), which is no move.
            let [lower, upper] = self.scene.rod_length_range_m;
            physical[2] = now[2].clamp(lower, upper);
        }
        let goal = physical;
        let ranges = [
            ("slide_m", "rail travel", self.scene.rail_travel_m),
            ("rod_angle_rad", "rod angle range", self.scene.rod_angle_range_rad),
            ("rod_length_m", "rod length range", self.scene.rod_length_range_m),
        ];
        for ((name, what, range), value) in ranges.iter().zip(goal) {
            if value < range[0] || value > range[1] {
                return Err(contact_error(
                    contact,
                    self.scene,
                    EpisodeFailure::Unreachable,
                    format!(
                        "the stand cannot reach {name} = {value}: outside the {what} [{}, {}]",
                        range[0], range[1]
                    ),
                ));
            }
        }
        // `simulation.stand_lock_tolerance`: tighter with the convergence
        // check, so that where the stand locks does not depend on its step.
        let lock_tolerance = self.scene.simulation.stand_lock_tolerance();
        let tolerance = [lock_tolerance; 3];
        let rest_speed = STAND_REST_SPEED.min(10.0 * lock_tolerance);
        self.world.command_stand(goal, false);
        let deadline_s = self.world.time_s + self.sim().watchdog_s;
        // The integral action's offset of the motors' targets from the goal,
        // and since when the stand has been slow short of its goal, s.
        let mut offset = [0.0; 3];
        let mut stalled_since_s: Option<f64> = None;
        while self.world.time_s < deadline_s {
            self.world.guide_table();
            self.step(contact, Phase::StandMove)?;
            let now = self.world.stand_coordinates();
            let close = (0..3).all(|i| (now[i] - goal[i]).abs() < tolerance[i]);
            // A stand that rapier put to sleep keeps its last joint
            // velocity on record, but it is still.
            if close && (self.world.stand_speed() < rest_speed || self.world.stand_is_sleeping()) {
                self.world.command_stand(goal, true);
                return Ok(());
            }
            // A load the motors' springs hold short of the goal (a tilted
            // pivot's rod under its weight: 1.8e-5 rad at a 0.02 rad tilt)
            // is taken up by integral action once the stand has stalled
            // there; a stand that reaches its goal never has it.
            let slow = !close && self.world.stand_speed() < STAND_INTEGRAL_SPEED;
            stalled_since_s = if slow {
                stalled_since_s.or(Some(self.world.time_s))
            } else {
                None
            };
            if stalled_since_s.is_some_and(|since_s| self.world.time_s - since_s >= STAND_STALL_S) {
                let dt_s = self.world.dt_s();
                for i in 0..3 {
                    offset[i] += (goal[i] - now[i]) * dt_s / STAND_INTEGRAL_TIME_S;
                }
                self.world.retarget_stand([0, 1, 2].map(|i| goal[i] + offset[i]));
            }
        }
        let now = self.world.stand_coordinates();
        Err(contact_error(
            contact,
            self.scene,
            EpisodeFailure::Watchdog,
            format!(
                "watchdog: the stand did not reach slide {:.4} m, angle {:.4} rad, length {:.4} m within {} s (at {:.6}, \
                 {:.6}, {:.6}: off by {:.1e}, {:.1e}, {:.1e}, limit {:.0e}; its joints moving {:.1e} per s, limit {:.0e})",
                goal[0],
                goal[1],
                goal[2],
                self.sim().watchdog_s,
                now[0],
                now[1],
                now[2],
                (now[0] - goal[0]).abs(),
                (now[1] - goal[1]).abs(),
                (now[2] - goal[2]).abs(),
                tolerance[0],
                self.world.stand_speed(),
                rest_speed
            ),
        ))
    }

    /// A smooth joint-space move of one robot's servo targets.
    fn move_joints(&mut self, contact: usize, robot: usize, goal: &[f64], phase: Phase) -> Result<()> {
        let start = self.targets[robot].clone();
        let distance = start.iter().zip(goal).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if distance < 1e-12 {
            return Ok(());
        }
        let start_s = self.world.time_s;
        let duration_s = self.sim().move_time_s;
        loop {
            // The target where the trajectory is at the end of this step.
            let dt = self.plan_step(phase);
            let s = ((self.world.time_s + dt - start_s) / duration_s).min(1.0);
            let blend = s * s * (3.0 - 2.0 * s);
            let q: Vec<f64> = start.iter().zip(goal).map(|(a, b)| a + (b - a) * blend).collect();
            self.command(robot, &q)?;
            self.step(contact, phase)?;
            if s >= 1.0 {
                break;
            }
        }
        self.targets[robot] = goal.to_vec();
        Ok(())
    }

    /// Joint targets (nominal model) for the needle tip at `base_point`, as a contact error.
    fn ik(
        &self,
        contact: usize,
        robot: usize,
        base_point: &Vector3<f64>,
        axis_base: &Vector3<f64>,
        start: &[f64],
    ) -> Result<Vec<f64>> {
        needle_joints(&self.scene.robots[robot].nominal.chain, base_point, axis_base, start).map_err(|e| {
            contact_error(
                contact,
                self.scene,
                EpisodeFailure::Unreachable,
                format!(
                    "robot '{}' cannot reach its taught cup position: {e}",
                    self.scene.robots[robot].name
                ),
            )
        })
    }

    /// Position mode: descend along the axis (soft servo, if any) with the
    /// servo target driven `press_force_n / k_axis` past the taught point,
    /// then settle.
    fn press_in_position_mode(
        &mut self,
        index: usize,
        robot: usize,
        taught: &Taught,
        above: Vec<f64>,
    ) -> Result<Settled> {
        let (taught_base, axis_base) = (&taught.base_m, &taught.axis_base);
        let scene = self.scene;
        let sim = self.sim();
        let robot_scene = &scene.robots[robot];
        self.world.set_arm_gains(robot, robot_scene.servo.gains(true));
        let press_depth_m = sim.press_force_n / self.axis_stiffness(robot, &above, axis_base)?;
        let travel = sim.approach_height_m + press_depth_m;
        let descent_s = travel / sim.descent_speed_m_per_s;
        if !descent_s.is_finite() || descent_s > sim.watchdog_s {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::Watchdog,
                format!(
                    "watchdog: the descent of '{}' would take {descent_s:.3} s ({travel:.4} m at {} m/s), longer than watchdog_s = {} s",
                    robot_scene.name, sim.descent_speed_m_per_s, sim.watchdog_s
                ),
            ));
        }
        let start_s = self.world.time_s;
        let mut q = above;
        loop {
            let dt = self.plan_step(Phase::Descend);
            let s = ((self.world.time_s + dt - start_s) / descent_s).min(1.0);
            let height = sim.approach_height_m - travel * s;
            q = self.ik(
                index,
                robot,
                &(taught_base + axis_base * height),
                &taught.needle_base,
                &q,
            )?;
            self.command(robot, &q)?;
            self.step(index, Phase::Descend)?;
            if s >= 1.0 {
                break;
            }
        }
        self.targets[robot] = q.clone();
        let axis_world = robot_scene.world_from_base.rotation * axis_base;
        self.settle(
            index,
            robot,
            &axis_world,
            sim.press_force_n,
            &mut |runner: &mut Runner| runner.command(robot, &q),
        )
    }

    /// The seat point of `cup` in the world where the as-built stand is now
    /// (a compliant stand's cup where its load moved it), m.
    fn seat_world_m(&self, cup: &CupReading) -> Vector3<f64> {
        let reading = cup.at_coordinates(self.world.stand_coordinates());
        let seat = self
            .scene
            .physical_seat_point_in(&self.scene.world_from_stand, &reading);
        if self.scene.stand_compliance.is_rigid() {
            seat
        } else {
            seat + self.world.cup_motion(cup_index(cup)).shift_m
        }
    }

    /// Holds the servo targets until the arm is at rest (tip slower than
    /// `settle_speed_m_per_s`), as a controller does before it switches
    /// to force mode; bounded by the watchdog.
    fn come_to_rest(&mut self, index: usize, robot: usize) -> Result<()> {
        let sim = self.sim();
        let deadline_s = self.world.time_s + sim.watchdog_s;
        while self.world.time_s < deadline_s {
            if self.world.tip_speed(robot) < sim.settle_speed_m_per_s {
                return Ok(());
            }
            self.step(index, Phase::Approach)?;
        }
        Err(contact_error(
            index,
            self.scene,
            EpisodeFailure::Watchdog,
            format!(
                "watchdog: the arm '{}' did not come to rest above the cup within {} s",
                self.scene.robots[robot].name, sim.watchdog_s
            ),
        ))
    }

    /// The nominal gravity torques of a robot at `q` (its controller's model).
    fn gravity_torques(&self, robot: usize, q: &[f64]) -> Result<Vec<f64>> {
        let robot_scene = &self.scene.robots[robot];
        let model = &robot_scene.nominal;
        let mass_of = |name: &str| {
            model.links.get(name).map(|link| {
                (
                    link.inertial.link_from_inertial.translation.vector,
                    link.inertial.mass_kg,
                )
            })
        };
        let gravity = robot_scene.world_from_base.rotation.inverse() * Vector3::new(0.0, 0.0, -GRAVITY_M_PER_S2);
        model.chain.gravity_torques(q, &mass_of, &gravity)
    }

    /// A compliant stand at a settled needle: loads the touched cup with the
    /// window's mean force of the needle on it (at the ball's mean centre)
    /// and returns whether the cup moves by more than [`CUP_REST_SHIFT_M`] or
    /// [`CUP_REST_TURN_RAD`] under it (then the needle settles anew: a
    /// fixed-point iteration to the stand's and the arm's static
    /// equilibrium). False for a rigid stand.
    fn stand_follows(&mut self, index: usize, tip_world_m: &Vector3<f64>, force_on_needle_n: &Vector3<f64>) -> bool {
        if self.scene.stand_compliance.is_rigid() {
            return false;
        }
        let cup = cup_index(&self.scene.contacts[index].reading);
        let mut loads = [CupLoad::NONE; 2];
        loads[cup] = CupLoad {
            force_n: -force_on_needle_n,
            at_m: *tip_world_m,
        };
        let moved = self.world.load_cups(&loads);
        moved.shift_m > CUP_REST_SHIFT_M.max(CUP_REST_FRACTION * moved.deflection_m)
            || moved.turn_rad > CUP_REST_TURN_RAD.max(CUP_REST_FRACTION * moved.deflection_rad)
    }

    /// One contact: teach, approach, press and settle, read the sensors, lift off.
    fn touch(&mut self, index: usize, streams: &mut Streams) -> Result<ContactOutcome> {
        let robot = self.scene.contacts[index].robot;
        self.substeps_now = self.contact_substeps[robot];
        let taught = self.teach(index, robot, streams)?;
        let above = self.approach(index, robot, &taught)?;
        let descent_start = self.world.time_s;
        let settled = self.press(index, robot, &taught, above)?;
        let outcome = self.record(index, robot, streams, &taught, &settled, descent_start);
        let retract_peak_force_n = self.lift_off(index, robot, &taught)?;
        Ok(ContactOutcome {
            retract_peak_force_n,
            ..outcome
        })
    }

    /// Teaching: the operator jogs the physical (as-built) robot until the
    /// needle is at the true seat point plus the teaching error (a fixed
    /// distance in a random direction across the cup axis) and stores its
    /// joints; the controller plans from there in its nominal model, so the
    /// as-built error and the teaching offset are one physical offset, as on
    /// a real cell.
    fn teach(&mut self, index: usize, robot: usize, streams: &mut Streams) -> Result<Taught> {
        let scene = self.scene;
        let robot_scene = &scene.robots[robot];
        // The true seat point and cup axis, from the stand's physical state.
        let seat_world = self.seat_world_m(&scene.contacts[index].reading);
        let axis_world = scene.world_from_stand.rotation * Vector3::z();
        let across = axis_world
            .cross(&Vector3::x())
            .try_normalize(1e-9)
            .unwrap_or_else(|| axis_world.cross(&Vector3::y()).normalize());
        let across2 = axis_world.cross(&across);
        let direction: f64 = streams.teaching.random::<f64>() * std::f64::consts::TAU;
        let taught_world = seat_world + scene.teaching_error_m * (across * direction.cos() + across2 * direction.sin());
        let base_from_world = robot_scene.world_from_base.inverse();
        let taught_true_base = base_from_world.transform_point(&taught_world.into()).coords;
        let axis_base = base_from_world.rotation * axis_world;
        let needle_base = scene.needle_axis_base(robot, &scene.contacts[index]);
        let start = self.targets[robot].clone();
        let taught_joints =
            needle_joints(&robot_scene.as_built, &taught_true_base, &needle_base, &start).map_err(|e| {
                contact_error(
                    index,
                    scene,
                    EpisodeFailure::Unreachable,
                    format!("robot '{}' cannot reach its taught cup position: {e}", robot_scene.name),
                )
            })?;
        let taught_base = robot_scene.nominal.chain.forward(&taught_joints)?.translation.vector;
        Ok(Taught {
            world_m: taught_world,
            base_m: taught_base,
            axis_base,
            needle_base,
        })
    }

    /// Moves above the taught point (nominal IK); returns the joints there.
    fn approach(&mut self, index: usize, robot: usize, taught: &Taught) -> Result<Vec<f64>> {
        let scene = self.scene;
        let robot_scene = &scene.robots[robot];
        let start = self.targets[robot].clone();
        let above = self.ik(
            index,
            robot,
            &(taught.base_m + taught.axis_base * scene.simulation.approach_height_m),
            &taught.needle_base,
            &start,
        )?;
        if let Some((j, value)) = robot_scene.nominal.chain.first_out_of_limits(&above) {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::Unreachable,
                format!(
                    "joint {j} of robot '{}' would be at {value}, outside its limits",
                    robot_scene.name
                ),
            ));
        }
        self.move_joints(index, robot, &above, Phase::Approach)?;
        Ok(above)
    }

    /// Presses and settles: force mode (impedance in the cup frame) or the
    /// position servo; with `simulation.convergence_check`, until the
    /// reading stays under finer time steps ([`Runner::press_converged`]).
    fn press(&mut self, index: usize, robot: usize, taught: &Taught, above: Vec<f64>) -> Result<Settled> {
        let scene = self.scene;
        let robot_scene = &scene.robots[robot];
        let settled = if scene.simulation.convergence_check {
            self.press_converged(index, robot, taught, &above)?
        } else {
            self.press_once(index, robot, taught, above)?
        };
        if settled.force_n <= 0.0 {
            return Err(contact_error(
                index,
                scene,
                EpisodeFailure::MissedCup,
                format!(
                    "the needle of '{}' settled without touching the cup (teaching error {} m against a rim radius of {} m?)",
                    robot_scene.name, scene.teaching_error_m, scene.cup.rim_radius_m
                ),
            ));
        }
        Ok(settled)
    }

    /// One press, at the runner's time steps.
    fn press_once(&mut self, index: usize, robot: usize, taught: &Taught, above: Vec<f64>) -> Result<Settled> {
        match self.scene.robots[robot].press.mode {
            PressMode::Force => {
                let reference = self.ik(index, robot, &taught.base_m, &taught.needle_base, &above)?;
                self.come_to_rest(index, robot)?;
                self.press_in_force_mode(index, robot, &taught.base_m, &taught.axis_base, &reference)
            }
            PressMode::Position => self.press_in_position_mode(index, robot, taught, above),
        }
    }

    /// The convergence check ([`CONVERGED_JOINT_CHANGE`]): the press at the
    /// scene's steps (what the observer sees), then again from the same
    /// state (world, servo targets, substeps) at half the steps, unobserved,
    /// until the reading moves less than the check's tolerance or the steps
    /// have halved [`crate::scene::MAX_REFINEMENTS`] times. The rest of
    /// the episode goes on from the finest press, on the observed press's
    /// clock (both end at rest). Each press is bounded by its own watchdogs.
    fn press_converged(&mut self, index: usize, robot: usize, taught: &Taught, above: &[f64]) -> Result<Settled> {
        let start = (
            self.world.clone(),
            self.targets.clone(),
            self.contact_substeps.clone(),
            self.substeps_now,
        );
        let mut settled = self.press_once(index, robot, taught, above.to_vec())?;
        let observed_clock = (self.world.time_s, self.world.steps);
        self.press_deadline_s = Some(self.world.time_s + self.scene.simulation.watchdog_s);
        let mut outcome = Ok(());
        for refinement in 1..=crate::scene::MAX_REFINEMENTS {
            *self.world = start.0.clone();
            self.targets.clone_from(&start.1);
            self.contact_substeps.clone_from(&start.2);
            self.substeps_now = start.3;
            self.refinement = refinement;
            self.observing = false;
            let finer = match self.press_once(index, robot, taught, above.to_vec()) {
                Ok(finer) => finer,
                Err(Error::Episode {
                    path,
                    contact,
                    failure,
                    message,
                }) => {
                    let step_ms = self.sim().dt_s * 1e3;
                    outcome = Err(Error::Episode {
                        path,
                        contact,
                        failure,
                        message: format!("{message} (the convergence check's press at a {step_ms} ms contact step)"),
                    });
                    break;
                }
                Err(error) => {
                    outcome = Err(error);
                    break;
                }
            };
            let joint_change = finer
                .joints
                .iter()
                .zip(&settled.joints)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let tip_change = (finer.tip_world_m - settled.tip_world_m).norm();
            settled = Settled {
                convergence_change: Some((joint_change, tip_change)),
                ..finer
            };
            if joint_change <= CONVERGED_JOINT_CHANGE && tip_change <= CONVERGED_TIP_CHANGE_M {
                break;
            }
        }
        self.refinement = 0;
        self.observing = true;
        self.press_deadline_s = None;
        outcome?;
        (self.world.time_s, self.world.steps) = observed_clock;
        // The finest press's substeps are where the robot's next contact starts.
        self.substeps_now = self.contact_substeps[robot];
        Ok(settled)
    }

    /// Reads every joint and stand coordinate through its sensor model (each
    /// source from its own stream) and the seat point where the cup is now
    /// (the locked stand holds its cups on fixed bodies where it locked).
    fn record(
        &mut self,
        index: usize,
        robot: usize,
        streams: &mut Streams,
        taught: &Taught,
        settled: &Settled,
        descent_start_s: f64,
    ) -> ContactOutcome {
        let scene = self.scene;
        self.observer.on_step(self.world, index, Phase::Record);
        let joints_true = settled.joints.clone();
        let joints_read = joints_true
            .iter()
            .zip(&scene.robots[robot].nominal.chain.joints)
            .map(|(q, joint)| sensors::read_joint(&scene.sensors.joint, joint, *q, &mut streams.joints[robot]))
            .collect();
        let stand_true = self.world.stand_coordinates();
        let sensed = scene.sensed_stand(stand_true);
        let stand_read = [
            sensors::read(&scene.sensors.laser, sensed[0], &mut streams.laser),
            sensors::read(&scene.sensors.angle, sensed[1], &mut streams.angle),
            sensors::read(&scene.sensors.displacement, sensed[2], &mut streams.displacement),
        ];
        ContactOutcome {
            index,
            robot,
            tip_world_m: settled.tip_world_m,
            landing_world_m: settled.landing_world_m,
            seat_world_m: self.seat_world_m(&scene.contacts[index].reading),
            taught_world_m: taught.world_m,
            contact_force_n: settled.force_n,
            lateral_force_n: settled.lateral_force_n,
            settle_time_s: self.world.time_s - descent_start_s,
            joints_true,
            joints_read,
            stand_true,
            stand_read,
            retract_peak_force_n: 0.0,
            solver_substeps: settled.substeps,
            contact_dt_s: settled.dt_s,
            convergence_change: settled.convergence_change,
        }
    }

    /// Lifts off to above the cup, stiff again: from where the arm is (not
    /// from a press target below the cup, which would jerk it down), with
    /// the load taken over smoothly. Returns the largest contact force on the
    /// needle meanwhile, N.
    fn lift_off(&mut self, index: usize, robot: usize, taught: &Taught) -> Result<f64> {
        let sim = self.sim();
        let joints_now = self.world.arm_joints(robot);
        self.world.set_arm_joint_torques(robot, None);
        self.world
            .set_arm_gains(robot, self.scene.robots[robot].servo.gains(false));
        self.targets[robot] = joints_now.clone();
        let q_above = self.ik(
            index,
            robot,
            &(taught.base_m + taught.axis_base * sim.approach_height_m),
            &taught.needle_base,
            &joints_now,
        )?;
        let lift_s = sim.approach_height_m / sim.descent_speed_m_per_s / 2.0;
        let start_s = self.world.time_s;
        let from = joints_now;
        let mut peak_force_n: f64 = 0.0;
        loop {
            let dt = self.plan_step(Phase::Retract);
            let s = ((self.world.time_s + dt - start_s) / lift_s).min(1.0);
            let q: Vec<f64> = from.iter().zip(&q_above).map(|(a, b)| a + (b - a) * s).collect();
            self.command(robot, &q)?;
            self.step(index, Phase::Retract)?;
            peak_force_n = peak_force_n.max(self.world.needle_force_n(robot));
            if s >= 1.0 {
                break;
            }
        }
        self.targets[robot] = q_above;
        Ok(peak_force_n)
    }
}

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

impl ContactOutcome {
    /// The contact as its readings record it: the planned cup at the stand's
    /// read values, and the joint readings.
    pub fn contact(&self, scene: &Scene) -> Contact {
        Contact {
            robot: scene.robots[self.robot].name.clone(),
            reading: scene.contacts[self.index].reading.at_coordinates(self.stand_read),
            measurement: Measurement::Joints(self.joints_read.clone()),
        }
    }

    /// What the twin knows of the contact beyond its readings (a contact's
    /// `meta`): true tip, seat and taught points (world, m), seating error,
    /// forces, settle time, true joints and stand coordinates.
    pub fn meta(&self) -> serde_json::Value {
        let v = |x: &Vector3<f64>| [x.x, x.y, x.z];
        let mut meta = serde_json::json!({
            "true_tip_world_m": v(&self.tip_world_m),
            "seat_point_world_m": v(&self.seat_world_m),
            "taught_point_world_m": v(&self.taught_world_m),
            "seating_error_m": self.seating_error_m(),
            "contact_force_n": self.contact_force_n,
            "lateral_force_n": self.lateral_force_n,
            "settle_time_s": self.settle_time_s,
            "retract_peak_force_n": self.retract_peak_force_n,
            "solver_substeps": self.solver_substeps,
            "convergence_change_joint": self.convergence_change.map(|c| c.0),
            "convergence_change_tip_m": self.convergence_change.map(|c| c.1),
            "true_joints": self.joints_true,
            "true_stand": self.stand_true,
        });
        if self.convergence_change.is_some() {
            meta["contact_dt_s"] = serde_json::json!(self.contact_dt_s);
        }
        meta
    }
}

/// An episode's readings file: the scene's document ([`scene_document`],
/// weighted by the scene's sensor models) with one entry per contact.
fn readings_file(scene: &Scene, outcomes: &[ContactOutcome], seed: u64) -> ReadingsFile {
    scene_document(scene, &solver_sigma(scene))
        .contacts(outcomes.iter().map(|o| (o.contact(scene), Some(o.meta()))))
        .meta(serde_json::json!({ "scene": scene.name, "seed": seed, "source": "basecal twin (rapier physics)" }))
        .build()
}
