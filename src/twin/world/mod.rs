//! The rapier world of an episode: both arms as multibody articulations
//! built from their as-built chains and URDF links (our own f64 import), the
//! stand (rail, sliding table, pivot, telescopic rod) as a multibody with
//! motor-driven, lockable joints, the two concave cone cups, and the needle
//! tip as a ball collider on each arm's flange body.
//!
//! This is the only module that speaks rapier; it converts to nalgebra at
//! its boundary. Gravity is −z.

mod arm_build;
mod arm_drive;
mod cone;
mod contacts;
mod friction;
mod joint_limits;
mod parking;
mod stand_build;
mod stand_drive;

use nalgebra as na;
use rapier3d_f64::prelude::*;

use crate::error::Result;
use crate::pose::Pose as NaPose;
use crate::robot::JointKind;
use crate::robot::urdf::Shape;
use crate::scene::{CupContact, Scene};
use crate::stand::compliance::{CupMotion, StandCompliance, StandPoints};
use crate::stand::{CupReading, RailBow, StandChain};
use arm_build::physical_inertias;
use cone::ConeCupDispatcher;
use friction::CupFriction;

/// Collision group of the needle balls.
const NEEDLE: Group = Group::GROUP_1;
/// Collision group of the arm links (sensors: they only report overlaps).
const ARM_LINK: Group = Group::GROUP_2;
/// Collision group of the cups.
const CUP: Group = Group::GROUP_3;
/// Collision group of the stand's structure (rail, table, rod).
const STAND_PART: Group = Group::GROUP_4;

/// An arm no controller commands sleeps (rapier stops simulating it) once
/// every point of every link has moved slower than this for
/// [`IDLE_ARM_STILL_S`], m/s; a command wakes it. Rapier's default (5 cm/s
/// for 0.5 s) could freeze an idle arm still creeping to its target.
const IDLE_ARM_SPEED_M_PER_S: f64 = 1e-3;
/// See [`IDLE_ARM_SPEED_M_PER_S`], s.
const IDLE_ARM_STILL_S: f64 = 0.05;

/// The stand motors (acceleration based: gains per unit mass).
const STAND_STIFFNESS: f64 = 4.0e4;
const STAND_DAMPING: f64 = 400.0;

fn to_pose(pose: &NaPose) -> Pose {
    (*pose).into()
}

fn to_na(pose: &Pose) -> NaPose {
    (*pose).into()
}

/// A rotation taking +x onto `axis` (rapier's free joint axis is the frame's x).
fn frame_with_x_along(axis: &na::Unit<na::Vector3<f64>>) -> NaPose {
    let rotation = na::UnitQuaternion::rotation_between(&na::Vector3::x(), axis)
        .unwrap_or_else(|| na::UnitQuaternion::from_axis_angle(&na::Vector3::z_axis(), std::f64::consts::PI));
    NaPose::from_parts(na::Translation3::identity(), rotation)
}

/// What a body looks like, for recording: shapes in the body's frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Visual {
    /// A URDF primitive (boxes take full sizes; cylinders and capsules run along z).
    Primitive(Shape),
    /// A triangle mesh, m.
    Mesh {
        /// Vertex positions in the shape frame, m.
        vertices: Vec<[f64; 3]>,
        /// Triangles (indices into `vertices`).
        triangles: Vec<[u32; 3]>,
    },
}

/// The visual shapes of one body.
#[derive(Debug, Clone)]
pub struct BodyVisuals {
    /// `robot/link` or `stand/part`.
    pub label: String,
    /// The body.
    pub body: RigidBodyHandle,
    /// `(body_from_shape, shape, rgba)`.
    pub shapes: Vec<(NaPose, Visual, Option<[f64; 4]>)>,
}

/// One arm in the world.
#[derive(Debug, Clone)]
pub struct Arm {
    /// Robot name.
    pub name: String,
    /// One multibody joint per moving joint, in chain order.
    pub joints: Vec<MultibodyJointHandle>,
    /// Their kinds.
    pub kinds: Vec<JointKind>,
    /// Every body with the URDF link it stands for (base first).
    pub bodies: Vec<(RigidBodyHandle, String)>,
    /// The body carrying the needle.
    pub tip_body: RigidBodyHandle,
    /// Where the needle tip centre sits on that body.
    pub body_from_tip: NaPose,
    /// The needle ball.
    pub tip_collider: ColliderHandle,
    /// Link colliders (sensors), with their link names.
    pub link_colliders: Vec<(ColliderHandle, String)>,
    /// The tip link (the needle tip centre).
    pub tip_link: String,
    /// Servo stiffness and damping now.
    pub gains: (f64, f64),
    /// Each moving joint's travel limits (`None`: unlimited), in chain order.
    pub limits: Vec<Option<joint_limits::JointLimit>>,
    /// Per moving joint: (parent body, child body, `child_body_from_joint`
    /// with x along the joint axis), for joint torques.
    pub joint_frames: Vec<(RigidBodyHandle, RigidBodyHandle, NaPose)>,
    /// The arm's joints while it sleeps parked (see `parking`).
    parked: Option<parking::ParkedChain>,
}

