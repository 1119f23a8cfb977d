//! The rapier world of an episode: both arms as multibody articulations
//! built from their as-built chains and URDF links (our own f64 import), the
//! stand (rail, sliding table, pivot, telescopic rod) as a multibody with
//! motor-driven, lockable joints, the two concave cone cups, and the needle
//! tip as a ball collider on each arm's flange body.
//!
//! This is the only module that speaks rapier; it converts to nalgebra at
//! its boundary. Gravity is −z.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use crate::error::{Error, Result};
use crate::pose::Pose as NaPose;
use crate::robot::JointKind;
use crate::robot::urdf::{LinkDescription, PlacedShape, Shape};
use crate::scene::{CupContact, Scene, SceneRobot};
use crate::stand::compliance::{CupLoad, CupMotion, StandCompliance, StandPoints};
use crate::stand::{CupReading, RailBow, StandChain};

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
    /// Per moving joint: (parent body, child body, `child_body_from_joint`
    /// with x along the joint axis), for joint torques.
    pub joint_frames: Vec<(RigidBodyHandle, RigidBodyHandle, NaPose)>,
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

impl StandFlex {
    /// The pose of cup `i`'s anchor at its current motion, world.
    fn anchor_pose(&self, i: usize) -> Option<NaPose> {
        let seat = self.points?.seats_m[i];
        let motion = self.now[i];
        let turn = na::UnitQuaternion::from_scaled_axis(motion.turn_rad);
        Some(
            na::Translation3::from(seat + motion.shift_m)
                * turn
                * na::Translation3::from(-seat)
                * self.locked_anchors[i],
        )
    }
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
        }
    }
}

fn collider_of(shape: &Shape, link: &str, robot: &str) -> Result<ColliderBuilder> {
    // parry's cylinders run along y; URDF's along z.
    let to_z = Pose::from_rotation(Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2));
    Ok(match *shape {
        Shape::Box { size_m } => ColliderBuilder::cuboid(size_m[0] / 2.0, size_m[1] / 2.0, size_m[2] / 2.0),
        Shape::Cylinder { radius_m, length_m } => ColliderBuilder::cylinder(length_m / 2.0, radius_m).position(to_z),
        Shape::Capsule { radius_m, length_m } => ColliderBuilder::capsule_z(length_m / 2.0, radius_m),
        Shape::Sphere { radius_m } => ColliderBuilder::ball(radius_m),
        Shape::Mesh { ref filename } => {
            return Err(Error::UnsupportedGeometry {
                message: format!(
                    "robot '{robot}' link '{link}': mesh collision geometry ({filename}) is not supported; use primitives"
                ),
            });
        }
    })
}

/// The twin builds a robot's chain links (its base link and every child on
/// the chain) with their inertias: each must be one a rigid body has, or the
/// error names the link, the problem and the scene key that repairs it.
fn physical_inertias(scene: &Scene, index: usize) -> Result<()> {
    let robot = &scene.robots[index];
    let chain = &robot.as_built;
    let links = std::iter::once(&chain.base_link).chain(chain.segments.iter().map(|s| &s.child_link));
    for link in links {
        if let Some(problem) = robot.nominal.links.get(link).and_then(|l| l.inertia_problem.as_ref()) {
            return Err(Error::invalid(
                &scene.path,
                format!("robots[{index}].urdf"),
                format!(
                    "{}: {problem}: the twin needs inertias a rigid body has; set robots[{index}].balance_inertia = true \
                     to repair them as MuJoCo's balanceinertia does (see scenes/README.md), or fix the URDF",
                    robot.nominal.urdf_path.display()
                ),
            ));
        }
    }
    Ok(())
}

