//! Building the stand: its multibody (rail, table, pivot, rod) at the first
//! contact's pose, the two cone cups, the structure boxes and the cups'
//! visuals.

use nalgebra as na;
use rapier3d_f64::prelude::*;

use crate::error::{Error, Result};
use crate::pose::Pose as NaPose;
use crate::robot::urdf::Shape;
use crate::scene::Scene;
use crate::stand::compliance::CupMotion;
use crate::stand::{CupReading, StandChain};

use super::{
    ARM_LINK, BodyVisuals, CUP, NEEDLE, STAND_DAMPING, STAND_PART, STAND_STIFFNESS, Stand, StandFlex, StandMultibody,
    TwinWorld, Visual, frame_with_x_along, groups, set_coordinates, to_pose,
};

/// The stand's joint coordinates `[slide, angle, length]` at a contact's
/// reading: a slide-cup contact with the pivot at 0 and the rod at its
/// shortest.
fn first_stand_coordinates(scene: &Scene, first: &CupReading) -> [f64; 3] {
    match *first {
        CupReading::Slide { slide_m } => [slide_m, 0.0, scene.rod_length_range_m[0]],
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => [slide_m, rod_angle_rad, rod_length_m],
    }
}

/// A stand joint (`locked` axes, `axis` free) between `frames` (on the
/// parent, on the child), its acceleration-based motor holding `target`
/// within `range`.
fn stand_motor(
    locked: JointAxesMask,
    axis: JointAxis,
    frames: [Pose; 2],
    target: f64,
    range: [f64; 2],
) -> GenericJoint {
    GenericJointBuilder::new(locked)
        .local_frame1(frames[0])
        .local_frame2(frames[1])
        .motor_model(axis, MotorModel::AccelerationBased)
        .motor_position(axis, target, STAND_STIFFNESS, STAND_DAMPING)
        .limits(axis, range)
        .contacts_enabled(false)
        .build()
}

impl TwinWorld {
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
        // Static friction above kinetic is the cups' physics hook
        // (`friction::CupFriction`); without it no hook runs.
        let hooks = if scene.cup.static_friction() > scene.cup.friction {
            ActiveHooks::MODIFY_SOLVER_CONTACTS
        } else {
            ActiveHooks::empty()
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
    pub(super) fn add_stand(&mut self, scene: &Scene, first: &CupReading) -> Result<Stand> {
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
            parked: None,
        })
    }

    /// The stand's bodies and joints at the first contact's pose.
    fn add_stand_multibody(&mut self, scene: &Scene, first: &CupReading) -> Result<StandMultibody> {
        // The physics builds the stand as built.
        let coordinates = first_stand_coordinates(scene, first);
        let bodies = self.add_stand_bodies(scene, coordinates);
        let ranges = [scene.rail_travel_m, scene.rod_angle_range_rad, scene.rod_length_range_m];
        let joints = self.add_stand_joints(scene, bodies, coordinates, ranges)?;
        if let Some(link) = self.multibody_joints.rigid_body_link(bodies[1])
            && let Some(multibody) = self.multibody_joints.get_multibody_mut(link.multibody)
        {
            multibody.set_self_contacts_enabled(false);
            multibody.damping_mut().fill(0.0);
            set_coordinates(multibody, &self.bodies, &coordinates);
            multibody.update_rigid_bodies(&mut self.bodies, true);
        }
        Ok(StandMultibody { bodies, joints, ranges })
    }

    /// The stand's rail (fixed) and its table, pivot arm and rod (dynamic,
    /// with their masses) posed by the stand chain at `[slide, angle,
    /// length]`: on a bowed rail the table is offset and turned as the rail
    /// guides it.
    fn add_stand_bodies(&mut self, scene: &Scene, [slide, angle, length]: [f64; 3]) -> [RigidBodyHandle; 4] {
        let world_from_stand = to_pose(&scene.world_from_stand);
        let rail = self.bodies.insert(RigidBodyBuilder::fixed().pose(world_from_stand));
        let chain = scene.stand_chain();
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
        [rail, table, pivot, rod]
    }

    /// The stand's motor-driven joints, at `[slide, angle, length]` within
    /// `ranges`: the table slides along the rail (its frames as the rail
    /// guides it), the pivot turns about the (tilted) stand z, the rod slides
    /// out of the pivot arm.
    fn add_stand_joints(
        &mut self,
        scene: &Scene,
        [rail, table, pivot, rod]: [RigidBodyHandle; 4],
        [slide, angle, length]: [f64; 3],
        ranges: [[f64; 2]; 3],
    ) -> Result<[MultibodyJointHandle; 3]> {
        let chain = scene.stand_chain();
        let (table_offset, table_turn) = chain.rail_guide(slide);
        let (table_offset, table_turn) = (to_pose(&table_offset), to_pose(&table_turn));
        // Revolute about the (tilted) stand z: a frame whose x is z.
        let z_frame = to_pose(&frame_with_x_along(&na::Vector3::z_axis()));
        let joints = [
            (
                rail,
                table,
                stand_motor(
                    JointAxesMask::LOCKED_PRISMATIC_AXES,
                    JointAxis::LinX,
                    [table_offset, table_turn.inverse()],
                    slide,
                    ranges[0],
                ),
            ),
            (
                table,
                pivot,
                stand_motor(
                    JointAxesMask::LOCKED_REVOLUTE_AXES,
                    JointAxis::AngX,
                    [to_pose(&chain.table_from_pivot_axis()) * z_frame, z_frame],
                    angle,
                    ranges[1],
                ),
            ),
            (
                pivot,
                rod,
                stand_motor(
                    JointAxesMask::LOCKED_PRISMATIC_AXES,
                    JointAxis::LinX,
                    [Pose::IDENTITY, Pose::IDENTITY],
                    length,
                    ranges[2],
                ),
            ),
        ];
        let mut handles = [MultibodyJointHandle::invalid(); 3];
        for (handle, (parent, child, joint)) in handles.iter_mut().zip(joints) {
            *handle = self
                .multibody_joints
                .insert(parent, child, joint, true)
                .ok_or_else(|| Error::UnsupportedGeometry {
                    message: "stand joints form a loop".into(),
                })?;
        }
        Ok(handles)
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
}