/// The stand in the world.
#[derive(Debug, Clone)]
pub struct Stand {
    /// Rail (fixed), table, pivot arm, rod.
    pub bodies: [RigidBodyHandle; 4],
    /// Table (prismatic), pivot (revolute), rod (prismatic).
    pub joints: [MultibodyJointHandle; 3],
    /// Travel limits of the three joints.
    pub ranges: [[f64; 2]; 3],
    /// The slide cup and the rod cup.
    pub cups: [ColliderHandle; 2],
    /// The bodies the cups ride on while the stand moves: table, rod.
    cup_carriers: [RigidBodyHandle; 2],
    /// Fixed bodies that hold the cups while the stand is locked (see
    /// [`TwinWorld::command_stand`]).
    cup_anchors: [RigidBodyHandle; 2],
    /// The joint coordinates the stand was locked at (`None` while it moves).
    locked_at: Option<[f64; 3]>,
    /// Structure colliders with their names.
    pub parts: Vec<(ColliderHandle, &'static str)>,
    /// The stand as built as a chain of bodies (its rail straight, or
    /// bowed: see [`TwinWorld::guide_table`]).
    pub chain: StandChain,
    /// The locked stand's compliance, when the scene gives one (see [`StandFlex`]).
    flex: Option<StandFlex>,
    /// The locked stand's joints, parked (see `parking`).
    parked: Option<parking::ParkedChain>,
}

/// A compliant stand while it is locked (`crate::stand::compliance`): the
/// cups hang on kinematic bodies posed where the compliance puts them under
/// the loads the runner measured at rest ([`TwinWorld::load_cups`]) and
/// the rod's own weight; a new load moves them there smoothly over
/// [`CUP_MOVE_S`]. The physics thus finds the static equilibrium of a
/// quasi-static stand by iteration (the runner's settle), not the rod's
/// vibration: a real rod's first bending mode (36 Hz for a 0.8 m,
/// 25 × 2 mm aluminium tube) is far faster than a press.
#[derive(Debug, Clone)]
struct StandFlex {
    /// The parts' stiffness and the rod's mass.
    compliance: StandCompliance,
    /// Where the parts are at the current lock, world (`None` while the stand moves).
    points: Option<StandPoints>,
    /// The cup anchors' poses at the current lock, unloaded and weightless, world.
    locked_anchors: [NaPose; 2],
    /// The cups' motions where the current move started.
    from: [CupMotion; 2],
    /// The cups' motions where the current move ends (the loads' deflection).
    to: [CupMotion; 2],
    /// The cups' motions now.
    now: [CupMotion; 2],
    /// Time left in the current move, s.
    moving_s: f64,
}

/// How far [`TwinWorld::load_cups`] moves the cups: the largest change of
/// a seat (m) and of a cup's turn (rad), and the largest deflection from
/// the unloaded, weightless stand they move to (m, rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CupMove {
    /// The largest distance a seat moves, m.
    pub shift_m: f64,
    /// The largest turn of a cup, rad.
    pub turn_rad: f64,
    /// The largest seat deflection after the move, m.
    pub deflection_m: f64,
    /// The largest cup turn after the move, rad.
    pub deflection_rad: f64,
}

/// How long a compliant stand's cups take to move to a new load's
/// deflection, s (see [`TwinWorld::load_cups`]): smoothly, so that a needle seated in
/// a cup follows it.
pub const CUP_MOVE_S: f64 = 0.02;

/// The stand's multibody as [`TwinWorld::add_stand`] builds it.
struct StandMultibody {
    /// Rail (fixed), table, pivot arm, rod.
    bodies: [RigidBodyHandle; 4],
    /// Table (prismatic), pivot (revolute), rod (prismatic).
    joints: [MultibodyJointHandle; 3],
    /// Travel limits of the three joints.
    ranges: [[f64; 2]; 3],
}