fn mass_properties(description: &LinkDescription, body_from_link: &NaPose) -> MassProperties {
    let inertial = &description.inertial;
    let rotation = inertial.link_from_inertial.rotation.to_rotation_matrix();
    let inertia_link = rotation.matrix() * inertial.inertia_kg_m2 * rotation.matrix().transpose();
    let com: na::Vector3<f64> = inertial.link_from_inertial.translation.vector;
    let matrix = glamx::DMat3::from_cols_array(&[
        inertia_link[(0, 0)],
        inertia_link[(1, 0)],
        inertia_link[(2, 0)],
        inertia_link[(0, 1)],
        inertia_link[(1, 1)],
        inertia_link[(2, 1)],
        inertia_link[(0, 2)],
        inertia_link[(1, 2)],
        inertia_link[(2, 2)],
    ]);
    MassProperties::with_inertia_matrix(com.into(), inertial.mass_kg.max(1e-6), matrix)
        .transform_by(&to_pose(body_from_link))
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
            narrow_phase: NarrowPhase::new(),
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
            },
            visuals: Vec::new(),
            time_s: 0.0,
            steps: 0,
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

    fn add_arm(&mut self, robot: &SceneRobot, tip_radius_m: f64, friction: f64) -> Result<Arm> {
        let chain = &robot.as_built;
        let links = &robot.nominal.links;
        let link = |name: &str| {
            links.get(name).ok_or_else(|| Error::Urdf {
                path: robot.nominal.urdf_path.clone(),
                message: format!("link '{name}' is missing"),
            })
        };
        let base = self
            .bodies
            .insert(RigidBodyBuilder::fixed().pose(to_pose(&robot.world_from_base)));
        let mut arm = Arm {
            name: robot.name.clone(),
            joints: Vec::new(),
            kinds: Vec::new(),
            bodies: vec![(base, chain.base_link.clone())],
            tip_body: base,
            body_from_tip: NaPose::identity(),
            tip_collider: ColliderHandle::invalid(),
            link_colliders: Vec::new(),
            tip_link: chain.tip_link.clone(),
            gains: robot.servo.gains(false),
            joint_frames: Vec::new(),
        };
        let mut body = base;
        let mut world_from_body = robot.world_from_base;
        let mut mass = MassProperties::default();
        self.attach_link(
            &mut arm,
            body,
            link(&chain.base_link)?,
            &chain.base_link,
            &NaPose::identity(),
            &mut mass,
        )?;
        // Fixed offset from the current body to the frame of the next joint.
        let mut body_from_frame = NaPose::identity();
        for segment in &chain.segments {
            let child_link = link(&segment.child_link)?;
            match segment.moving {
                None => {
                    body_from_frame *= segment.parent_from_joint;
                    self.attach_link(
                        &mut arm,
                        body,
                        child_link,
                        &segment.child_link,
                        &body_from_frame,
                        &mut mass,
                    )?;
                }
                Some(index) => {
                    self.set_mass(body, &mass);
                    mass = MassProperties::default();
                    let parent_from_joint = body_from_frame * segment.parent_from_joint;
                    let child =
                        self.add_arm_joint(robot, &mut arm, body, &mut world_from_body, &parent_from_joint, index)?;
                    arm.bodies.push((child, segment.child_link.clone()));
                    body = child;
                    body_from_frame = NaPose::identity();
                    self.attach_link(
                        &mut arm,
                        body,
                        child_link,
                        &segment.child_link,
                        &body_from_frame,
                        &mut mass,
                    )?;
                }
            }
        }
        self.set_mass(body, &mass);
        self.finish_arm(robot, &mut arm, body, &body_from_frame, tip_radius_m, friction);
        Ok(arm)
    }

    /// The body of a moving joint of `robot`'s chain (chain joint `index`),
    /// placed at its home value after `body` (`world_from_body` moves on to
    /// it), and the servo joint between them in the arm's multibody.
    fn add_arm_joint(
        &mut self,
        robot: &SceneRobot,
        arm: &mut Arm,
        body: RigidBodyHandle,
        world_from_body: &mut NaPose,
        parent_from_joint: &NaPose,
        index: usize,
    ) -> Result<RigidBodyHandle> {
        let joint = &robot.as_built.joints[index];
        let axis_frame = frame_with_x_along(&joint.axis);
        let home = robot.home_joints[index];
        let motion = joint.motion(home);
        *world_from_body = *world_from_body * parent_from_joint * motion;
        let child = self
            .bodies
            .insert(RigidBodyBuilder::dynamic().pose(to_pose(world_from_body)));
        let activation = self.bodies[child].activation_mut();
        activation.normalized_linear_threshold = IDLE_ARM_SPEED_M_PER_S;
        activation.time_until_sleep = IDLE_ARM_STILL_S;
        let (locked, axis) = match joint.kind {
            JointKind::Revolute => (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX),
            JointKind::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
        };
        let (stiffness, damping) = arm.gains;
        let max_force = robot.servo.max_force;
        let mut builder = GenericJointBuilder::new(locked)
            .local_frame1(to_pose(&(parent_from_joint * axis_frame)))
            .local_frame2(to_pose(&axis_frame))
            .motor_model(axis, MotorModel::ForceBased)
            .motor_position(axis, home, stiffness, damping)
            .motor_max_force(axis, max_force)
            .contacts_enabled(false);
        if joint.lower.is_finite() && joint.upper.is_finite() {
            builder = builder.limits(axis, [joint.lower, joint.upper]);
        }
        let handle = self
            .multibody_joints
            .insert(body, child, builder.build(), true)
            .ok_or_else(|| Error::Urdf {
                path: robot.nominal.urdf_path.clone(),
                message: format!("joint '{}' would close a kinematic loop", joint.name),
            })?;
        arm.joints.push(handle);
        arm.kinds.push(joint.kind);
        arm.joint_frames.push((body, child, axis_frame));
        Ok(child)
    }

    /// The needle tip's ball on the arm's last body, and the arm's multibody
    /// set up: no self contacts, no damping of its own, the servo's
    /// armature, and its joints at the home pose.
    fn finish_arm(
        &mut self,
        robot: &SceneRobot,
        arm: &mut Arm,
        body: RigidBodyHandle,
        body_from_frame: &NaPose,
        tip_radius_m: f64,
        friction: f64,
    ) {
        arm.tip_body = body;
        arm.body_from_tip = *body_from_frame;
        arm.tip_collider = self.colliders.insert_with_parent(
            ColliderBuilder::ball(tip_radius_m)
                .position(to_pose(body_from_frame))
                .density(0.0)
                .friction(friction)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(groups(NEEDLE, CUP)),
            body,
            &mut self.bodies,
        );
        if let Some(&first) = arm.joints.first()
            && let Some(link_id) = self.multibody_joints.rigid_body_link(self.bodies_of_joint(first))
        {
            let index = link_id.multibody;
            if let Some(multibody) = self.multibody_joints.get_multibody_mut(index) {
                multibody.set_self_contacts_enabled(false);
                multibody.damping_mut().fill(0.0);
                multibody.armature_mut().fill(robot.servo.armature);
                // Joint coordinates start at zero: move them to the home pose.
                set_coordinates(multibody, &self.bodies, &robot.home_joints);
                multibody.update_rigid_bodies(&mut self.bodies, true);
            }
        }
    }

    fn bodies_of_joint(&self, handle: MultibodyJointHandle) -> RigidBodyHandle {
        self.multibody_joints
            .get(handle)
            .and_then(|(multibody, id)| multibody.link(id).map(|link| link.rigid_body_handle()))
            .unwrap_or(RigidBodyHandle::invalid())
    }

    fn set_mass(&mut self, body: RigidBodyHandle, mass: &MassProperties) {
        if let Some(rb) = self.bodies.get_mut(body)
            && rb.is_dynamic()
        {
            rb.set_additional_mass_properties(*mass, true);
        }
    }

    fn attach_link(
        &mut self,
        arm: &mut Arm,
        body: RigidBodyHandle,
        description: &LinkDescription,
        link_name: &str,
        body_from_link: &NaPose,
        mass: &mut MassProperties,
    ) -> Result<()> {
        *mass += mass_properties(description, body_from_link);
        let shapes = description.visuals.iter().map(|v| {
            (
                body_from_link * v.link_from_shape,
                Visual::Primitive(v.shape.clone()),
                v.rgba,
            )
        });
        match self.visuals.iter_mut().find(|v| v.body == body) {
            Some(visuals) => visuals.shapes.extend(shapes),
            None => self.visuals.push(BodyVisuals {
                label: format!("{}/{link_name}", arm.name),
                body,
                shapes: shapes.collect(),
            }),
        }
        // The tip link's own shapes are replaced by the needle ball.
        if link_name == arm.tip_link {
            return Ok(());
        }
        for PlacedShape {
            link_from_shape, shape, ..
        } in &description.collisions
        {
            let builder = collider_of(shape, link_name, &arm.name)?;
            let local = to_pose(&(body_from_link * link_from_shape)) * builder.position;
            let handle = self.colliders.insert_with_parent(
                builder
                    .position(local)
                    .density(0.0)
                    .sensor(true)
                    .collision_groups(groups(ARM_LINK, CUP | STAND_PART)),
                body,
                &mut self.bodies,
            );
            arm.link_colliders.push((handle, link_name.to_string()));
        }
        Ok(())
    }

    /// The cone of a cup in its seat frame (origin at the seat point, z up the
    /// cup axis): apex `r / sin(α)` below the seat, rim ring above it.
    fn cup_mesh(scene: &Scene) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let half_angle = scene.cup_half_angle_rad;
        let rim = scene.cup.rim_radius_m;
        let height = rim / half_angle.tan();
        // The ball centre seats r / sin(α) above the apex.
        let apex_below_seat = scene.needle.tip_radius_m / half_angle.sin();
        let n = scene.cup.segments as u32;
        // The facets are tangent to the true cone along their centre lines
        // (the ring's corners outside it), so a ball on the axis touches
        // each facet where it would touch the cone and seats at the seat
        // point; with the corners on the cone it would sit r·(1/sin α′ −
        // 1/sin α) high, tan α′ = tan α·cos(π/n): 2.3 µm for 48 facets.
        let corner_radius = rim / (std::f64::consts::PI / n as f64).cos();
        let mut vertices = vec![[0.0, 0.0, -apex_below_seat]];
        for i in 0..n {
            let angle = (i as f64 + 0.5) / n as f64 * std::f64::consts::TAU;
            vertices.push([
                corner_radius * angle.cos(),
                corner_radius * angle.sin(),
                height - apex_below_seat,
            ]);
        }
        // [apex, ring_i, ring_i+1] with the ring counter-clockwise from above: normals face into the cup.
        let triangles: Vec<[u32; 3]> = (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect();
        (vertices, triangles)
    }

    fn cup_collider(scene: &Scene) -> Result<ColliderBuilder> {
        let (vertices, triangles) = Self::cup_mesh(scene);
        let vertices: Vec<Vector> = vertices.iter().map(|v| Vector::new(v[0], v[1], v[2])).collect();
        let builder = ColliderBuilder::trimesh_with_flags(vertices, triangles, TriMeshFlags::FIX_INTERNAL_EDGES)
            .map_err(|e| Error::UnsupportedGeometry {
                message: format!("cup mesh: {e}"),
            })?;
        // A needle ball meets the true cone through `ConeCupContacts`, or the facets.
        let hooks = match scene.cup.contact {
            CupContact::Cone => ActiveHooks::MODIFY_SOLVER_CONTACTS,
            CupContact::Facets => ActiveHooks::empty(),
        };
        // No mass: the stand bodies carry their stated masses whichever
        // body holds the cups (see `TwinWorld::command_stand`).
        Ok(builder
            .density(0.0)
            .friction(scene.cup.friction)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .active_hooks(hooks)
            .collision_groups(groups(CUP, NEEDLE | ARM_LINK)))
    }

    /// The stand as built: the rail (fixed), the table (prismatic), the
    /// pivot (revolute, tilted as built) and the rod (prismatic) as one
    /// multibody, its cups, its structure (collision checks and visuals).
    fn add_stand(&mut self, scene: &Scene, first: &CupReading) -> Result<Stand> {
        let StandMultibody { bodies, joints, ranges } = self.add_stand_multibody(scene, first)?;
        let [rail, table, pivot, rod] = bodies;
        let cups = self.add_cups(scene, table, rod)?;
        let parts = self.add_stand_structure(scene, [rail, table, pivot, rod], ranges);
        self.add_cup_visuals(scene);
        let cup_carriers = [table, rod];
        let compliant = !scene.stand_compliance.is_rigid();
        let cup_anchors = cup_carriers.map(|carrier| {
            let pose = *self.bodies[carrier].position();
            let builder = if compliant {
                RigidBodyBuilder::kinematic_position_based()
            } else {
                RigidBodyBuilder::fixed()
            };
            self.bodies.insert(builder.pose(pose))
        });
        let flex = compliant.then(|| StandFlex {
            compliance: scene.stand_compliance,
            points: None,
            locked_anchors: [NaPose::identity(); 2],
            from: [CupMotion::default(); 2],
            to: [CupMotion::default(); 2],
            now: [CupMotion::default(); 2],
            moving_s: 0.0,
        });
        Ok(Stand {
            bodies,
            joints,
            ranges,
            cups,
            cup_carriers,
            cup_anchors,
            locked_at: None,
            parts,
            chain: scene.stand_chain(),
            flex,
        })
    }

    /// The stand's bodies and joints at the first contact's pose.
    fn add_stand_multibody(&mut self, scene: &Scene, first: &CupReading) -> Result<StandMultibody> {
        // The physics builds the stand as built.
        let (slide, angle, length) = match *first {
            CupReading::Slide { slide_m } => (slide_m, 0.0, scene.rod_length_range_m[0]),
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => (slide_m, rod_angle_rad, rod_length_m),
        };
        let world_from_stand = to_pose(&scene.world_from_stand);
        let rail = self.bodies.insert(RigidBodyBuilder::fixed().pose(world_from_stand));
        // Every body's pose from the one stand chain; on a bowed rail the
        // table is offset and turned as the rail guides it.
        let chain = scene.stand_chain();
        let (table_offset, table_turn) = chain.rail_guide(slide);
        let (table_offset, table_turn) = (to_pose(&table_offset), to_pose(&table_turn));
        let world_from_table = world_from_stand * to_pose(&chain.stand_from_table(slide));
        let world_from_pivot = world_from_table * to_pose(&chain.table_from_pivot(angle));
        let world_from_rod = world_from_pivot * to_pose(&StandChain::pivot_from_rod(length));
        let mut stand_body = |pose: Pose, com: Vector, mass: f64, inertia: f64| {
            self.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .pose(pose)
                    .additional_mass_properties(MassProperties::new(com, mass, Vector::splat(inertia))),
            )
        };
        let table = stand_body(world_from_table, Vector::new(0.0, 0.0, -0.05), 8.0, 0.05);
        let pivot = stand_body(world_from_pivot, Vector::new(0.3, 0.0, 0.0), 2.0, 0.05);
        let rod = stand_body(world_from_rod, Vector::new(-0.2, 0.0, 0.0), 1.0, 0.02);
        let ranges = [scene.rail_travel_m, scene.rod_angle_range_rad, scene.rod_length_range_m];
        let motor = |locked: JointAxesMask, axis: JointAxis, frame1: Pose, target: f64, range: [f64; 2]| {
            GenericJointBuilder::new(locked)
                .local_frame1(frame1)
                .local_frame2(Pose::IDENTITY)
                .motor_model(axis, MotorModel::AccelerationBased)
                .motor_position(axis, target, STAND_STIFFNESS, STAND_DAMPING)
                .limits(axis, range)
                .contacts_enabled(false)
                .build()
        };
        let insert_error = || Error::UnsupportedGeometry {
            message: "stand joints form a loop".into(),
        };
        let table_joint = self
            .multibody_joints
            .insert(
                rail,
                table,
                {
                    let mut joint = motor(
                        JointAxesMask::LOCKED_PRISMATIC_AXES,
                        JointAxis::LinX,
                        table_offset,
                        slide,
                        ranges[0],
                    );
                    joint.set_local_frame2(table_turn.inverse());
                    joint
                },
                true,
            )
            .ok_or_else(insert_error)?;
        // Revolute about the (tilted) stand z: a frame whose x is z.
        let z_frame = to_pose(&frame_with_x_along(&na::Vector3::z_axis()));
        let pivot_joint = {
            let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(to_pose(&chain.table_from_pivot_axis()) * z_frame)
                .local_frame2(z_frame)
                .motor_model(JointAxis::AngX, MotorModel::AccelerationBased)
                .motor_position(JointAxis::AngX, angle, STAND_STIFFNESS, STAND_DAMPING)
                .limits(JointAxis::AngX, ranges[1])
                .contacts_enabled(false)
                .build();
            self.multibody_joints
                .insert(table, pivot, joint, true)
                .ok_or_else(insert_error)?
        };
        let rod_joint = self
            .multibody_joints
            .insert(
                pivot,
                rod,
                motor(
                    JointAxesMask::LOCKED_PRISMATIC_AXES,
                    JointAxis::LinX,
                    Pose::IDENTITY,
                    length,
                    ranges[2],
                ),
                true,
            )
            .ok_or_else(insert_error)?;
        if let Some(link) = self.multibody_joints.rigid_body_link(table)
            && let Some(multibody) = self.multibody_joints.get_multibody_mut(link.multibody)
        {
            multibody.set_self_contacts_enabled(false);
            multibody.damping_mut().fill(0.0);
            set_coordinates(multibody, &self.bodies, &[slide, angle, length]);
            multibody.update_rigid_bodies(&mut self.bodies, true);
        }
        Ok(StandMultibody {
            bodies: [rail, table, pivot, rod],
            joints: [table_joint, pivot_joint, rod_joint],
            ranges,
        })
    }

    /// The two cone cups: the slide cup on the table, the rod cup on the
    /// rod, each at its seat point as built.
    fn add_cups(&mut self, scene: &Scene, table: RigidBodyHandle, rod: RigidBodyHandle) -> Result<[ColliderHandle; 2]> {
        // Cups: the seat point of each cup in its body's frame.
        let chain = scene.stand_chain();
        let seat_slide: Vector = chain.slide_seat_in_table().into();
        let seat_rod: Vector = chain.rod_seat_in_rod().into();
        let cup = Self::cup_collider(scene)?;
        let slide_cup = self.colliders.insert_with_parent(
            cup.clone().position(Pose::from_translation(seat_slide)),
            table,
            &mut self.bodies,
        );
        let rod_cup =
            self.colliders
                .insert_with_parent(cup.position(Pose::from_translation(seat_rod)), rod, &mut self.bodies);
        Ok([slide_cup, rod_cup])
    }

    /// The rail, table and rod tubes as boxes well below the cups (for the
    /// arm–stand overlap check and the recording), with their names.
    fn add_stand_structure(
        &mut self,
        scene: &Scene,
        [rail, table, pivot, rod]: [RigidBodyHandle; 4],
        ranges: [[f64; 2]; 3],
    ) -> Vec<(ColliderHandle, &'static str)> {
        let stand = &scene.stand_as_built;
        // Structure well below the cups (visual and collision checks only).
        let depth = scene.cup.rim_radius_m / scene.cup_half_angle_rad.tan() + 0.03;
        let rail_length = ranges[0][1] - ranges[0][0] + 0.4;
        let rail_center = (ranges[0][0] + ranges[0][1]) / 2.0;
        let short = scene.rod_length_range_m[0];
        let pivot_center: na::Vector3<f64> =
            na::Vector3::from(stand.rod_pivot_m) + na::Vector3::new(short / 2.0, 0.0, -depth);
        // (body, label, part name, half extents, centre in the body frame)
        let layout = [
            (
                rail,
                "stand/rail",
                "rail",
                [rail_length / 2.0, 0.04, 0.02],
                na::Vector3::new(rail_center, 0.0, -depth - 0.08),
            ),
            (
                table,
                "stand/table",
                "sliding table",
                [0.12, 0.08, 0.02],
                na::Vector3::new(0.0, 0.0, -depth - 0.04),
            ),
            (
                pivot,
                "stand/pivot",
                "rod (outer tube)",
                [short / 2.0, 0.015, 0.015],
                pivot_center,
            ),
            (
                rod,
                "stand/rod",
                "rod (inner tube)",
                [0.15, 0.01, 0.01],
                na::Vector3::new(-0.17, 0.0, -depth),
            ),
        ];
        let mut parts = Vec::new();
        let grey = Some([0.55, 0.57, 0.6, 1.0]);
        for (body, label, name, half, center) in layout {
            let collider = ColliderBuilder::cuboid(half[0], half[1], half[2])
                .position(Pose::from_translation(center.into()))
                .density(0.0)
                .collision_groups(groups(STAND_PART, ARM_LINK));
            parts.push((
                self.colliders.insert_with_parent(collider, body, &mut self.bodies),
                name,
            ));
            let size_m = [2.0 * half[0], 2.0 * half[1], 2.0 * half[2]];
            self.visuals.push(BodyVisuals {
                label: label.to_string(),
                body,
                shapes: vec![(
                    NaPose::translation(center.x, center.y, center.z),
                    Visual::Primitive(Shape::Box { size_m }),
                    grey,
                )],
            });
        }
        parts
    }

    /// The cups' cone meshes in the recording's visuals of the table and the
    /// rod, each on a holder block from the part's structure box up to the
    /// cone's apex (drawn only: the holders are no colliders, so the
    /// physics and the collision checks are those of the structure boxes).
    fn add_cup_visuals(&mut self, scene: &Scene) {
        let stand = &scene.stand_as_built;
        let (vertices, triangles) = Self::cup_mesh(scene);
        let brass = Some([0.85, 0.65, 0.25, 1.0]);
        let grey = Some([0.55, 0.57, 0.6, 1.0]);
        // As in `add_stand_structure`: the boxes' tops below the cups.
        let depth = scene.cup.rim_radius_m / scene.cup_half_angle_rad.tan() + 0.03;
        let apex_below_seat = scene.needle.tip_radius_m / scene.cup_half_angle_rad.sin();
        let half_width = scene.cup.rim_radius_m;
        for (label, seat, (x_from, box_top)) in [
            // The table's box: x within ±0.12 m, top at −depth − 0.02.
            (
                "stand/table",
                stand.slide_cup_m,
                (stand.slide_cup_m[0] - half_width, -depth - 0.02),
            ),
            // The rod's box ends at x = −0.02 m, top at −depth + 0.01: the holder reaches back over it.
            ("stand/rod", [0.0, 0.0, stand.rod_cup_rise_m], (-0.03, -depth + 0.01)),
        ] {
            if let Some(visuals) = self.visuals.iter_mut().find(|v| v.label == label) {
                let mesh = Visual::Mesh {
                    vertices: vertices.clone(),
                    triangles: triangles.clone(),
                };
                visuals
                    .shapes
                    .push((NaPose::translation(seat[0], seat[1], seat[2]), mesh, brass));
                let x_to = seat[0] + half_width;
                let z_to = seat[2] - apex_below_seat;
                let z_from = box_top - 0.02;
                if z_to > z_from {
                    let size_m = [x_to - x_from, 2.0 * half_width, z_to - z_from];
                    visuals.shapes.push((
                        NaPose::translation((x_from + x_to) / 2.0, seat[1], (z_from + z_to) / 2.0),
                        Visual::Primitive(Shape::Box { size_m }),
                        grey,
                    ));
                }
            }
        }
    }

    /// Advances the simulation by one step.
    pub fn step(&mut self) {
        self.flex_stand();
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
            &ConeCupContacts,
            &(),
        );
        self.time_s += self.params.dt;
        self.steps += 1;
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

    /// The physics time step, s.
    pub fn dt_s(&self) -> f64 {
        self.params.dt
    }

    fn joint_coordinate(&self, handle: MultibodyJointHandle, revolute: bool) -> f64 {
        self.multibody_joints
            .get(handle)
            .and_then(|(multibody, id)| multibody.link(id))
            .map(|link| {
                let coords = link.joint.coords();
                if revolute { coords[3] } else { coords[0] }
            })
            .unwrap_or(f64::NAN)
    }

    /// The joint coordinates of an arm (rad, m), in chain order.
    pub fn arm_joints(&self, arm: usize) -> Vec<f64> {
        let arm = &self.arms[arm];
        arm.joints
            .iter()
            .zip(&arm.kinds)
            .map(|(handle, kind)| self.joint_coordinate(*handle, *kind == JointKind::Revolute))
            .collect()
    }

    /// The joint velocities of an arm (rad/s, m/s), in chain order.
    pub fn arm_joint_velocities(&self, arm: usize) -> Vec<f64> {
        self.arms[arm]
            .joints
            .iter()
            .map(|handle| {
                self.multibody_joints
                    .get(*handle)
                    .and_then(|(multibody, id)| multibody.link(id).map(|link| multibody.joint_velocity(link)))
                    .and_then(|velocity| velocity.iter().next().copied())
                    .unwrap_or(0.0)
            })
            .collect()
    }

    /// Sets an arm's servo targets (rad, m).
    pub fn set_arm_targets(&mut self, arm: usize, targets: &[f64]) {
        let (stiffness, damping) = self.arms[arm].gains;
        for ((handle, kind), target) in self.arms[arm].joints.iter().zip(&self.arms[arm].kinds).zip(targets) {
            let axis = if *kind == JointKind::Revolute {
                JointAxis::AngX
            } else {
                JointAxis::LinX
            };
            if let Some((multibody, id)) = self.multibody_joints.get_mut(*handle)
                && let Some(link) = multibody.link_mut(id)
            {
                link.joint.data.set_motor_position(axis, *target, stiffness, damping);
            }
        }
        // An idle arm may sleep (rapier skips it); a command wakes it.
        self.wake_arm(arm);
    }

    /// Whether rapier has put an arm to sleep (at rest; its contacts are not solved).
    pub fn arm_is_sleeping(&self, arm: usize) -> bool {
        self.bodies
            .get(self.arms[arm].tip_body)
            .is_some_and(|body| body.is_sleeping())
    }

    /// Wakes an arm (and its island) up.
    pub fn wake_arm(&mut self, arm: usize) {
        let tip_body = self.arms[arm].tip_body;
        if let Some(body) = self.bodies.get_mut(tip_body) {
            body.wake_up(true);
        }
    }

    /// Applies joint torques (N·m, or N for prismatic joints) to an arm as
    /// equal and opposite body torques (forces at the joint origin) on each
    /// joint's child and parent link, the way a torque-controlled drive acts;
    /// `None` removes them. They stay until changed.
    pub fn set_arm_joint_torques(&mut self, arm: usize, torques: Option<&[f64]>) {
        let arm = &self.arms[arm];
        for (body, _) in &arm.bodies {
            if let Some(body) = self.bodies.get_mut(*body) {
                body.reset_forces(false);
                body.reset_torques(false);
            }
        }
        let Some(torques) = torques else { return };
        for ((kind, (parent, child, child_from_joint)), torque) in arm.kinds.iter().zip(&arm.joint_frames).zip(torques)
        {
            let Some(child_pose) = self.bodies.get(*child).map(|b| to_na(b.position())) else {
                continue;
            };
            let joint = child_pose * child_from_joint;
            let axis = joint.rotation * na::Vector3::x() * *torque;
            let axis = Vector::new(axis.x, axis.y, axis.z);
            let origin = joint.translation.vector;
            let origin = Vector::new(origin.x, origin.y, origin.z);
            for (handle, sign) in [(*child, 1.0), (*parent, -1.0)] {
                if let Some(body) = self.bodies.get_mut(handle) {
                    match kind {
                        JointKind::Revolute => body.add_torque(axis * sign, true),
                        JointKind::Prismatic => body.add_force_at_point(axis * sign, origin, true),
                    }
                }
            }
        }
    }

    /// Changes an arm's servo stiffness and damping (targets unchanged until the next command).
    pub fn set_arm_gains(&mut self, arm: usize, gains: (f64, f64)) {
        self.arms[arm].gains = gains;
    }

    /// Moves an arm to joint coordinates `q` at once (no dynamics) and sets
    /// its servo targets there, for static checks of a pose.
    pub fn teleport_arm(&mut self, arm: usize, q: &[f64]) {
        let current = self.arm_joints(arm);
        let delta: Vec<f64> = q.iter().zip(&current).map(|(a, b)| a - b).collect();
        if let Some(&first) = self.arms[arm].joints.first()
            && let Some(link_id) = self.multibody_joints.rigid_body_link(self.bodies_of_joint(first))
            && let Some(multibody) = self.multibody_joints.get_multibody_mut(link_id.multibody)
        {
            set_coordinates(multibody, &self.bodies, &delta);
            multibody.update_rigid_bodies(&mut self.bodies, true);
        }
        self.set_arm_targets(arm, q);
    }

    /// The world pose of an arm's needle tip centre.
    pub fn tip_pose(&self, arm: usize) -> NaPose {
        let arm = &self.arms[arm];
        to_na(self.bodies[arm.tip_body].position()) * arm.body_from_tip
    }

    /// The speed of an arm's needle tip centre, m/s.
    pub fn tip_speed(&self, arm: usize) -> f64 {
        let point = self.tip_pose(arm).translation.vector;
        let velocity: na::Vector3<f64> = self.bodies[self.arms[arm].tip_body]
            .velocity_at_point(point.into())
            .into();
        velocity.norm()
    }

    /// The stand's joint coordinates: (slide_m, rod_angle_rad, rod_length_m).
    pub fn stand_coordinates(&self) -> [f64; 3] {
        // Locked, the cups hang on fixed bodies placed at these coordinates.
        if let Some(locked) = self.stand.locked_at {
            return locked;
        }
        let [table, pivot, rod] = self.stand.joints;
        [
            self.joint_coordinate(table, false),
            self.joint_coordinate(pivot, true),
            self.joint_coordinate(rod, false),
        ]
    }

    /// Moves the unlocked stand's motor targets to `targets` (the stand's
    /// integral action, see `Runner::move_stand`), without touching its
    /// limits or cups; wakes the stand.
    pub fn retarget_stand(&mut self, targets: [f64; 3]) {
        let axes = [JointAxis::LinX, JointAxis::AngX, JointAxis::LinX];
        for (i, axis) in axes.into_iter().enumerate() {
            if let Some((multibody, id)) = self.multibody_joints.get_mut(self.stand.joints[i])
                && let Some(link) = multibody.link_mut(id)
            {
                link.joint
                    .data
                    .set_motor_position(axis, targets[i], STAND_STIFFNESS, STAND_DAMPING);
            }
        }
        for body in self.stand.bodies {
            if let Some(body) = self.bodies.get_mut(body)
                && body.is_dynamic()
            {
                body.wake_up(true);
            }
        }
    }

    /// Drives the stand's motors to a pose; `lock` holds each joint at its
    /// current coordinate (limits closed), `lock = false` frees it to its range.
    ///
    /// Locking also hands each cup to a fixed body at its carrier's pose
    /// and puts the stand to sleep: a locked stand is rigid (its joint
    /// limits closed, its motors' targets where it stands), and with its
    /// cups fixed the needle's contacts no longer couple the arm's dynamics
    /// to the stand's, so the solver works on one multibody instead of two.
    /// While locked, [`TwinWorld::stand_coordinates`] are those it was
    /// locked at: where the cups are. Unlocking hands the cups back.
    pub fn command_stand(&mut self, targets: [f64; 3], lock: bool) {
        self.stand.locked_at = None;
        let current = self.stand_coordinates();
        let targets = if lock { current } else { targets };
        let axes = [JointAxis::LinX, JointAxis::AngX, JointAxis::LinX];
        for i in 0..3 {
            let handle = self.stand.joints[i];
            let range = self.stand.ranges[i];
            if let Some((multibody, id)) = self.multibody_joints.get_mut(handle)
                && let Some(link) = multibody.link_mut(id)
            {
                link.joint
                    .data
                    .set_motor_position(axes[i], targets[i], STAND_STIFFNESS, STAND_DAMPING);
                let limits = if lock { [current[i], current[i]] } else { range };
                link.joint.data.set_limits(axes[i], limits);
            }
        }
        self.stand.locked_at = lock.then_some(current);
        for i in 0..2 {
            let carrier = self.stand.cup_carriers[i];
            let holder = if lock {
                let anchor = self.stand.cup_anchors[i];
                let pose = self.bodies.get(carrier).map(|b| *b.position());
                if let (Some(pose), Some(body)) = (pose, self.bodies.get_mut(anchor)) {
                    body.set_position(pose, false);
                }
                anchor
            } else {
                carrier
            };
            self.colliders
                .set_parent(self.stand.cups[i], Some(holder), &mut self.bodies);
        }
        self.lock_flex(lock);
        for body in self.stand.bodies {
            if let Some(body) = self.bodies.get_mut(body)
                && body.is_dynamic()
            {
                if lock {
                    body.sleep();
                } else {
                    body.wake_up(true);
                }
            }
        }
    }

    /// A compliant stand's parts where the lock holds them (or released, for
    /// a moving stand); locked, the cups sit where the rod's own weight puts them.
    fn lock_flex(&mut self, lock: bool) {
        let points = if lock { self.stand_points() } else { None };
        let anchors = self
            .stand
            .cup_anchors
            .map(|anchor| self.bodies.get(anchor).map(|b| to_na(b.position())));
        let Some(flex) = self.stand.flex.as_mut() else {
            return;
        };
        flex.points = points;
        flex.locked_anchors = anchors.map(|pose| pose.unwrap_or_else(NaPose::identity));
        let sagged = points.map_or([CupMotion::default(); 2], |points| {
            flex.compliance.cup_motions(&points, &[CupLoad::NONE; 2])
        });
        flex.from = sagged;
        flex.to = sagged;
        flex.now = sagged;
        flex.moving_s = 0.0;
        if lock {
            let poses = std::array::from_fn::<_, 2, _>(|i| flex.anchor_pose(i));
            for (anchor, pose) in self.stand.cup_anchors.into_iter().zip(poses) {
                if let (Some(body), Some(pose)) = (self.bodies.get_mut(anchor), pose) {
                    body.set_position(to_pose(&pose), false);
                }
            }
        }
    }

    /// Where the stand's compliant parts are at the stand's coordinates,
    /// world: the stand chain's points (`StandChain::points`) in the rail
    /// body's frame, which is the stand frame.
    fn stand_points(&self) -> Option<StandPoints> {
        // The rail body is the stand frame; the chain places the rest.
        let world_from_stand = to_na(self.bodies.get(self.stand.bodies[0])?.position());
        let gravity_world = na::Vector3::new(self.gravity.x, self.gravity.y, self.gravity.z);
        let gravity_in_stand = world_from_stand.rotation.inverse() * gravity_world;
        let in_stand = self.stand.chain.points(self.stand_coordinates(), gravity_in_stand);
        Some(in_stand.transformed(&world_from_stand))
    }

    /// The impulse on a collider from each collider touching it over the
    /// last step (normal and friction impulses, as vectors), world, N·s.
    /// Rapier keeps each point's friction impulse in a basis it builds
    /// from the contact normal alone (`friction_basis`).
    fn contact_impulses_on(
        &self,
        collider: ColliderHandle,
    ) -> impl Iterator<Item = (ColliderHandle, na::Vector3<f64>)> + '_ {
        self.narrow_phase.contact_pairs_with(collider).map(move |pair| {
            // Impulses are those on the pair's first collider.
            let (sign, other) = if pair.collider1 == collider {
                (1.0, pair.collider2)
            } else {
                (-1.0, pair.collider1)
            };
            let mut impulse = na::Vector3::zeros();
            for manifold in pair.solver_manifolds() {
                let normal: na::Vector3<f64> = manifold.data.normal.into();
                let push = -normal;
                let [tangent1, tangent2] = friction_basis(&push);
                for point in &manifold.points {
                    let data = &point.data;
                    let friction = tangent1 * data.tangent_impulse.x + tangent2 * data.tangent_impulse.y;
                    impulse += sign * (push * data.impulse + friction);
                }
            }
            (other, impulse)
        })
    }

    /// Loads a locked compliant stand's cups (slide, rod: each a force on the
    /// cup, world, N, where it acts, m): the cups start moving to where the
    /// compliance puts them under these loads and the rod's weight, over
    /// [`CUP_MOVE_S`]. Returns how far they will move (zeros for a rigid or
    /// moving stand).
    pub fn load_cups(&mut self, loads: &[CupLoad; 2]) -> CupMove {
        let Some(flex) = self.stand.flex.as_mut() else {
            return CupMove::default();
        };
        let Some(points) = flex.points else {
            return CupMove::default();
        };
        let to = flex.compliance.cup_motions(&points, loads);
        let mut change = CupMove::default();
        for (target, now) in to.iter().zip(&flex.now) {
            change.shift_m = change.shift_m.max((target.shift_m - now.shift_m).norm());
            change.turn_rad = change.turn_rad.max((target.turn_rad - now.turn_rad).norm());
            change.deflection_m = change.deflection_m.max(target.shift_m.norm());
            change.deflection_rad = change.deflection_rad.max(target.turn_rad.norm());
        }
        flex.from = flex.now;
        flex.to = to;
        flex.moving_s = CUP_MOVE_S;
        change
    }

    /// A locked compliant stand's step: the cups' anchors a step further
    /// along their move (a smooth-step in time), as the kinematic bodies' next poses.
    fn flex_stand(&mut self) {
        let dt = self.params.dt;
        let Some(flex) = self.stand.flex.as_mut() else {
            return;
        };
        if flex.points.is_none() || flex.moving_s <= 0.0 {
            return;
        }
        flex.moving_s = (flex.moving_s - dt).max(0.0);
        let progress = 1.0 - flex.moving_s / CUP_MOVE_S;
        let blend = progress * progress * (3.0 - 2.0 * progress);
        for i in 0..2 {
            flex.now[i] = CupMotion {
                shift_m: flex.from[i].shift_m.lerp(&flex.to[i].shift_m, blend),
                turn_rad: flex.from[i].turn_rad.lerp(&flex.to[i].turn_rad, blend),
            };
        }
        let poses = std::array::from_fn::<_, 2, _>(|i| flex.anchor_pose(i));
        for (anchor, pose) in self.stand.cup_anchors.into_iter().zip(poses) {
            if let (Some(body), Some(pose)) = (self.bodies.get_mut(anchor), pose) {
                body.set_next_kinematic_position(to_pose(&pose));
            }
        }
    }

    /// How far a locked compliant stand has moved a cup (0: slide, 1: rod)
    /// from where the lock put it, as of the last step; no motion for a
    /// rigid stand or a moving one.
    pub fn cup_motion(&self, cup: usize) -> CupMotion {
        self.stand
            .flex
            .as_ref()
            .filter(|flex| flex.points.is_some())
            .and_then(|flex| flex.now.get(cup).copied())
            .unwrap_or_default()
    }

    /// A locked compliant rod's cantilever length (pivot axis to rod cup
    /// seat), m; `None` for a rigid rod or a moving stand.
    pub fn compliant_rod_length_m(&self) -> Option<f64> {
        let flex = self.stand.flex.as_ref()?;
        flex.compliance.rod?;
        let points = flex.points?;
        Some((points.seats_m[1] - points.pivot_m).norm())
    }

    /// The pose of the body that holds the rod cup now (the rod while the
    /// stand moves, its anchor while it is locked), world.
    pub fn rod_cup_holder_pose(&self) -> Option<NaPose> {
        let holder = self.colliders.get(self.stand.cups[1])?.parent()?;
        Some(to_na(self.bodies.get(holder)?.position()))
    }

    /// A static load on the rod cup of a locked compliant stand at its seat
    /// (world, N) and none on the slide cup: [`TwinWorld::load_cups`].
    pub fn load_rod_cup(&mut self, force_world_n: na::Vector3<f64>) -> CupMove {
        let Some(seat) = self
            .stand
            .flex
            .as_ref()
            .and_then(|flex| flex.points)
            .map(|p| p.seats_m[1])
        else {
            return CupMove::default();
        };
        self.load_cups(&[
            CupLoad::NONE,
            CupLoad {
                force_n: force_world_n,
                at_m: seat,
            },
        ])
    }

    /// On a bowed rail, moves the table to where the rail guides it at its
    /// current slide: the slide joint's frames are set so that the table
    /// sits at `[slide, lateral, vertical]` turned by the rail's tangent, in
    /// reduced coordinates (as rigid as the straight joint). Call it every
    /// step the table moves; the locked table keeps the frames of its lock.
    /// Does nothing on a straight rail.
    pub fn guide_table(&mut self) {
        if self.stand.chain.rail_bow.is_straight() {
            return;
        }
        let (table_offset, table_turn) = self.stand.chain.rail_guide(self.stand_coordinates()[0]);
        let (table_offset, table_turn) = (to_pose(&table_offset), to_pose(&table_turn));
        if let Some((multibody, id)) = self.multibody_joints.get_mut(self.stand.joints[0])
            && let Some(link) = multibody.link_mut(id)
        {
            link.joint.data.set_local_frame1(table_offset);
            link.joint.data.set_local_frame2(table_turn.inverse());
        }
    }

    /// Whether rapier has put every moving body of the stand to sleep.
    pub fn stand_is_sleeping(&self) -> bool {
        self.stand
            .bodies
            .iter()
            .filter_map(|body| self.bodies.get(*body))
            .filter(|b| b.is_dynamic())
            .all(|b| b.is_sleeping())
    }

    /// Speed of the stand's joints (largest of the three, m/s or rad/s).
    pub fn stand_speed(&self) -> f64 {
        self.stand
            .joints
            .iter()
            .filter_map(|handle| {
                let (multibody, id) = self.multibody_joints.get(*handle)?;
                let link = multibody.link(id)?;
                Some(multibody.joint_velocity(link).amax())
            })
            .fold(0.0, f64::max)
    }

    /// The resultant normal force of the cups on an arm's needle ball (the
    /// magnitude of the vector sum over its contact points), N: in a cone of
    /// wall angle θ pressed with F along the axis this is F, while the
    /// contact points' normal forces add up to F / sin θ.
    pub fn needle_force_n(&self, arm: usize) -> f64 {
        let collider = self.arms[arm].tip_collider;
        let mut impulse = na::Vector3::zeros();
        for pair in self.narrow_phase.contact_pairs_with(collider) {
            for manifold in pair.solver_manifolds() {
                let normal: na::Vector3<f64> = manifold.data.normal.into();
                impulse += normal * manifold.points.iter().map(|p| p.data.impulse).sum::<f64>();
            }
        }
        impulse.norm() / self.params.dt
    }

    /// The force of the cups on an arm's needle ball over the last step, as
    /// a wrist force/torque sensor reads it once tared (the needle's own
    /// weight and inertia apart), world frame, N: every contact point's
    /// normal impulse and its friction impulse, summed as vectors, over the
    /// step. Rapier keeps each point's friction impulse in a basis it builds
    /// from the contact normal alone (`friction_basis`).
    pub fn needle_contact_force_world_n(&self, arm: usize) -> na::Vector3<f64> {
        let impulse: na::Vector3<f64> = self
            .contact_impulses_on(self.arms[arm].tip_collider)
            .map(|(_, impulse)| impulse)
            .sum();
        impulse / self.params.dt
    }

    /// The cup contacts on an arm's needle ball: (manifolds, solver contact points).
    pub fn needle_contacts(&self, arm: usize) -> (usize, usize) {
        let collider = self.arms[arm].tip_collider;
        let mut manifolds = 0;
        let mut points = 0;
        for pair in self.narrow_phase.contact_pairs_with(collider) {
            for manifold in pair.solver_manifolds() {
                if !manifold.data.solver_contacts.is_empty() {
                    manifolds += 1;
                    points += manifold.data.solver_contacts.len();
                }
            }
        }
        (manifolds, points)
    }

    /// The smallest gap between any needle ball and any cup, m (0 when
    /// touching): the twin steps finely near the cups and coarsely elsewhere.
    pub fn needle_cup_clearance_m(&self) -> f64 {
        let mut clearance = f64::INFINITY;
        for arm in &self.arms {
            let Some(ball) = self.colliders.get(arm.tip_collider) else {
                continue;
            };
            for cup in self.stand.cups {
                let Some(cup) = self.colliders.get(cup) else { continue };
                // A bounding-sphere test first: the exact query only near a cup.
                let centre_gap = (ball.position().translation - cup.position().translation).length();
                let reach = ball.shape().compute_local_bounding_sphere().radius()
                    + cup.shape().compute_local_bounding_sphere().radius()
                    + cup.shape().compute_local_bounding_sphere().center().length();
                if centre_gap - reach > clearance {
                    continue;
                }
                let gap =
                    rapier3d_f64::parry::query::distance(ball.position(), ball.shape(), cup.position(), cup.shape())
                        .map(|d| d.distance)
                        .unwrap_or(0.0);
                clearance = clearance.min(gap);
            }
        }
        clearance
    }

    /// The first arm link overlapping a cup or a stand part: (arm, link, part).
    pub fn arm_stand_overlap(&self) -> Option<(usize, String, String)> {
        for (index, arm) in self.arms.iter().enumerate() {
            for (collider, link) in &arm.link_colliders {
                for (a, b, intersecting) in self.narrow_phase.intersection_pairs_with(*collider) {
                    if !intersecting {
                        continue;
                    }
                    let other = if a == *collider { b } else { a };
                    let part = if self.stand.cups.contains(&other) {
                        Some("a cup".to_string())
                    } else {
                        self.stand
                            .parts
                            .iter()
                            .find(|(h, _)| *h == other)
                            .map(|(_, name)| (*name).to_string())
                    };
                    if let Some(part) = part {
                        return Some((index, link.clone(), part));
                    }
                }
            }
        }
        None
    }

    /// World poses of every body with its label (`robot/link`, `stand/part`), for recording.
    pub fn body_poses(&self) -> Vec<(&str, NaPose)> {
        self.visuals
            .iter()
            .map(|v| (v.label.as_str(), to_na(self.bodies[v.body].position())))
            .collect()
    }
}

