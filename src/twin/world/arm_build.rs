//! Building the arms: one multibody articulation per robot from its
//! as-built chain and URDF links, its link colliders (sensors) and visuals,
//! and the needle ball on its last body.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use crate::error::{Error, Result};
use crate::pose::Pose as NaPose;
use crate::robot::JointKind;
use crate::robot::urdf::{LinkDescription, PlacedShape, Shape};
use crate::scene::{Scene, SceneRobot};

use super::{
    ARM_LINK, Arm, BodyVisuals, CUP, IDLE_ARM_SPEED_M_PER_S, IDLE_ARM_STILL_S, NEEDLE, STAND_PART, TwinWorld, Visual,
    frame_with_x_along, groups, joint_limits::JointLimit, set_coordinates, to_pose,
};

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
pub(super) fn physical_inertias(scene: &Scene, index: usize) -> Result<()> {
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

impl TwinWorld {
    pub(super) fn add_arm(&mut self, robot: &SceneRobot, tip_radius_m: f64, friction: f64) -> Result<Arm> {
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
            limits: Vec::new(),
            joint_frames: Vec::new(),
            parked: None,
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
                None => body_from_frame *= segment.parent_from_joint,
                Some(index) => {
                    self.set_mass(body, &mass);
                    mass = MassProperties::default();
                    let parent_from_joint = body_from_frame * segment.parent_from_joint;
                    let child =
                        self.add_arm_joint(robot, &mut arm, body, &mut world_from_body, &parent_from_joint, index)?;
                    arm.bodies.push((child, segment.child_link.clone()));
                    body = child;
                    body_from_frame = NaPose::identity();
                }
            }
            // The segment's child link, on the body it now belongs to.
            self.attach_link(
                &mut arm,
                body,
                child_link,
                &segment.child_link,
                &body_from_frame,
                &mut mass,
            )?;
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
        let range = (joint.lower.is_finite() && joint.upper.is_finite()).then_some([joint.lower, joint.upper]);
        if let Some(range) = range {
            builder = builder.limits(axis, range);
        }
        // In the solver until the first step finds the joint far from it.
        arm.limits.push(range.map(|range| JointLimit { range, active: true }));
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

    pub(super) fn bodies_of_joint(&self, handle: MultibodyJointHandle) -> RigidBodyHandle {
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
}