/// A rapier world of one episode.
pub struct TwinWorld {
    /// Rigid bodies.
    pub bodies: RigidBodySet,
    /// Colliders.
    pub colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    /// Multibody joints.
    pub multibody_joints: MultibodyJointSet,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    ccd: CCDSolver,
    soft_bodies: SoftBodySet,
    params: IntegrationParameters,
    gravity: Vector,
    /// The arms, in scene order.
    pub arms: Vec<Arm>,
    /// The stand.
    pub stand: Stand,
    /// Every body's shapes, for recording (arms in chain order, then the stand).
    pub visuals: Vec<BodyVisuals>,
    /// Simulated time, s.
    pub time_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// The cups' friction (the physics hook of their static friction).
    cup_friction: CupFriction,
}

/// A copy of the world to step from again (the twin's convergence check
/// presses a reading again from the same state): every body, collider,
/// joint, contact and island as it is; a new pipeline (it holds only
/// scratch buffers and counters).
impl Clone for TwinWorld {
    fn clone(&self) -> TwinWorld {
        TwinWorld {
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibody_joints.clone(),
            pipeline: new_pipeline(),
            islands: self.islands.clone(),
            broad_phase: self.broad_phase.clone(),
            narrow_phase: self.narrow_phase.clone(),
            ccd: self.ccd.clone(),
            soft_bodies: self.soft_bodies.clone(),
            params: self.params,
            gravity: self.gravity,
            arms: self.arms.clone(),
            stand: self.stand.clone(),
            visuals: self.visuals.clone(),
            time_s: self.time_s,
            steps: self.steps,
            cup_friction: self.cup_friction,
        }
    }
}

/// Adds `q` to a multibody's coordinates (its moving joints in order; from
/// all zero, this moves it to `q`), after settling its root type (fixed
/// roots add no DOF).
fn set_coordinates(multibody: &mut Multibody, bodies: &RigidBodySet, q: &[f64]) {
    multibody.forward_kinematics(bodies, true);
    let root_dofs = multibody.ndofs().saturating_sub(q.len());
    let mut displacement = vec![0.0; root_dofs];
    displacement.extend_from_slice(q);
    if displacement.len() == multibody.ndofs() {
        multibody.apply_displacements(&displacement);
    }
    multibody.forward_kinematics(bodies, false);
}

fn new_pipeline() -> PhysicsPipeline {
    #[allow(unused_mut)]
    let mut pipeline = PhysicsPipeline::new();
    #[cfg(feature = "profile")]
    pipeline.counters.enable();
    pipeline
}

fn groups(member: Group, filter: Group) -> InteractionGroups {
    InteractionGroups::new(member, filter, InteractionTestMode::And)
}