/// The cups' contact with a needle ball on the true cone: rapier finds the
/// ball's contacts with the cup's facets (one manifold per facet), and this
/// hook replaces each by the ball's contact with the same facet turned about
/// the cup axis, all facets by one angle, so that the ball lies on a facet's
/// centre line, where a facet is tangent to the true cone. The facet under
/// the ball thus carries the exact cone contact (normal, point and gap); the
/// others are the cone's tangent planes at the facet spacing either side of
/// the ball, in pairs, so a ball near the axis is held all round as by the
/// facets and no neighbour pushes it sideways. The true cone is the one the
/// facets are tangent to along their centre lines (`cup_mesh`): its apex is
/// the facet's apex vertex and its half angle the one of the facet's normal,
/// so the hook needs no state. Facets farther from the ball than they ever
/// lie from the cone, contacts with anything but a ball (arm links) and
/// contact points above the rim are left as rapier made them.
struct ConeCupContacts;

impl PhysicsHooks for ConeCupContacts {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let colliders = context.colliders;
        let (Some(first), Some(second)) = (colliders.get(context.collider1), colliders.get(context.collider2)) else {
            return;
        };
        let Some(rigid) = context.rigid_mut() else {
            return;
        };
        // The cup and the ball, and whether the cup is the pair's first collider.
        let (cup, ball, cup_first) = match (first.shape().as_trimesh(), second.shape().as_ball()) {
            (Some(mesh), Some(ball)) => ((first, mesh), (second, ball), true),
            _ => match (second.shape().as_trimesh(), first.shape().as_ball()) {
                (Some(mesh), Some(ball)) => ((second, mesh), (first, ball), false),
                _ => return,
            },
        };
        let facet = if cup_first {
            rigid.manifold.subshape1
        } else {
            rigid.manifold.subshape2
        };
        if facet as usize >= cup.1.num_triangles() || rigid.solver_contacts.is_empty() {
            return;
        }
        let triangle = cup.1.triangle(facet);
        let corners = [triangle.a, triangle.b, triangle.c].map(|v| na::Point3::new(v.x, v.y, v.z));
        let cup_pose = to_na(cup.0.position());
        let centre_world: na::Vector3<f64> = ball.0.position().translation.into();
        let centre = cup_pose.inverse_transform_point(&na::Point3::from(centre_world));
        let facet_gap_m = rigid.solver_contacts[0].dist;
        let Some(contact) = cone_tangent_contact(&corners, &centre, facet_gap_m) else {
            return;
        };
        let normal_in = cup_pose.rotation * contact.normal_in;
        let on_cup = cup_pose * contact.foot;
        let on_ball = na::Point3::from(centre_world) - normal_in * ball.1.radius;
        let dist = contact.centre_gap_m - ball.1.radius - cup.0.contact_skin() - ball.0.contact_skin();
        let (normal, anchor1, anchor2) = if cup_first {
            (normal_in, on_cup, on_ball)
        } else {
            (-normal_in, on_ball, on_cup)
        };
        rigid.solver_contacts.truncate(1);
        if let Some(solver_contact) = rigid.solver_contacts.first_mut() {
            solver_contact.anchor1 = anchor1.coords.into();
            solver_contact.anchor2 = anchor2.coords.into();
            solver_contact.dist = dist;
            *rigid.normal = normal.into();
        }
    }
}

/// A ball's contact with the true cone through one cup facet (see
/// [`ConeCupContacts`]), in the cup frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ConeContact {
    /// The tangent plane's unit normal, into the cup.
    normal_in: na::Vector3<f64>,
    /// The ball centre's foot on the tangent plane (on the true cone for
    /// the facet under the ball).
    foot: na::Point3<f64>,
    /// The ball centre's distance from the tangent plane (positive inside), m.
    centre_gap_m: f64,
}

/// The plane tangent to the true cone of a cup facet `[apex, ring, ring]`
/// (tangent to the cone along its centre line) with the facets turned
/// about the axis so that `centre` lies on a centre line, and `centre`'s gap
/// to it (see [`ConeCupContacts`]). `None` (the facet's own contact stands)
/// for a degenerate facet, a facet farther from the ball (`facet_gap_m`)
/// than it ever lies from the cone, or a contact point above the ring.
fn cone_tangent_contact(
    corners: &[na::Point3<f64>; 3],
    centre: &na::Point3<f64>,
    facet_gap_m: f64,
) -> Option<ConeContact> {
    let radial2 = |p: &na::Point3<f64>| p.x * p.x + p.y * p.y;
    // The apex is the corner on the axis.
    let apex_index = (0..3).min_by(|&a, &b| radial2(&corners[a]).total_cmp(&radial2(&corners[b])))?;
    let apex = corners[apex_index];
    let ring = [corners[(apex_index + 1) % 3], corners[(apex_index + 2) % 3]];
    let across = |p: &na::Point3<f64>| na::Vector2::new(p.x - apex.x, p.y - apex.y);
    let corner_radius = across(&ring[0]).norm();
    // The facet lies at most chord² / (4·corner radius) off the cone.
    if facet_gap_m > (ring[0] - ring[1]).norm_squared() / (4.0 * corner_radius) {
        return None;
    }
    let mut facet_normal = (ring[0] - apex).cross(&(ring[1] - apex));
    if facet_normal.z < 0.0 {
        facet_normal = -facet_normal;
    }
    let facet_normal = facet_normal.try_normalize(1e-18)?;
    // Into the cup: (−cos α·û, sin α), û along the facet's centre line.
    let cos_half_angle = facet_normal.x.hypot(facet_normal.y);
    let sin_half_angle = facet_normal.z;
    if cos_half_angle <= 0.0 || corner_radius <= 0.0 {
        return None;
    }
    let centre_line = na::Vector2::new(-facet_normal.x, -facet_normal.y) / cos_half_angle;
    // The facets' spacing: twice the angle from the centre line to a ring corner.
    let spacing = 2.0
        * (centre_line.dot(&across(&ring[0])) / corner_radius)
            .clamp(-1.0, 1.0)
            .acos();
    if spacing <= 0.0 {
        return None;
    }
    // The facets turned about the axis so that the ball lies on a centre
    // line: by the ball's azimuth from its facet's centre line, within half
    // a spacing either way (the same turn for every facet).
    let ball = across(centre);
    let from_centre = centre_line.perp(&ball).atan2(centre_line.dot(&ball));
    let turn = from_centre - (from_centre / spacing).round() * spacing;
    let (sin_turn, cos_turn) = turn.sin_cos();
    let towards = na::Vector2::new(
        centre_line.x * cos_turn - centre_line.y * sin_turn,
        centre_line.x * sin_turn + centre_line.y * cos_turn,
    );
    let normal_in = na::Vector3::new(-cos_half_angle * towards.x, -cos_half_angle * towards.y, sin_half_angle);
    let centre_gap_m = (centre - apex).dot(&normal_in);
    let foot = centre - normal_in * centre_gap_m;
    // The foot is where the ball touches the plane: above the ring it
    // would touch a cup wall that is not there.
    if foot.z > ring[0].z.min(ring[1].z) {
        return None;
    }
    Some(ConeContact {
        normal_in,
        foot,
        centre_gap_m,
    })
}