impl TwinWorld {
    /// Builds the world of a scene with every arm at its home joints and the
    /// stand at its first planned pose.
    pub fn build(scene: &Scene) -> Result<TwinWorld> {
        let softness = SpringCoefficients::new(
            scene.simulation.contact_frequency_hz,
            scene.simulation.contact_damping_ratio,
        );
        let params = IntegrationParameters {
            dt: scene.simulation.dt_s,
            num_solver_iterations: scene.simulation.solver_iterations,
            contact_softness: softness,
            static_contact_softness: softness,
            contact_recycling: false,
            contact_clustering: false,
            friction_model: FrictionModel::Coulomb,
            // Friction in the biased solve too: without it each substep's
            // push out of the cup's wall moves the arm's tip along the wall
            // unresisted (its multibody couples the directions), and a ball
            // that friction should hold off the axis creeps on towards it
            // (docs/validation.md, "The cone cup against polygonal cups").
            friction_in_bias_pass: true,
            // Allowed penetration 1 µm, prediction 2 mm (length unit 1 m).
            normalized_allowed_linear_error: 1e-6,
            normalized_prediction_distance: 2e-3,
            ..IntegrationParameters::default()
        };
        let mut world = TwinWorld {
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            pipeline: new_pipeline(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            // A needle ball meets the true cone through `ConeCupDispatcher`, or the facets.
            narrow_phase: match scene.cup.contact {
                CupContact::Cone => NarrowPhase::with_query_dispatcher(ConeCupDispatcher::with_parry()),
                CupContact::Facets => NarrowPhase::new(),
            },
            ccd: CCDSolver::new(),
            soft_bodies: SoftBodySet::new(),
            params,
            gravity: Vector::new(0.0, 0.0, -super::GRAVITY_M_PER_S2),
            arms: Vec::new(),
            stand: Stand {
                bodies: [RigidBodyHandle::invalid(); 4],
                joints: [MultibodyJointHandle::invalid(); 3],
                ranges: [[0.0; 2]; 3],
                cups: [ColliderHandle::invalid(); 2],
                cup_carriers: [RigidBodyHandle::invalid(); 2],
                cup_anchors: [RigidBodyHandle::invalid(); 2],
                locked_at: None,
                parts: Vec::new(),
                chain: StandChain {
                    geometry: Default::default(),
                    pivot_tilt: na::UnitQuaternion::identity(),
                    rail_bow: RailBow::default(),
                },
                flex: None,
                parked: None,
            },
            visuals: Vec::new(),
            time_s: 0.0,
            steps: 0,
            cup_friction: CupFriction {
                kinetic: scene.cup.friction,
                stick: scene.cup.static_friction(),
                stick_speed_m_per_s: scene.cup.stick_speed_m_per_s,
            },
        };
        for (index, robot) in scene.robots.iter().enumerate() {
            physical_inertias(scene, index)?;
            let arm = world.add_arm(robot, scene.needle.tip_radius_m, scene.cup.friction)?;
            world.arms.push(arm);
        }
        let first = scene
            .contacts
            .first()
            .map(|c| c.reading)
            .unwrap_or(CupReading::Slide { slide_m: 0.0 });
        world.stand = world.add_stand(scene, &first)?;
        Ok(world)
    }

    /// Advances the simulation by one step.
    pub fn step(&mut self) {
        self.flex_stand();
        self.update_arm_limits();
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &self.cup_friction,
            &(),
        );
        self.time_s += self.params.dt;
        self.steps += 1;
        self.park_sleeping();
    }

    /// Rapier's stage times of the last step (zero without the cargo feature `profile`).
    pub fn stage_times(&self) -> super::profile::StageTimes {
        #[cfg(feature = "profile")]
        {
            let c = &self.pipeline.counters;
            super::profile::StageTimes {
                broad_phase: c.cd.broad_phase_time.time() + c.cd.final_broad_phase_time.time(),
                narrow_phase: c.cd.narrow_phase_time.time(),
                islands: c.stages.island_construction_time.time(),
                solver: c.stages.solver_time.time(),
                update: c.stages.update_time.time(),
            }
        }
        #[cfg(not(feature = "profile"))]
        super::profile::StageTimes::default()
    }

    /// Bodies rapier simulates this step (the others sleep).
    pub fn awake_bodies(&self) -> usize {
        self.islands.num_active_bodies()
    }

    /// Sets the time step of the next steps, s, and the solver substeps
    /// each is integrated in.
    pub fn set_step(&mut self, dt_s: f64, substeps: usize) {
        self.params.dt = dt_s;
        self.params.num_solver_iterations = substeps.max(1);
    }

    /// Sets the solver's projected Gauss-Seidel iterations per substep
    /// (rapier's `num_internal_pgs_iterations`; at least 1).
    pub fn set_pgs_iterations(&mut self, iterations: usize) {
        self.params.num_internal_pgs_iterations = iterations.max(1);
    }

    /// The physics time step, s.
    pub fn dt_s(&self) -> f64 {
        self.params.dt
    }

    fn joint_coordinate(&self, handle: MultibodyJointHandle, revolute: bool) -> f64 {
        if let Some((coordinate, _)) = self.parked_joint(handle) {
            return coordinate;
        }
        self.multibody_joints
            .get(handle)
            .and_then(|(multibody, id)| multibody.link(id))
            .map(|link| {
                let coords = link.joint.coords();
                if revolute { coords[3] } else { coords[0] }
            })
            .unwrap_or(f64::NAN)
    }

    /// A parked joint `handle` (an arm's or the stand's): its coordinate and velocity as parked.
    fn parked_joint(&self, handle: MultibodyJointHandle) -> Option<(f64, f64)> {
        let mut chains = self
            .arms
            .iter()
            .filter_map(|arm| arm.parked.as_ref())
            .chain(&self.stand.parked);
        chains.find_map(|chain| chain.joint(handle))
    }

    /// World poses of every body with its label (`robot/link`, `stand/part`), for recording.
    pub fn body_poses(&self) -> Vec<(&str, NaPose)> {
        self.visuals
            .iter()
            .map(|v| (v.label.as_str(), to_na(self.bodies[v.body].position())))
            .collect()
    }
}