/// The friction directions rapier 0.36 gives a contact whose impulse on
/// the first body is along the unit `push`: `t1` from Duff et al.'s
/// branchless orthonormal basis ("Building an Orthonormal Basis,
/// Revisited", 2017), `t2 = push × t1`; a point's `tangent_impulse` is in
/// these directions.
fn friction_basis(push: &na::Vector3<f64>) -> [na::Vector3<f64>; 2] {
    let sign = 1.0_f64.copysign(push.z);
    let a = -1.0 / (sign + push.z);
    let b = push.x * push.y * a;
    let t1 = na::Vector3::new(b, sign + push.y * push.y * a, -push.y);
    [t1, push.cross(&t1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Facet `i` of `n` of a cup as `cup_mesh` builds it: half angle
    /// `alpha`, apex at the origin, rim radius 8 mm.
    fn facet(i: usize, n: usize, alpha: f64) -> [na::Point3<f64>; 3] {
        let rim = 0.008;
        let corner = rim / (std::f64::consts::PI / n as f64).cos();
        let at = |k: f64| {
            let angle = k / n as f64 * std::f64::consts::TAU;
            na::Point3::new(corner * angle.cos(), corner * angle.sin(), rim / alpha.tan())
        };
        [na::Point3::origin(), at(i as f64 + 0.5), at(i as f64 + 1.5)]
    }

    #[test]
    fn a_ball_meets_the_true_cone_through_the_facet_under_it() {
        let (n, radius) = (24, 0.0015);
        for alpha_deg in [45.0_f64, 65.0] {
            let alpha = alpha_deg.to_radians();
            for (azimuth, offset) in [(0.3_f64, 0.0025), (-2.0, 0.0005), (1.0, 1e-6), (0.0, 0.0)] {
                // A ball centre `radius` inside the true cone.
                let height = (radius + offset * alpha.cos()) / alpha.sin();
                let centre = na::Point3::new(offset * azimuth.cos(), offset * azimuth.sin(), height);
                let contacts: Vec<ConeContact> = (0..n)
                    .filter_map(|i| cone_tangent_contact(&facet(i, n, alpha), &centre, 0.0))
                    .collect();
                assert_eq!(contacts.len(), n);
                // The true cone's contact is among them, and no plane is nearer.
                let nearest = contacts
                    .iter()
                    .min_by(|a, b| a.centre_gap_m.total_cmp(&b.centre_gap_m))
                    .unwrap();
                assert!((nearest.centre_gap_m - radius).abs() < 1e-15, "{alpha_deg} {azimuth}");
                if offset > 0.0 {
                    let normal_azimuth = (-nearest.normal_in.y).atan2(-nearest.normal_in.x);
                    assert!((normal_azimuth - azimuth).abs() < 1e-12, "{alpha_deg} {azimuth}");
                }
                // The other planes come in pairs either side of the ball.
                let mut gaps: Vec<f64> = contacts.iter().map(|c| c.centre_gap_m).collect();
                gaps.sort_by(f64::total_cmp);
                for pair in gaps[1..n - 1].chunks(2) {
                    assert!((pair[0] - pair[1]).abs() < 1e-12, "{gaps:?}");
                }
            }
        }
        // A facet whose own gap exceeds its largest distance from the cone is left alone.
        let centre = na::Point3::new(0.0, 0.0, 0.01);
        assert!(cone_tangent_contact(&facet(0, n, 0.8), &centre, 1e-3).is_none());
        assert!(cone_tangent_contact(&facet(0, n, 0.8), &centre, 1e-5).is_some());
    }

    #[test]
    fn the_friction_basis_is_orthonormal_and_right_handed() {
        for push in [
            na::Vector3::new(0.0, 0.0, 1.0),
            na::Vector3::new(0.0, 0.0, -1.0),
            na::Vector3::new(0.3, -0.4, 0.5).normalize(),
            na::Vector3::new(1e-9, 0.0, -1.0).normalize(),
            na::Vector3::new(-0.6, 0.8, 0.0),
        ] {
            let [t1, t2] = friction_basis(&push);
            for (a, b) in [(t1, t2), (t1, push), (t2, push)] {
                assert!(a.dot(&b).abs() < 1e-12, "{push:?}");
            }
            assert!((t1.norm() - 1.0).abs() < 1e-12 && (t2.norm() - 1.0).abs() < 1e-12);
            assert!((t1.cross(&t2) - push).norm() < 1e-12, "{push:?}");
        }
    }
}
